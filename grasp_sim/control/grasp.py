"""One grasp in MuJoCo: plan (IK), move, approach, close, lift, hold, and judge it.

The executor needs only the compiled model and data of a scene that holds the WAM (names
prefixed as :class:`~grasp_sim.world.robot.RobotNames` says) and a free object body; it
does not know the Scene class. The arm tracks minimum-jerk joint trajectories through its
position servos (gravity is compensated by the bodies' ``gravcomp``).

The settings and result types (:mod:`~grasp_sim.control.grasp_settings`) and the touch
sensing (:mod:`~grasp_sim.control.touch`) have their own modules; their public names are
re-exported here.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import mujoco
import numpy as np

from grasp_sim.control.grasp_settings import DEFAULT_GRASP as DEFAULT_GRASP
from grasp_sim.control.grasp_settings import FAILURES as FAILURES
from grasp_sim.control.grasp_settings import GraspResult as GraspResult
from grasp_sim.control.grasp_settings import GraspSettings as GraspSettings
from grasp_sim.control.runner import ArmRunner, SimUnstable, hold, line, smooth
from grasp_sim.control.touch import lowest_z as lowest_z
from grasp_sim.control.touch import top_tries
from grasp_sim.planning.plan import GraspPlan, plan_grasp
from grasp_sim.world import hand, layout
from grasp_sim.world.robot import RobotHandles, RobotNames


def _resolve_body(model: mujoco.MjModel, body: int | str) -> int:
    return model.body(body).id if isinstance(body, str) else int(body)


def _plan(target_world: np.ndarray, settings: GraspSettings, **kw) -> GraspPlan:
    return plan_grasp(
        target_world,
        approach=settings.approach,
        ik=settings.ik,
        lift_m=settings.lift_m,
        approach_points=settings.approach_waypoints,
        **kw,
    )


def execute_grasp(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    target_world: np.ndarray,
    *,
    object_body: int | str,
    settings: GraspSettings = DEFAULT_GRASP,
    rng: np.random.Generator,
    names: RobotNames | None = None,
    on_frame: Callable[[mujoco.MjData], None] | None = None,
    frame_every: int = 20,
) -> GraspResult:
    """Grasps the object at ``target_world`` with an approach from the right and judges it.

    Sequence: IK (pre-grasp 10 cm to the right, straight approach, grasp, lift); a
    minimum-jerk joint move from the current pose to the pre-grasp; the straight approach
    with the hand open; the hand closes fully; the hand rises ``lift_m``; a hold of
    ``hold_s``. The object's state is judged at the end of the lift and of the hold. A
    grasp from above (a flat object) may take up to ``top_max_tries + 1`` tries.

    Failure codes:
        ``ik_unreachable``: IK did not converge (within its tolerances) for one of the
            pre-grasp, approach, grasp or lift poses; nothing was simulated.
        ``missed``: at the end of the lift the object is not held (its lowest point is
            below the success height, or it does not touch the hand): the hand closed
            without holding it, or knocked it away.
        ``dropped``: held at the end of the lift, but not at the end of the hold (it
            slipped out or fell during the hold).
        ``sim_unstable``: a MuJoCo warning was raised, or a NaN or a joint speed above
            ``max_linear_speed`` / ``max_angular_speed`` appeared; the run stops there.

    Args:
        model, data: A compiled scene with the robot (data is advanced in place).
        target_world: (3,) grasp point [m] in the world.
        object_body: The object's body (name or id).
        settings: Timing, thresholds, IK and approach settings.
        rng: Source of the optional command noise.
        names: Robot names in the model (default prefix ``"wam/"``).
        on_frame: Called with ``data`` every ``frame_every`` physics steps (for videos).
        frame_every: Physics steps between frame callbacks.

    Returns:
        GraspResult.
    """
    t0 = time.perf_counter()
    target_world = np.asarray(target_world, dtype=float)
    if target_world.shape != (3,) or not np.all(np.isfinite(target_world)):
        raise ValueError(f"target_world must be a finite (3,) point, got {target_world!r}")
    names = names or RobotNames()
    h = RobotHandles.from_model(model, names)
    body = _resolve_body(model, object_body)
    finger = {
        f: [model.body(names.name(b)).id for b in links] for f, links in hand.FINGER_BODIES.items()
    }
    plan = _plan(target_world, settings)
    ik_s = time.perf_counter() - t0
    ik_err = plan.ik_pos_err_m

    def result(failure: str | None, touching: bool, lift: float) -> GraspResult:
        return GraspResult(
            success=failure is None,
            failure=failure,
            lift_m=lift,
            touching=touching,
            ik_pos_err_m=ik_err,
            sim_s=time.perf_counter() - t0,
            ik_s=ik_s,
            sim_time_s=data.time - sim0,
            frames=runner.frames if runner else 0,
            attempts=attempts,
            q_grasp=plan.grasp if plan.reachable else np.zeros(0),
        )

    sim0, runner, attempts = data.time, None, 1
    if not plan.reachable:
        return result("ik_unreachable", False, 0.0)

    z0 = lowest_z(model, data, body)
    table = layout.TABLE_TOP_Z
    runner = ArmRunner(
        model,
        data,
        h,
        control_every=settings.control_every,
        max_linear_speed=settings.max_linear_speed,
        max_angular_speed=settings.max_angular_speed,
        joint_noise_rad=settings.joint_noise_rad,
        rng=rng,
        on_frame=on_frame,
        frame_every=frame_every,
    )

    def held() -> tuple[bool, bool]:
        touching = hand.body_contacts(model, data, h.hand_bodies, body) > 0
        high = lowest_z(model, data, body) - table >= settings.success_height_m
        return touching and high, touching

    def touches(f: str) -> bool:
        return hand.body_contacts(model, data, finger[f], body) > 0

    def touching_fingers() -> frozenset[str]:
        return frozenset(f for f in finger if touches(f))

    def reach_and_close(p: GraspPlan, q_from: np.ndarray, careful: bool = False) -> frozenset:
        """Joint move to the pre-grasp, straight approach, close fully.

        With ``careful`` the approach stops, hand still open, as soon as a finger touches
        the object: from above that means a finger came down on it.

        Returns:
            The fingers touching the object where a careful approach stopped; empty if
            the hand reached the grasp pose and closed.
        """
        runner.run(settings.move_s, smooth(q_from, p.pregrasp), p.preshape, p.spread)
        stop = (lambda: bool(touching_fingers())) if careful else None
        qa = p.pregrasp
        for qb in p.approach:
            # Linear in joint space between close IK points: a straight line in space.
            step = settings.approach_s / len(p.approach)
            if not runner.run(step, line(qa, qb), p.preshape, p.spread, stop):
                return touching_fingers() or frozenset(finger)
            qa = qb
        # Close on a ramp: fingers that reach the object slowly do not kick it away.
        start = np.asarray(p.preshape, dtype=float)
        n = settings.close_ramp_steps
        for i in range(1, n + 1):
            c = start + (1.0 - start) * i / n
            runner.run(settings.close_ramp_s / n, hold(p.grasp), c, p.spread)
        runner.run(settings.close_s, hold(p.grasp), 1.0, p.spread)
        return frozenset()

    def straddled() -> bool:
        return touches("f1") and touches("f2")

    def attempt(p: GraspPlan, q_from: np.ndarray, final: bool):
        """One approach and close. A try that is not the final one approaches carefully
        and ends with a test lift (a pinch on a box's edges holds on the table, not in
        the air); if it fails the hand opens and backs off to the pre-grasp.

        Returns:
            (the joint vector the lift goes on from, or None for a try given up; the
            fingers that came down on the object during a careful approach; the fingers
            touching it after the close).
        """
        if final:
            reach_and_close(p, q_from)
            return p.grasp, frozenset(), frozenset()
        landed = reach_and_close(p, q_from, careful=True)
        closed = frozenset() if landed else touching_fingers()
        if not landed and straddled():
            frac = settings.test_lift_m / settings.lift_m
            q_test = p.grasp + (p.lift - p.grasp) * frac
            runner.run(2 * frac * settings.lift_s, smooth(p.grasp, q_test), 1.0, p.spread)
            if straddled():
                return q_test, landed, closed
        here = data.qpos[h.qpos].copy()
        runner.run(settings.close_s / 2, hold(here), 0.0, p.spread)
        runner.run(settings.approach_s, line(here, p.pregrasp), 0.0, p.spread)
        return None, landed, closed

    try:
        q_from = data.qpos[h.qpos].copy()
        if not plan.from_above:
            lift_from, *_ = attempt(plan, q_from, final=True)
        else:
            first, lift_from = plan, None
            gen = top_tries(settings)
            nxt = next(gen)
            while nxt is not None and attempts <= settings.top_max_tries:
                turn, shift = nxt
                t_ik = time.perf_counter()
                p = (
                    first
                    if (turn, *shift) == (settings.top_turns_deg[0], 0, 0)
                    else _plan(
                        target_world, settings, turn_deg=turn, shift_m=shift, seed=first.pregrasp
                    )
                )
                ik_s += time.perf_counter() - t_ik
                if p.reachable:
                    plan = p
                    ik_err = max(ik_err, p.ik_pos_err_m)
                    lift_from, landed, closed = attempt(p, q_from, final=False)
                    if lift_from is not None:
                        break
                    q_from = p.pregrasp
                    attempts += 1
                try:
                    nxt = gen.send((landed, closed) if p.reachable else ({"f1", "f3"}, set()))
                except StopIteration:
                    nxt = None
            if lift_from is None:  # nothing held: a last, blind try at the first guess
                plan = first
                lift_from, *_ = attempt(first, q_from, final=True)
        runner.run(settings.lift_s, smooth(lift_from, plan.lift), 1.0, plan.spread)
        lifted, _ = held()
        runner.run(settings.hold_s, hold(plan.lift), 1.0, plan.spread)
    except SimUnstable:
        return result("sim_unstable", False, 0.0)
    ok_end, touching = held()
    failure = None if ok_end else ("dropped" if lifted else "missed")
    return result(failure, touching, lowest_z(model, data, body) - z0)

"""One grasp in MuJoCo: plan (IK), move, approach, close, lift, hold, and judge it.

The executor needs only the compiled model and data of a scene that holds the WAM (names
prefixed as :class:`~grasp_sim.world.robot.RobotNames` says) and a free object body; it
does not know the Scene class. The arm tracks minimum-jerk joint trajectories through its
position servos (gravity is compensated by the bodies' ``gravcomp``).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

import mujoco
import numpy as np

from grasp_sim.control.runner import ArmRunner, SimUnstable, hold, line, smooth
from grasp_sim.planning.approach import DEFAULT_APPROACH, ApproachSettings
from grasp_sim.planning.ik import DEFAULT_IK, IKSettings
from grasp_sim.planning.plan import GraspPlan, plan_grasp
from grasp_sim.world import hand, layout
from grasp_sim.world.robot import RobotHandles, RobotNames

FAILURES = ("ik_unreachable", "missed", "dropped", "sim_unstable")


@dataclass(frozen=True)
class GraspSettings:
    """Timing and thresholds of :func:`execute_grasp` (times are simulated seconds).

    Attributes:
        move_s: Home (or wherever the arm is) to the pre-grasp.
        approach_s: Straight approach from the pre-grasp to the grasp pose.
        approach_waypoints: IK points along the straight approach.
        close_ramp_s: The close command ramps from the pre-shape to fully closed over this
            time (about the real hand's closing time) in ``close_ramp_steps`` steps:
            fingers that reach the object slowly do not kick a light one away.
        close_ramp_steps: Steps of that ramp.
        close_s: Then the fully closed command is held this long before the lift.
        lift_m: Height the hand rises after closing [m] (at least 0.10 by the task).
        lift_s: Duration of the lift.
        hold_s: Hold at the top before judging.
        success_height_m: The object's lowest point must end this far above the table [m].
        control_every: Physics steps per control update (servo targets are set between).
        max_linear_speed: A free or sliding body faster than this [m/s] counts as
            ``sim_unstable`` (nothing in a table-top grasp moves at 10 m/s; an object
            shot out of a deep contact does).
        max_angular_speed: Likewise for any rotational speed [rad/s].
        top_turns_deg: Hand turns about the vertical tried in turn for a grasp from above
            (a flat object): 0 closes across x, 90 across y, 45 on the diagonal, so
            one of them meets a box's faces within 22.5 deg whatever its yaw. A try is
            given up when a finger comes down on the object during the approach, when
            after closing the object is not between F1 and F2, or when it is no longer
            between them after a test lift; the hand then opens and backs off, and the
            fingers' touches say where the next try goes (see ``top_shift_m``).
        test_lift_m: Rise of the test lift of a try from above [m].
        top_shift_m: A try from above on which only F1/F2, or only the thumb, came down
            on the object is made again with the hand shifted this far towards them
            along the closing direction [m] (touch sensing: the object lies under them;
            the point-to-middle guess is off by up to ~4 cm, as the point may be any
            upper corner of a block).
        top_side_shift_m: Likewise across the closing direction, towards the one of F1
            and F2 that touched the object (came down on it, or alone held it) [m].
            0.025 / 0.025 grasped the 85 mm eraser in 39/40 oracle poses on each of two
            disjoint seed sets (0.03 / 0.015: 35/40).
        top_max_shifts: Shifted tries per hand turn at most.
        top_max_tries: Careful tries from above at most; if none held the object, one
            last try at the first guess closes without stopping and goes on to the lift
            (0: only that one).
        joint_noise_rad: Standard deviation of Gaussian noise on the commanded joint
            targets [rad], drawn from the caller's rng (0 = exact).
        ik: IK solver settings.
        approach: Grasp pose offsets.
    """

    move_s: float = 1.0
    approach_s: float = 0.5
    approach_waypoints: int = 4
    close_ramp_s: float = 0.8
    close_ramp_steps: int = 8
    close_s: float = 0.2
    lift_m: float = 0.12
    lift_s: float = 0.6
    hold_s: float = 2.0
    success_height_m: float = 0.05
    control_every: int = 5
    max_linear_speed: float = 10.0
    max_angular_speed: float = 200.0
    top_turns_deg: tuple[float, ...] = (0.0, 90.0, 45.0)
    test_lift_m: float = 0.03
    top_shift_m: float = 0.025
    top_side_shift_m: float = 0.025
    top_max_shifts: int = 3
    top_max_tries: int = 8
    joint_noise_rad: float = 0.0
    ik: IKSettings = DEFAULT_IK
    approach: ApproachSettings = DEFAULT_APPROACH


DEFAULT_GRASP = GraspSettings()


@dataclass(frozen=True)
class GraspResult:
    """Outcome of :func:`execute_grasp`.

    Attributes:
        success: The object's lowest point ends at least ``success_height_m`` above the
            table top and the object touches the hand.
        failure: None on success, else one of :data:`FAILURES` (see execute_grasp).
        lift_m: Rise of the object's lowest point from the start to the end [m].
        touching: Object and hand in contact at the end.
        ik_pos_err_m: Largest tool position error of the IK solutions used [m] (of the
            failing one for ``ik_unreachable``).
        sim_s: Wall time spent, IK and simulation together [s].
        ik_s: Wall time of the IK part of ``sim_s`` [s].
        sim_time_s: Simulated time [s].
        frames: Number of times the frame callback was called.
        attempts: Approaches made (more than 1 only for retried grasps from above).
        q_grasp: (7,) joint angles of the grasp pose (empty if IK failed).
    """

    success: bool
    failure: str | None
    lift_m: float
    touching: bool
    ik_pos_err_m: float
    sim_s: float
    ik_s: float = 0.0
    sim_time_s: float = 0.0
    frames: int = 0
    attempts: int = 1
    q_grasp: np.ndarray = field(default_factory=lambda: np.zeros(0))


def lowest_z(model: mujoco.MjModel, data: mujoco.MjData, body: int) -> float:
    """World height of the lowest point of a body's collision geoms [m].

    Mesh geoms use their vertices, primitives the corners of their bounding box (exact
    for upright boxes and cylinders, slightly low for tilted ones).
    """
    z = np.inf
    for g in np.flatnonzero(model.geom_bodyid == body):
        if model.geom_contype[g] == 0 and model.geom_conaffinity[g] == 0:
            continue
        R = data.geom_xmat[g].reshape(3, 3)
        if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_MESH:
            m = model.geom_dataid[g]
            a, n = model.mesh_vertadr[m], model.mesh_vertnum[m]
            pts = model.mesh_vert[a : a + n]
        else:
            c, h = model.geom_aabb[g, :3], model.geom_aabb[g, 3:]
            signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
            pts = c + signs * h
        z = min(z, float(np.min(pts @ R[2] + data.geom_xpos[g, 2])))
    return z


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

    def top_tries():
        """(turn, shift) of the tries from above, one by one, as the last try's touches say.

        Each hand turn is tried first at the guess of the object's middle. When only
        F1/F2 or only the thumb came down on the object, it lies further that way: the
        same turn is tried again shifted ``top_shift_m`` towards it (never back: fingers
        on both sides mean the object is too long across this turn). When the hand
        closed with only one of F1 and F2 on the object, it lies to that finger's side:
        the turn is tried again shifted ``top_side_shift_m`` that way. At most
        ``top_max_shifts`` shifted tries per turn; a close that held only on the table
        goes on to the next turn.
        """
        for turn in settings.top_turns_deg:
            shift, side = np.zeros(2), 0
            for _ in range(settings.top_max_shifts + 1):
                landed, closed = yield (turn, shift.copy())
                if landed:
                    f1f2, f3 = bool(landed & {"f1", "f2"}), "f3" in landed
                    new_side = 1 if f1f2 and not f3 else -1 if f3 and not f1f2 else 0
                    if new_side == 0 or new_side == -side:
                        break
                    side = new_side
                    shift[0] += side * settings.top_shift_m
                    if len(landed) == 1 and not f3:  # one of F1/F2: that side too
                        shift[1] += (1 if "f1" in landed else -1) * settings.top_side_shift_m
                elif len(closed & {"f1", "f2"}) == 1:
                    shift[1] += (1 if "f1" in closed else -1) * settings.top_side_shift_m
                else:
                    break

    try:
        q_from = data.qpos[h.qpos].copy()
        if not plan.from_above:
            lift_from, *_ = attempt(plan, q_from, final=True)
        else:
            first, lift_from = plan, None
            gen = top_tries()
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

"""One grasp in MuJoCo: plan (IK), reach, approach, close, lift, hold, and judge it.

The executor needs only the compiled model and data of a scene that holds the WAM (names
prefixed as :class:`~grasp_sim.world.robot.RobotNames` says) and a free object body; it
does not know the Scene class. The arm tracks minimum-jerk joint trajectories through its
position servos (gravity is compensated by the bodies' ``gravcomp``).

Under the ``paper`` protocol every grasp is one approach. Under ``touch_retry`` a grasp
from above (a flat object) is made in careful tries that stop when a finger comes down on
the object, their hand turn and shift chosen by the touches of the try before
(:func:`~grasp_sim.control.touch.top_tries`), and ends with a blind try at the first guess
if none of them held the object. The criterion (``held``, ``lift_only``) judges the end.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import mujoco
import numpy as np

from grasp_sim.control.grasp_settings import (
    DEFAULT_GRASP,
    GraspProgress,
    GraspResult,
    GraspSettings,
    grasp_target,
)
from grasp_sim.control.holding import judge_grasp, perturb
from grasp_sim.control.runner import ArmRunner, SimUnstable, hold, line, smooth
from grasp_sim.control.touch import lowest_z, top_tries
from grasp_sim.failures import Failure
from grasp_sim.planning.plan import GraspPlan, plan_grasp
from grasp_sim.world import hand, layout
from grasp_sim.world.robot import HOME_QPOS, RobotHandles, RobotNames

Touches = tuple[frozenset[str], frozenset[str]]  # (came down on the object, touch it closed)
# Sent to the tries from above for a try IK cannot reach: fingers on both sides of the
# object, so the next try takes the next hand turn.
UNREACHABLE_TOUCHES = (frozenset({"f1", "f3"}), frozenset())


class GraspExecutor:
    """Grasps an object with the WAM and judges the outcome, in one scene, once.

    Building it resolves the robot and the object in the model and starts the arm runner
    (which counts frames and watches for MuJoCo warnings from then on); :meth:`run` makes
    the grasp. The steps of a grasp are methods, so a test can make them one by one.

    Args:
        model, data: A compiled scene with the robot (data is advanced in place).
        object_body: The object's body (name or id).
        settings: Timing, thresholds, IK and approach settings.
        rng: Source of the optional command noise.
        names: Robot names in the model (default prefix ``"wam/"``).
        on_frame: Called with ``data`` every ``frame_every`` physics steps (for videos).
        frame_every: Physics steps between frame callbacks.
        retarget: Called with the simulated time [s] before each step of an approach that
            is not careful; a (3,) point it returns becomes the new target (re-planned from
            where the arm is), None keeps the target (a moving object's closed loop).
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        *,
        object_body: int | str,
        settings: GraspSettings = DEFAULT_GRASP,
        rng: np.random.Generator,
        names: RobotNames | None = None,
        on_frame: Callable[[mujoco.MjData], None] | None = None,
        frame_every: int = 20,
        retarget: Callable[[float], np.ndarray | None] | None = None,
    ):
        self.progress = GraspProgress(t0=time.perf_counter(), sim0=data.time)
        self.retarget = retarget
        self.model, self.data, self.settings = model, data, settings
        names = names or RobotNames()
        self.handles = RobotHandles.from_model(model, names)
        # Every body of the robot's subtree (arm links and hand), for the strike watch.
        root = model.body_rootid[self.handles.hand_bodies[0]]
        self.robot_bodies = np.flatnonzero(model.body_rootid == root)
        self.body = model.body(object_body).id if isinstance(object_body, str) else int(object_body)
        self.fingers = {
            f: [model.body(names.name(b)).id for b in links]
            for f, links in hand.FINGER_BODIES.items()
        }
        self.parts = {**self.fingers, "palm": [self.handles.hand_bodies[0]]}
        # The contact checks made every control period, their geoms resolved once.
        self.robot_contacts = hand.BodyContacts(model, self.robot_bodies, self.body)
        self.hand_contacts = hand.BodyContacts(model, self.handles.hand_bodies, self.body)
        self.finger_contacts = {
            f: hand.BodyContacts(model, links, self.body) for f, links in self.fingers.items()
        }
        self.runner = ArmRunner.for_grasp(
            model, data, self.handles, settings, rng, on_frame, frame_every, prefix=names.prefix
        )

    def run(self, target_world: np.ndarray) -> GraspResult:
        """Grasps the object at ``target_world`` with an approach from the right and judges it.

        Sequence: IK (pre-grasp ``standoff_m`` to the right, straight approach, grasp,
        lift); a minimum-jerk joint move from the current pose to the pre-grasp, fingers
        tucked, and the pre-shape there; the straight approach; the hand closes fully;
        the hand rises ``lift_m``; a hold of ``hold_s``; under a criterion with a
        perturbation, the perturbation. The object's state is judged at the end of the
        lift and at the end. Under the ``touch_retry`` protocol a grasp from above may
        take up to ``top_max_tries + 1`` tries; under ``paper`` every grasp is one.

        Failure codes (:class:`~grasp_sim.failures.Failure` values):
            ``ik_unreachable``: IK did not converge (within its tolerances) for one of the
                pre-grasp, approach, grasp or lift poses; nothing was simulated.
            ``missed``: at the end of the lift the object is not held (its lowest point
                is below the success height, or it does not touch the hand).
            ``dropped``: held at the end of the lift, but not at the end (lost in the
                hold or the perturbation, or, under ``held``, no longer touched from
                opposite sides).
            ``sim_unstable``: a MuJoCo warning was raised, or a NaN or a joint speed above
                ``max_linear_speed`` / ``max_angular_speed`` appeared; the run stops there.

        Args:
            target_world: (3,) grasp point [m] in the world.

        Returns:
            GraspResult.

        Raises:
            ValueError: ``target_world`` is not a finite (3,) point.
            RuntimeError: The executor has already run (build one for each grasp).
        """
        target = grasp_target(target_world)
        if self.progress.plan is not None:
            raise RuntimeError("a GraspExecutor makes one grasp; build another")
        first = self.follow(self.plan(target))
        if not first.reachable:
            self.progress.attempts = 0
            return self.result(Failure.IK_UNREACHABLE, touching=False, lift_m=0.0)
        z0 = lowest_z(self.model, self.data, self.body)
        criterion = self.settings.criterion
        try:
            q_from = self.arm_q()
            if first.from_above and self.settings.protocol.touch_retries:
                lift_from = self.tries_from_above(target, first, q_from)
            else:
                lift_from = self.blind_try(first, q_from)
            self.lift(lift_from)
            lifted = self.held()[0]
            if self.settings.hold_after_miss or not self.lost():
                self.hold()
            if criterion.perturb and self.held()[0]:  # nothing to perturb otherwise
                p = self.progress.plan
                self.runner.stage = "perturb"
                perturb(self.runner, p.lift, 1.0, p.spread, criterion, stop=self.miss_stop())
        except SimUnstable:
            return self.result(Failure.SIM_UNSTABLE, touching=False, lift_m=0.0)
        return self.judge(lifted, z0)

    # Planning.

    def plan(
        self,
        target: np.ndarray,
        turn_deg: float = 0.0,
        shift_m: tuple[float, float] | np.ndarray = (0.0, 0.0),
        seed: np.ndarray = HOME_QPOS,
    ) -> GraspPlan:
        """IK of a grasp of ``target``; its wall time is added to ``progress.ik_s``.

        Args:
            target: (3,) grasp point [m].
            turn_deg: Hand turn about the vertical of a try from above [deg].
            shift_m: (2,) shift of a try from above along and across the closing
                direction [m].
            seed: IK start of the pre-grasp [rad].

        Returns:
            The plan (see :func:`~grasp_sim.planning.plan.plan_grasp`).
        """
        t = time.perf_counter()
        s = self.settings
        p = plan_grasp(
            target,
            approach=s.approach,
            ik=s.ik,
            lift_m=s.lift_m,
            approach_points=s.approach_waypoints,
            turn_deg=turn_deg,
            shift_m=shift_m,
            seed=seed,
        )
        self.progress.ik_s += time.perf_counter() - t
        return p

    def follow(self, p: GraspPlan) -> GraspPlan:
        """Makes ``p`` the plan the hand follows (the one the result reports)."""
        self.progress.plan = p
        self.progress.ik_pos_err_m = max(self.progress.ik_pos_err_m, p.ik_pos_err_m)
        return p

    # The steps of one try.

    def reach(self, p: GraspPlan, q_from: np.ndarray) -> None:
        """Minimum-jerk joint move from ``q_from`` to the pre-grasp, then the pre-shape.

        The arm moves with the fingers tucked (closed at spread 0, where they miss each
        other: the hand is no wider than the palm and strikes nothing on the way). At the
        pre-grasp the fingers open to the pre-shape; for a spread grip the thumb opens
        while F1 and F2 stand up along the palm normal, F1 and F2 then turn and open
        last, so that no finger swings through another or down into the table.
        """
        self.runner.stage = "reach"
        s, pre = self.settings, np.asarray(p.preshape, dtype=float)
        there, watch = hold(p.pregrasp), self.watch_strike
        self.runner.run(s.move_s, smooth(q_from, p.pregrasp), 1.0, hand.SPREAD_POWER, watch)
        if p.spread == hand.SPREAD_POWER:
            self.runner.run(s.preshape_s, there, pre, p.spread, watch)
            return
        # F1 and F2 stood up (tips over their spread axes) turn without sweeping over
        # the palm; the thumb opened first is out of their way.
        stand = hand.STAND_CLOSE
        self.runner.run(s.preshape_s, there, (stand, stand, pre[2]), hand.SPREAD_POWER, watch)
        self.runner.run(s.spread_s, there, (stand, stand, pre[2]), p.spread, watch)
        self.runner.run(s.preshape_s, there, pre, p.spread, watch)

    def watch_strike(self) -> bool:
        """Notes a touch of the object by any robot body before the approach (never stops
        the run)."""
        if not self.progress.struck:
            self.progress.struck = self.robot_contacts(self.data) > 0
        return False

    def approach(self, p: GraspPlan, careful: bool = False) -> frozenset[str]:
        """Straight approach from the pre-grasp to the grasp pose, the hand pre-shaped.

        Linear in joint space between close IK points: a straight line in space.

        Args:
            p: The plan.
            careful: Stop, hand still open, as soon as a finger touches the object (from
                above that means a finger came down on it).

        Returns:
            The fingers touching the object where a careful approach stopped (all three
            if none touches any more); empty if the hand reached the grasp pose.
        """
        self.runner.stage = "approach"
        stop = self.finger_down if careful else None
        step = self.settings.approach_s / len(p.approach)
        qa = p.pregrasp
        for i in range(len(p.approach)):
            if self.retarget is not None and not careful:
                p, qa = self.retargeted(p, qa)
            qb = p.approach[i]
            if not self.runner.run(step, line(qa, qb), p.preshape, p.spread, stop):
                return self.touching_fingers() or frozenset(self.fingers)
            qa = qb
        return frozenset()

    def retargeted(self, p: GraspPlan, qa: np.ndarray) -> tuple[GraspPlan, np.ndarray]:
        """The plan (and the joint vector the next approach step starts from) after asking
        ``retarget``: a new target's plan, from where the arm is, if IK reaches it with the
        same grip; else ``p`` and ``qa``."""
        target = self.retarget(self.data.time)
        if target is None:
            return p, qa
        new = self.plan(np.asarray(target, dtype=float), seed=self.arm_q())
        if not new.reachable or new.spread != p.spread:
            return p, qa
        return self.follow(new), self.arm_q()

    def close(self, p: GraspPlan) -> None:
        """Closes the hand at the grasp pose on a ramp, then holds it fully closed.

        Fingers that reach the object slowly do not kick it away.
        """
        self.runner.stage = "close"
        s = self.settings
        start = np.asarray(p.preshape, dtype=float)
        n = s.close_ramp_steps
        for i in range(1, n + 1):
            c = start + (1.0 - start) * i / n
            self.runner.run(s.close_ramp_s / n, hold(p.grasp), c, p.spread)
        self.runner.run(s.close_s, hold(p.grasp), 1.0, p.spread)

    def test_lift(self, p: GraspPlan) -> np.ndarray | None:
        """Raises a closed hand ``test_lift_m``: a pinch on a box's edges holds on the table,
        not in the air.

        Returns:
            The joint vector reached if F1 and F2 still hold the object between them,
            else None.
        """
        self.runner.stage = "test_lift"
        frac = self.settings.test_lift_m / self.settings.lift_m
        q_test = p.grasp + (p.lift - p.grasp) * frac
        self.runner.run(2 * frac * self.settings.lift_s, smooth(p.grasp, q_test), 1.0, p.spread)
        return q_test if self.straddled() else None

    def back_off(self, p: GraspPlan) -> None:
        """Opens the hand where it is and goes back to the pre-grasp in a straight line."""
        self.runner.stage = "back_off"
        here = self.arm_q()
        self.runner.run(self.settings.close_s / 2, hold(here), 0.0, p.spread)
        self.runner.run(self.settings.approach_s, line(here, p.pregrasp), 0.0, p.spread)

    def lift(self, q_from: np.ndarray) -> None:
        """Minimum-jerk rise from ``q_from`` to the followed plan's lift pose, hand closed."""
        self.runner.stage = "lift"
        p = self.progress.plan
        self.runner.run(self.settings.lift_s, smooth(q_from, p.lift), 1.0, p.spread)

    def hold(self) -> None:
        """Holds the hand closed at the lift pose for ``hold_s`` (without
        ``hold_after_miss``: until the object is lost for certain, see :meth:`lost`)."""
        self.runner.stage = "hold"
        p = self.progress.plan
        self.runner.run(self.settings.hold_s, hold(p.lift), 1.0, p.spread, self.miss_stop())

    def miss_stop(self) -> Callable[[], bool] | None:
        """The hold's and the perturbation's early stop: None under ``hold_after_miss``."""
        return None if self.settings.hold_after_miss else self.lost

    def lost(self) -> bool:
        """Whether the object neither touches the hand nor is raised: with the hand standing
        still at the lift pose (gravity only tilted), its grasp can no longer hold."""
        return not self.touching_hand() and not self.raised()

    # Tries.

    def blind_try(self, p: GraspPlan, q_from: np.ndarray) -> np.ndarray:
        """Reach, approach and close without stopping; returns the joint vector to lift from."""
        self.reach(p, q_from)
        self.approach(p)
        p = self.progress.plan  # the approach's retarget may have moved it
        self.close(p)
        return p.grasp

    def careful_try(self, p: GraspPlan, q_from: np.ndarray) -> tuple[np.ndarray | None, Touches]:
        """A try from above: a careful approach, the close and a test lift.

        A try given up (a finger came down on the object, the object is not between F1
        and F2 after the close, or no longer after the test lift) opens the hand and backs
        off to the pre-grasp.

        Returns:
            (the joint vector the lift goes on from, or None for a try given up; the
            fingers that came down on the object during the approach and the fingers
            touching it after the close).
        """
        self.reach(p, q_from)
        landed = self.approach(p, careful=True)
        closed = frozenset()
        if not landed:
            self.close(p)
            closed = self.touching_fingers()
            if self.straddled():
                q_test = self.test_lift(p)
                if q_test is not None:
                    return q_test, (landed, closed)
        self.back_off(p)
        return None, (landed, closed)

    def tries_from_above(
        self, target: np.ndarray, first: GraspPlan, q_from: np.ndarray
    ) -> np.ndarray:
        """Careful tries from above, as the touches of each say, then a blind one if needed.

        Args:
            target: (3,) grasp point [m].
            first: The plan of the first guess (first hand turn, no shift).
            q_from: Joint vector the arm starts from [rad].

        Returns:
            The joint vector the lift goes on from [rad].
        """
        s = self.settings
        tries = top_tries(s)
        nxt = next(tries)
        while nxt is not None and self.progress.attempts <= s.top_max_tries:
            turn, shift = nxt
            if (turn, *shift) == (s.top_turns_deg[0], 0, 0):
                p = first
            else:
                p = self.plan(target, turn_deg=turn, shift_m=shift, seed=first.pregrasp)
            touches = UNREACHABLE_TOUCHES
            if p.reachable:
                lift_from, touches = self.careful_try(self.follow(p), q_from)
                if lift_from is not None:
                    return lift_from
                q_from = p.pregrasp
                self.progress.attempts += 1
            try:
                nxt = tries.send(touches)
            except StopIteration:
                nxt = None
        # Nothing held: a last, blind try at the first guess.
        return self.blind_try(self.follow(first), q_from)

    # What the hand senses, and the verdict.

    def arm_q(self) -> np.ndarray:
        """(7,) arm joint angles now [rad] (a copy)."""
        return self.data.qpos[self.handles.qpos].copy()

    def touches(self, finger: str) -> bool:
        """Whether a link of ``finger`` ("f1", "f2" or "f3") touches the object."""
        return self.finger_contacts[finger](self.data) > 0

    def touching_fingers(self) -> frozenset[str]:
        """The fingers touching the object."""
        return frozenset(f for f in self.fingers if self.touches(f))

    def finger_down(self) -> bool:
        """Whether any finger touches the object (the stop of a careful approach)."""
        return bool(self.touching_fingers())

    def straddled(self) -> bool:
        """Whether the object is between F1 and F2: both touch it."""
        return self.touches("f1") and self.touches("f2")

    def held(self) -> tuple[bool, bool]:
        """(held: touching the hand and its lowest point ``success_height_m`` above the
        table; touching the hand)."""
        touching = self.touching_hand()
        return touching and self.raised(), touching

    def touching_hand(self) -> bool:
        """Whether any part of the hand touches the object."""
        return self.hand_contacts(self.data) > 0

    def raised(self) -> bool:
        """Whether the object's lowest point is ``success_height_m`` above the table."""
        high = lowest_z(self.model, self.data, self.body) - layout.TABLE_TOP_Z
        return high >= self.settings.success_height_m

    def judge(self, lifted: bool, z0: float) -> GraspResult:
        """The result at the end: success, ``dropped`` (held after the lift, not now) or
        ``missed``, by the settings' criterion.

        Args:
            lifted: The object was held at the end of the lift.
            z0: The object's lowest point before the grasp [m].
        """
        m, d, crit = self.model, self.data, self.settings.criterion
        v = judge_grasp(m, d, self.body, self.parts, self.held(), crit, lifted, z0)
        return self.result(
            v.failure, touching=v.touching, lift_m=v.lift_m, opposite=v.opposite, parts=v.parts
        )

    def result(self, failure: Failure | None, **end: Any) -> GraspResult:
        """The GraspResult of the grasp so far, ending with ``failure`` (None: success);
        ``end`` holds the end state as :meth:`GraspProgress.result` takes it."""
        r = self.runner
        return self.progress.result(failure, self.data.time, r.frames, stages=r.stages, **end)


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
    retarget: Callable[[float], np.ndarray | None] | None = None,
) -> GraspResult:
    """Grasps the object at ``target_world`` and judges it: :meth:`GraspExecutor.run`.

    Args:
        model, data: A compiled scene with the robot (data is advanced in place).
        target_world: (3,) grasp point [m] in the world.
        object_body: The object's body (name or id).
        settings: Timing, thresholds, IK and approach settings.
        rng: Source of the optional command noise.
        names: Robot names in the model (default prefix ``"wam/"``).
        on_frame: Called with ``data`` every ``frame_every`` physics steps (for videos).
        frame_every: Physics steps between frame callbacks.
        retarget: The closed loop's target updates (see :class:`GraspExecutor`).

    Returns:
        GraspResult (its ``failure`` a :class:`~grasp_sim.failures.Failure` value or None).
    """
    executor = GraspExecutor(
        model,
        data,
        object_body=object_body,
        settings=settings,
        rng=rng,
        names=names,
        on_frame=on_frame,
        frame_every=frame_every,
        retarget=retarget,
    )
    return executor.run(target_world)

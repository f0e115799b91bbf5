"""What one grasp takes and gives: :class:`GraspSettings` and :class:`GraspResult`."""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from grasp_sim.control.protocols import (
    HELD,
    PAPER,
    Criterion,
    Protocol,
    get_criterion,
    get_protocol,
)
from grasp_sim.planning.approach import DEFAULT_APPROACH, ApproachSettings
from grasp_sim.planning.ik import DEFAULT_IK, IKSettings


@dataclass(frozen=True)
class GraspSettings:
    """Timing and thresholds of a grasp (:class:`~grasp_sim.control.grasp.GraspExecutor`).

    Times are simulated seconds.

    Attributes:
        move_s: Home (or wherever the arm is) to the pre-grasp, the fingers tucked.
        preshape_s: At the pre-grasp the fingers open to the pre-shape in this time (the
            hand's motors take 0.7 s from closed to 40 deg).
        spread_s: Then F1 and F2 turn to the grip's spread in this time (0.25 s for
            90 deg at the datasheet's spread speed).
        approach_s: Straight approach from the pre-grasp to the grasp pose.
        approach_waypoints: IK points along the straight approach.
        close_ramp_s: The close command ramps from the pre-shape to fully closed over this
            time (about the real hand's closing time) in ``close_ramp_steps`` steps:
            fingers that reach the object slowly do not kick a light one away.
        close_ramp_steps: Steps of that ramp.
        close_s: Then the fully closed command is held this long before the lift.
        lift_m: Height the hand rises after closing [m].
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
        top_max_shifts: Shifted tries per hand turn at most.
        top_max_tries: Careful tries from above at most (``touch_retry`` protocol); if
            none held the object, one last try at the first guess closes without stopping
            and goes on to the lift (0: only that one).
        joint_noise_rad: Standard deviation of Gaussian noise on the commanded joint
            targets [rad], drawn from the caller's rng (0 = exact).
        hold_after_miss: Hold for ``hold_s`` and judge at the end also when, at the end
            of the lift, the object neither touches the hand nor is above the success
            height. False judges such a grasp there instead: its outcome (``missed``) is
            certain, since a hand standing still at the lift pose cannot raise an object
            it does not touch; so, likewise, does a hold or perturbation in which the
            object comes to neither touch the hand nor be raised (it was dropped). Only
            the end-state fields of its record (``lift_m``, and ``touching``, the hand
            parts touching) may change.
        ik: IK solver settings.
        approach: Grasp pose offsets.
        protocol: What the robot may do to get hold of the object (a preset or its
            name: ``paper``, ``touch_retry``).
        criterion: What counts as holding it (a preset or its name: ``held``,
            ``lift_only``).
    """

    move_s: float = 1.0
    preshape_s: float = 0.8
    spread_s: float = 0.3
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
    hold_after_miss: bool = True
    ik: IKSettings = DEFAULT_IK
    approach: ApproachSettings = DEFAULT_APPROACH
    protocol: Protocol = PAPER
    criterion: Criterion = HELD

    def __post_init__(self) -> None:
        # Names (a config's strings) become presets; an unknown one is a UnknownNameError.
        object.__setattr__(self, "protocol", get_protocol(self.protocol))
        object.__setattr__(self, "criterion", get_criterion(self.criterion))


DEFAULT_GRASP = GraspSettings()


@dataclass(frozen=True)
class GraspResult:
    """Outcome of a grasp (:meth:`~grasp_sim.control.grasp.GraspExecutor.run`).

    Attributes:
        success: The object's lowest point ends at least ``success_height_m`` above the
            table top and the object touches the hand; under the ``held`` criterion
            also from opposite sides, after the perturbation.
        failure: None on success, else the value of one of
            :data:`~grasp_sim.failures.EXECUTOR_FAILURES` (see ``GraspExecutor.run``).
        lift_m: Rise of the object's lowest point from the start to the end [m].
        touching: Object and hand in contact at the end.
        ik_pos_err_m: Largest tool position error of the IK solutions used [m] (of the
            failing one for ``ik_unreachable``).
        sim_s: Wall time spent, IK and simulation together [s].
        ik_s: Wall time of the IK part of ``sim_s`` [s].
        sim_time_s: Simulated time [s].
        frames: Number of times the frame callback was called.
        attempts: Approaches made (more than 1 only for retried grasps from above); 0
            if IK failed before any.
        q_grasp: (7,) joint angles of the grasp pose (empty if IK failed).
        opposing: Hand parts touched the object from opposite sides at the end.
        parts: The hand parts touching the object at the end (f1, f2, f3, palm).
        struck_before_approach: The robot (arm or hand) touched the object on its way to
            the pre-grasp or while pre-shaping there.
        stages: Per stage of the grasp (reach, approach, close, lift, hold, perturb,
            and test_lift and back_off of tries from above): (wall time [s], simulated
            time [s]) spent stepping in it.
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
    opposing: bool = False
    parts: tuple[str, ...] = ()
    struck_before_approach: bool = False
    stages: dict[str, tuple[float, float]] = field(default_factory=dict)


def grasp_target(target_world: Any) -> np.ndarray:
    """A grasp point as a (3,) float array [m].

    Raises:
        ValueError: It is not a finite (3,) point.
    """
    target = np.asarray(target_world, dtype=float)
    if target.shape != (3,) or not np.all(np.isfinite(target)):
        raise ValueError(f"target_world must be a finite (3,) point, got {target_world!r}")
    return target


@dataclass
class GraspProgress:
    """What an executor has done so far: the plan it follows, IK spent, approaches made.

    Attributes:
        t0: Wall clock when the executor was built [s] (``time.perf_counter``).
        sim0: Simulated time when the executor was built [s].
        plan: The plan the hand follows (the latest reachable try's); None before planning.
            Anything with ``grasp`` (joint angles) and ``reachable``.
        ik_s: Wall time spent in IK [s].
        ik_pos_err_m: Largest tool position error of the IK solutions used [m].
        attempts: Approaches made, counting the one under way.
        struck: The robot (arm or hand) touched the object while moving to the pre-grasp or
            pre-shaping there, before any approach (a plan a real robot could not follow).
    """

    t0: float
    sim0: float
    plan: Any = None
    ik_s: float = 0.0
    ik_pos_err_m: float = 0.0
    attempts: int = 1
    struck: bool = False

    def result(
        self,
        failure: Any,
        sim_time: float,
        frames: int,
        *,
        touching: bool,
        lift_m: float,
        opposite: bool = False,
        parts: Sequence[str] = (),
        stages: Mapping[str, Sequence[float]] | None = None,
    ) -> GraspResult:
        """The GraspResult of the grasp so far, ending with ``failure`` (a
        :class:`~grasp_sim.failures.Failure`; None: success).

        Args:
            failure: How it failed, or None.
            sim_time: The simulated time now [s] (``data.time``).
            frames: Frame callbacks made so far.
            touching, lift_m, opposite, parts: The end state (see :class:`GraspResult`).
            stages: Stage -> (wall time [s], simulated time [s]) (the runner's), if kept.
        """
        p = self.plan
        return GraspResult(
            success=failure is None,
            failure=None if failure is None else failure.value,
            lift_m=lift_m,
            touching=touching,
            ik_pos_err_m=self.ik_pos_err_m,
            sim_s=time.perf_counter() - self.t0,
            ik_s=self.ik_s,
            sim_time_s=sim_time - self.sim0,
            frames=frames,
            attempts=self.attempts,
            q_grasp=p.grasp if p is not None and p.reachable else np.zeros(0),
            opposing=opposite,
            parts=tuple(sorted(parts)),
            struck_before_approach=self.struck,
            stages={k: (v[0], v[1]) for k, v in (stages or {}).items()},
        )

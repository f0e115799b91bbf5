"""One grasp with a parallel gripper (the Panda's, a URDF robot's): the paper protocol's
steps and verdict for a hand that only opens and closes.

The steps are the WAM's (:class:`grasp_sim.control.grasp.GraspExecutor`): plan on the
robot's own Pinocchio model (:mod:`grasp_sim.planning.gripper_plan`), a minimum-jerk move to
the pre-grasp with the gripper open, the straight approach, the gripper closing on a ramp,
the lift, the hold and, under a criterion with one, the perturbation; the object is judged at
the end of the lift and at the end by the same criterion (``held``: held and touched from
opposite sides; ``lift_only``: held). A parallel gripper has no touch-guided tries from
above: every grasp is one approach, whatever the protocol.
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
from grasp_sim.control.touch import lowest_z
from grasp_sim.failures import Failure
from grasp_sim.planning.gripper_plan import (
    DEFAULT_GRIPPER_APPROACH,
    GripperApproachSettings,
    GripperPlan,
    plan_gripper_grasp,
)
from grasp_sim.world import hand, layout
from grasp_sim.world.robots.in_scene import RobotIndices
from grasp_sim.world.robots.robot_spec import RobotSpec


class GripperDrive:
    """A parallel gripper as :class:`~grasp_sim.control.runner.ArmRunner` drives a hand: a
    closure target 0 (open) .. 1 (closed) becomes the gripper actuator's command at once
    (the URDF robot's servo does the rest); a spread is ignored.

    Args:
        data: The scene's data.
        robot, at: The robot and its indices in the model.
    """

    def __init__(self, data: mujoco.MjData, robot: RobotSpec, at: RobotIndices):
        self.data, self.robot, self.act = data, robot, at.gripper_act

    def command(self, close: float | tuple[float, float, float], spread: float = 0.0) -> None:
        self.data.ctrl[self.act] = self.robot.gripper_ctrl(float(np.max(close)))

    def update(self) -> None:
        """Nothing to do between commands."""


class ParallelGraspExecutor:
    """Grasps an object with a parallel-gripper robot and judges the outcome, once.

    Args:
        model, data: A compiled scene with the robot (names prefixed ``robot.prefix``).
        robot: The robot.
        object_body: The object's body (name or id).
        settings: Timing, thresholds, IK and criterion (its WAM approach offsets unused).
        rng: Source of the optional command noise.
        approach: The parallel gripper's pose offsets.
        on_frame: Called with ``data`` every ``frame_every`` physics steps (for videos).
        frame_every: Physics steps between frame callbacks.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        robot: RobotSpec,
        *,
        object_body: int | str,
        settings: GraspSettings = DEFAULT_GRASP,
        rng: np.random.Generator,
        approach: GripperApproachSettings = DEFAULT_GRIPPER_APPROACH,
        on_frame: Callable[[mujoco.MjData], None] | None = None,
        frame_every: int = 20,
    ):
        self.progress = GraspProgress(t0=time.perf_counter(), sim0=data.time)
        self.model, self.data, self.robot, self.settings = model, data, robot, settings
        self.approach_settings = approach
        self.at = RobotIndices.from_model(model, robot)
        self.body = model.body(object_body).id if isinstance(object_body, str) else int(object_body)
        self.parts = {f"finger{i + 1}": [b] for i, b in enumerate(self.at.fingertips)}
        tips = set(self.at.fingertips.tolist())
        self.parts["palm"] = [b for b in self.at.hand_bodies if b not in tips]
        # The contact checks made every control period, their geoms resolved once.
        self.robot_contacts = hand.BodyContacts(model, self.at.robot_bodies, self.body)
        self.hand_contacts = hand.BodyContacts(model, self.at.hand_bodies, self.body)
        drive = GripperDrive(data, robot, self.at)
        self.runner = ArmRunner.for_grasp(
            model, data, self.at, settings, rng, on_frame, frame_every, hand=drive
        )

    def run(
        self,
        target_world: np.ndarray,
        view_from: np.ndarray | None = None,
        centre_xy: np.ndarray | None = None,
    ) -> GraspResult:
        """Plans, moves, approaches, closes, lifts, holds (and perturbs) and judges.

        Failure codes: as :meth:`grasp_sim.control.grasp.GraspExecutor.run`
        (``ik_unreachable``, ``missed``, ``dropped``, ``sim_unstable``).

        Args:
            target_world: (3,) grasp point [m] in the world.
            view_from: (3,) position of the camera that picked it [m] (the side approach
                follows the surface normal there, :mod:`grasp_sim.planning.gripper_plan`).
            centre_xy: (2,) the object's middle near the point [m], from stereo (the side
                approach goes towards it).

        Raises:
            ValueError: ``target_world`` is not a finite (3,) point.
        """
        target = grasp_target(target_world)
        t = time.perf_counter()
        s = self.settings
        self.progress.plan = p = plan_gripper_grasp(
            self.robot,
            target,
            approach=self.approach_settings,
            ik=s.ik,
            lift_m=s.lift_m,
            approach_points=s.approach_waypoints,
            view_from=view_from,
            centre_xy=centre_xy,
        )
        self.progress.ik_s = time.perf_counter() - t
        self.progress.ik_pos_err_m = p.ik_pos_err_m
        if not p.reachable:
            self.progress.attempts = 0
            return self.result(Failure.IK_UNREACHABLE, touching=False, lift_m=0.0)
        z0 = lowest_z(self.model, self.data, self.body)
        try:
            self.steps(p)
            lifted = self.held()[0]
            self.runner.run(s.hold_s, hold(p.lift), 1.0, 0.0)
            if s.criterion.perturb and self.held()[0]:
                perturb(self.runner, p.lift, 1.0, 0.0, s.criterion)
        except SimUnstable:
            return self.result(Failure.SIM_UNSTABLE, touching=False, lift_m=0.0)
        return self.judge(lifted, z0)

    def steps(self, p: GripperPlan) -> None:
        """Move and straight approach (gripper open), closing ramp, full close, lift."""
        s, r = self.settings, self.runner
        q0 = self.data.qpos[self.at.qpos].copy()
        r.run(s.move_s, smooth(q0, p.pregrasp), 0.0, 0.0, self.watch_strike)
        qa = p.pregrasp
        for qb in p.approach:
            r.run(s.approach_s / len(p.approach), line(qa, qb), 0.0, 0.0)
            qa = qb
        n = s.close_ramp_steps
        for i in range(1, n + 1):  # slowly: fingers that arrive fast kick the object away
            r.run(s.close_ramp_s / n, hold(p.grasp), i / n, 0.0)
        r.run(s.close_s, hold(p.grasp), 1.0, 0.0)
        r.run(s.lift_s, smooth(p.grasp, p.lift), 1.0, 0.0)

    def watch_strike(self) -> bool:
        """Notes a touch of the object by the robot before the approach (never stops)."""
        if not self.progress.struck:
            self.progress.struck = self.robot_contacts(self.data) > 0
        return False

    def held(self) -> tuple[bool, bool]:
        """(held: touching the hand and ``success_height_m`` above the table; touching)."""
        touching = self.hand_contacts(self.data) > 0
        high = lowest_z(self.model, self.data, self.body) - layout.TABLE_TOP_Z
        return touching and high >= self.settings.success_height_m, touching

    def judge(self, lifted: bool, z0: float) -> GraspResult:
        """Success, ``dropped`` (held after the lift, not now) or ``missed``, by the criterion."""
        m, d, crit = self.model, self.data, self.settings.criterion
        v = judge_grasp(m, d, self.body, self.parts, self.held(), crit, lifted, z0)
        return self.result(
            v.failure, touching=v.touching, lift_m=v.lift_m, opposite=v.opposite, parts=v.parts
        )

    def result(self, failure: Failure | None, **end: Any) -> GraspResult:
        """The GraspResult of the grasp, ending with ``failure`` (None: success); ``end``
        holds the end state as :meth:`GraspProgress.result` takes it (no stage timings)."""
        return self.progress.result(failure, self.data.time, self.runner.frames, **end)

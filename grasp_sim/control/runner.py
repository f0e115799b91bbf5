"""Steps a scene while an arm follows joint paths, watching for a blow-up.

The arm's position servos get velocity feed-forward (they then track like PD controllers);
the hand's motors (:class:`~grasp_sim.control.hand_drive.HandDrive`) get its closure and
spread; every control period the state is checked for MuJoCo
warnings, NaNs and runaway speeds.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any, Protocol

import mujoco
import numpy as np

from grasp_sim.control.grasp_settings import GraspSettings
from grasp_sim.control.hand_drive import (
    DEFAULT_HAND_DRIVE,
    HandDrive,
    HandDriveSettings,
    control_kernels,
)
from grasp_sim.world.robot import PREFIX, RobotHandles

Path = Callable[[float], np.ndarray]  # phase s in [0, 1] -> (7,) joint target [rad]


def min_jerk_weight(s: float) -> float:
    """The minimum-jerk blend 10 s^3 - 15 s^4 + 6 s^5 at phase s, clipped to [0, 1]."""
    s = min(max(float(s), 0.0), 1.0)  # np.clip's result, without its per-call overhead
    return 10 * s**3 - 15 * s**4 + 6 * s**5


def min_jerk(q0: np.ndarray, q1: np.ndarray, s: float) -> np.ndarray:
    """Minimum-jerk interpolation between q0 and q1 at phase s in [0, 1]."""
    return q0 + (q1 - q0) * min_jerk_weight(s)


class Blend:
    """A joint path ``qa + (qb - qa) * weight(s)``: called at one phase, or
    :meth:`at` many at once (the runner's targets of a whole phase in one array: the same
    float64 operations element by element, so the same values, without a Python call
    a control period)."""

    def __init__(self, qa: np.ndarray, qb: np.ndarray, weight: Callable[[float], float]):
        self.qa, self.delta, self.weight = qa, qb - qa, weight

    def __call__(self, s: float) -> np.ndarray:
        return self.qa + self.delta * self.weight(s)

    def at(self, phases: list[float]) -> np.ndarray:
        """(len(phases), n) targets."""
        w = np.array([self.weight(s) for s in phases])
        return self.qa + self.delta * w[:, None]


def line(qa: np.ndarray, qb: np.ndarray) -> Blend:
    """Straight line in joint space from qa to qb."""
    return Blend(qa, qb, float)


def smooth(qa: np.ndarray, qb: np.ndarray) -> Blend:
    """Minimum-jerk path from qa to qb (at rest at both ends)."""
    return Blend(qa, qb, min_jerk_weight)


class Hold(Blend):
    """Stay at q: the same target at every phase."""

    def __init__(self, q: np.ndarray):
        super().__init__(q, q, lambda s: 0.0)

    def __call__(self, s: float) -> np.ndarray:
        return self.qa

    def at(self, phases: list[float]) -> np.ndarray:
        return np.broadcast_to(self.qa, (len(phases), len(self.qa)))


def hold(q: np.ndarray) -> Hold:
    """Stay at q."""
    return Hold(q)


def path_at(arm: Path, phases: list[float]) -> np.ndarray:
    """Targets of ``arm`` at ``phases`` (N, n): :meth:`Blend.at`, or a call for each."""
    if isinstance(arm, Blend):
        return arm.at(phases)
    return np.array([arm(s) for s in phases], dtype=float)


def led_targets(arm: Path, n: int, duration: float, lead: np.ndarray) -> np.ndarray:
    """The servo targets of ``n`` control periods along ``arm`` over ``duration`` [s]: the
    path at each period's end, led by ``lead`` times its speed over the period (a central
    difference), (n, joints)."""
    if isinstance(arm, Hold):  # every period's target is the same one
        q = arm.qa
        return np.broadcast_to(q + lead * ((q - q) * n / duration), (n, len(q)))
    phases = [(i + 1) / n for i in range(n)]
    ahead = path_at(arm, [min(1.0, s + 0.5 / n) for s in phases])
    behind = path_at(arm, [s - 0.5 / n for s in phases])
    return path_at(arm, phases) + lead * ((ahead - behind) * n / duration)


class HandCommand(Protocol):
    """What the runner drives a hand through: a closure (and spread) target, then an update
    every control period."""

    def command(self, close: float | tuple[float, float, float], spread: float) -> None: ...

    def update(self) -> None: ...


class SimUnstable(Exception):
    """The simulation blew up (MuJoCo warning, NaN or runaway speed)."""


class ArmRunner:
    """Steps the scene with arm and hand targets, watching for instability.

    Args:
        model, data: The scene (data is advanced in place).
        handles: The robot's indices in ``model`` (its ``arm_act`` is all the runner reads).
        control_every: Physics steps per control update.
        max_linear_speed: Free/slide joint speed [m/s] above which the run is unstable.
        max_angular_speed: Rotational speed [rad/s] above which the run is unstable.
        joint_noise_rad: Std of Gaussian noise on the arm targets [rad] (0 = none).
        rng: Source of that noise.
        on_frame: Called with ``data`` every ``frame_every`` physics steps.
        prefix: The robot's name prefix in the model.
        hand_drive: Speeds and breakaway of the hand's motors.
        hand: What drives the hand instead of the BarrettHand's motors: anything with
            ``command(close, spread)`` (a new target) and ``update()`` (once a control
            period), such as a parallel gripper's
            :class:`~grasp_sim.control.parallel_grasp.GripperDrive`; ``prefix`` and
            ``hand_drive`` are then unused.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        handles: RobotHandles,
        *,
        control_every: int,
        max_linear_speed: float,
        max_angular_speed: float,
        joint_noise_rad: float = 0.0,
        rng: np.random.Generator | None = None,
        on_frame: Callable[[mujoco.MjData], None] | None = None,
        frame_every: int = 20,
        prefix: str = PREFIX,
        hand_drive: HandDriveSettings = DEFAULT_HAND_DRIVE,
        hand: HandCommand | None = None,
    ):
        self.model, self.data, self.h = model, data, handles
        self.control_every, self.noise, self.rng = control_every, joint_noise_rad, rng
        self.max_linear, self.max_angular = max_linear_speed, max_angular_speed
        self.on_frame, self.frame_every = on_frame, frame_every
        self.dt = model.opt.timestep * control_every
        self.hand = hand or HandDrive(model, data, prefix=prefix, dt=self.dt, settings=hand_drive)
        # Views of the live warning counts and velocities, checked every period by a
        # compiled loop (control.kernels.steady: ~0.3 us, numpy's calls on arrays this small
        # cost ten times that).
        self.warnings, self.qvel = data.warning.number, data.qvel
        self.warnings0 = self.warnings.copy()
        self.steady = control_kernels().steady
        # Velocity feed-forward: a position servo kp (q* - q) - kv qdot lags a moving target
        # by kv/kp * qdot*; commanding q* + kv/kp * qdot* turns it into a PD tracker.
        kp = model.actuator_gainprm[handles.arm_act, 0]
        kv = -model.actuator_biasprm[handles.arm_act, 2]
        self.lead = kv / kp
        self.linear = np.zeros(model.nv, dtype=bool)
        for j in range(model.njnt):
            adr = model.jnt_dofadr[j]
            if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE:
                self.linear[adr : adr + 3] = True
            elif model.jnt_type[j] == mujoco.mjtJoint.mjJNT_SLIDE:
                self.linear[adr] = True
        # The speed bound of each dof (one comparison a period; _check says which was hit).
        self.limit = np.where(self.linear, max_linear_speed, max_angular_speed).astype(float)
        self.frames = 0
        self.steps = 0
        self.stage = "other"  # the grasp stage the steps are counted in (set by the executor)
        self.stages: dict[str, list[float]] = {}  # stage -> [wall time [s], simulated time [s]]

    @classmethod
    def for_grasp(
        cls,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        handles: RobotHandles,
        settings: GraspSettings,
        rng: np.random.Generator,
        on_frame: Callable[[mujoco.MjData], None] | None = None,
        frame_every: int = 20,
        **hand: Any,
    ) -> ArmRunner:
        """A runner with a grasp's control period, speed bounds and joint noise; ``hand``
        holds ``prefix``, ``hand_drive`` or ``hand`` as the constructor takes them."""
        return cls(
            model,
            data,
            handles,
            control_every=settings.control_every,
            max_linear_speed=settings.max_linear_speed,
            max_angular_speed=settings.max_angular_speed,
            joint_noise_rad=settings.joint_noise_rad,
            rng=rng,
            on_frame=on_frame,
            frame_every=frame_every,
            **hand,
        )

    def run(
        self,
        duration: float,
        arm: Path,
        close: float | tuple[float, float, float],
        spread: float,
        stop: Callable[[], bool] | None = None,
    ) -> bool:
        """Runs ``duration`` simulated seconds along ``arm`` with the hand at ``close``.

        Args:
            duration: [s].
            arm: Joint path over the phase s in [0, 1].
            close: Hand closure 0..1, one value or (F1, F2, F3).
            spread: F1/F2 spread [rad].
            stop: Checked every control period; the run ends early when it is true.

        Returns:
            False if ``stop()`` ended the run early, else True.

        Raises:
            SimUnstable: A warning, NaN or runaway speed appeared.
        """
        t0, sim0 = time.perf_counter(), self.data.time
        try:
            return self._run(duration, arm, close, spread, stop)
        finally:
            spent = self.stages.setdefault(self.stage, [0.0, 0.0])
            spent[0] += time.perf_counter() - t0
            spent[1] += self.data.time - sim0

    def _run(
        self,
        duration: float,
        arm: Path,
        close: float | tuple[float, float, float],
        spread: float,
        stop: Callable[[], bool] | None,
    ) -> bool:
        n = max(1, int(round(duration / self.dt)))
        d = self.data
        self.hand.command(close, spread)
        targets = led_targets(arm, n, duration, self.lead)  # every period's at once
        for i in range(n):
            q = targets[i]
            if self.noise > 0:
                q = q + self.rng.normal(0.0, self.noise, q.shape)
            d.ctrl[self.h.arm_act] = q
            self.hand.update()
            mujoco.mj_step(self.model, d, nstep=self.control_every)
            self.steps += self.control_every
            self._check()
            if self.on_frame is not None and self.steps % self.frame_every < self.control_every:
                self.on_frame(d)
                self.frames += 1
            if stop is not None and stop():
                return False
        return True

    def _check(self) -> None:
        if self.steady(self.warnings, self.warnings0, self.qvel, self.limit):
            return
        if not np.array_equal(self.warnings, self.warnings0):
            raise SimUnstable("MuJoCo warning")
        speed = np.abs(self.qvel)
        if not np.all(np.isfinite(speed)):
            raise SimUnstable("NaN")
        if np.any(speed[self.linear] > self.max_linear) or np.any(
            speed[~self.linear] > self.max_angular
        ):
            raise SimUnstable("runaway speed")

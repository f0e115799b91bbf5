"""The BarrettHand's motors: finger and spread speeds and the TorqueSwitch, every control period.

Each finger has one motor; MuJoCo sees it as a position servo on each of the finger's two
joints (``assets/wam/wam.xml``). :class:`HandDrive` keeps the motor's angle (in proximal
radians), moves it towards the command at the datasheet speed, and sets the servos:

- clutch engaged: proximal at the motor angle, distal at a third of it (the 125:1 and
  93.75:1 gear ratios). A motor whose links are blocked stalls: it runs at most
  ``stall_lag_rad`` ahead of either link.
- breakaway: when the proximal servo reaches the breakaway torque (its force cap) while
  the link stands still, the clutch slips. The proximal is then held where it stopped by an
  equality constraint (its worm gear is not backdrivable) and the motor winds only the
  distal on, at 4/3 of its engaged rate, to its stop or until it stalls on the object.
- an opening command re-engages the clutch: the proximal is released and both links
  follow the motor back from where the proximal stands.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from grasp_sim.world import hand


@dataclass(frozen=True)
class HandDriveSettings:
    """Speeds and the breakaway test of :class:`HandDrive`.

    Attributes:
        finger_speed: Motor speed in proximal radians per second: 140 deg in 1.0 s, the
            datasheet's open-to-close time [rad/s].
        spread_speed: 180 deg in 0.5 s, the datasheet's spread time [rad/s].
        stall_lag_rad: A motor runs at most this far ahead of its links (stall) [rad];
            times the proximal servo's kp it must exceed the breakaway torque.
        breakaway_fraction: The clutch slips when the proximal servo's force reaches this
            fraction of its cap (the breakaway torque in wam.xml) ...
        blocked_speed: ... while the proximal moves slower than this [rad/s].
    """

    finger_speed: float = np.deg2rad(140.0) / 1.0
    spread_speed: float = np.pi / 0.5
    stall_lag_rad: float = 0.2
    breakaway_fraction: float = 0.95
    blocked_speed: float = 0.3


DEFAULT_HAND_DRIVE = HandDriveSettings()


class HandDrive:
    """Runs the hand's four motors in a compiled scene; call :meth:`update` every period.

    Args:
        model, data: The scene (``data.ctrl`` and the lock constraints are written).
        prefix: Name prefix of the robot in the model (``"wam/"`` once attached).
        dt: Control period [s].
        settings: Speeds and the breakaway test.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        *,
        prefix: str,
        dt: float,
        settings: HandDriveSettings = DEFAULT_HAND_DRIVE,
    ):
        self.model, self.data, self.dt, self.settings = model, data, dt, settings
        act = {a: model.actuator(prefix + a).id for a in hand.HAND_ACTUATORS}
        self.spread_act = act["spread"]
        self.prox_act = np.array([act[f + "_prox"] for f in hand.FINGERS])
        self.dist_act = np.array([act[f + "_dist"] for f in hand.FINGERS])
        joints = [model.joint(prefix + f + "_prox") for f in hand.FINGERS]
        self.prox_q = np.array([j.qposadr[0] for j in joints])
        self.prox_v = np.array([j.dofadr[0] for j in joints])
        joints = [model.joint(prefix + f + "_dist") for f in hand.FINGERS]
        self.dist_q = np.array([j.qposadr[0] for j in joints])
        self.spread_q = model.joint(prefix + "f1_spread").qposadr[0]
        self.locks = np.array([model.equality(prefix + hand.LOCKS[f]).id for f in hand.FINGERS])
        # One update is a compiled call (grasp_sim.control.kernels) on the data's live arrays
        # and three small vectors: the drive's state, its parameters and its indices.
        self.qpos, self.qvel, self.ctrl = data.qpos, data.qvel, data.ctrl
        self.eq_data, self.eq_active = model.eq_data, data.eq_active
        self.kernels = control_kernels()
        k = self.kernels
        self.params = np.zeros(k.PARAMS_SIZE)
        self.params[: k.SERVO] = (
            settings.spread_speed * dt,
            settings.finger_speed * dt,
            settings.stall_lag_rad,
            settings.breakaway_fraction,
            settings.blocked_speed,
            hand.DIST_RATIO,
            hand.DIST_MAX,
            hand.PROX_MAX,
        )
        for f, a in enumerate(self.prox_act):
            o = k.SERVO + f * k.SERVO_SIZE
            self.params[o : o + k.SERVO_SIZE] = (
                model.actuator_gainprm[a, 0],
                model.actuator_biasprm[a, 1],
                model.actuator_biasprm[a, 2],
                *model.actuator_forcerange[a],
            )
        read = np.column_stack([self.prox_act, self.prox_q, self.prox_v, self.dist_q, self.locks])
        # The targets one update writes, in its order: spread, then each finger's pair.
        write = [self.spread_act, *np.column_stack([self.prox_act, self.dist_act]).ravel()]
        self.index = np.concatenate([read.ravel(), write]).astype(np.int64)
        self.out = np.zeros(7)
        self.state = np.zeros(k.STATE_SIZE)
        self.state[k.MOTOR : k.MOTOR + 3] = data.qpos[self.prox_q]  # [rad], proximal radians
        self.state[k.SPREAD] = data.qpos[self.spread_q]
        self.command(self.state[k.MOTOR : k.MOTOR + 3] / hand.PROX_MAX, self.state[k.SPREAD])
        data.eq_active[self.locks] = 0
        data.ctrl[self.prox_act] = data.qpos[self.prox_q]
        data.ctrl[self.dist_act] = data.qpos[self.dist_q]
        data.ctrl[self.spread_act] = self.state[k.SPREAD]

    @property
    def broken(self) -> list[bool]:
        """Whether each finger's clutch has slipped (F1, F2, F3)."""
        k = self.kernels
        return [bool(b) for b in self.state[k.BROKEN : k.BROKEN + 3]]

    def command(self, close: float | np.ndarray, spread: float) -> None:
        """Sets the targets: closure 0..1 (one value or F1, F2, F3) and spread [rad]."""
        c = np.broadcast_to(np.clip(np.asarray(close, dtype=float), 0.0, 1.0), (3,))
        k = self.kernels
        self.state[k.TARGET : k.TARGET + 3] = c * hand.PROX_MAX
        self.state[k.SPREAD_TARGET] = float(np.clip(spread, 0.0, np.pi))

    def update(self) -> None:
        """Advances the motors one control period and writes the servo targets (clutch
        engaged, stalled or slipped as the module docstring says)."""
        self.kernels.hand_update(
            self.state,
            self.params,
            self.index,
            self.qpos,
            self.qvel,
            self.ctrl,
            self.eq_data,
            self.eq_active,
            self.out,
        )


def control_kernels():
    """The compiled kernels of a control period (:mod:`grasp_sim.control.kernels`), every
    signature compiled or loaded from numba's cache once per process."""
    from grasp_sim.compiled import compiled_module

    return compiled_module("grasp_sim.control.kernels", call_every_signature)


def call_every_signature(kernels) -> None:
    """Calls each kernel once with the types a scene's arrays have (float64 state and
    parameters, int64 indices, the model's float64 eq_data, the data's bool eq_active, and
    its warning counts: a strided int32 view into the warning structs)."""
    state, params = np.zeros(kernels.STATE_SIZE), np.zeros(kernels.PARAMS_SIZE)
    params[kernels.DIST_RATIO] = 1.0
    index = np.zeros(kernels.INDEX_SIZE, dtype=np.int64)
    q = np.zeros(3)
    eq_data, eq_active = np.zeros((1, 12)), np.zeros(1, dtype=bool)
    kernels.hand_update(state, params, index, q, q, q.copy(), eq_data, eq_active, np.zeros(7))
    warnings = np.zeros(16, dtype=np.int32)[::2]
    kernels.steady(warnings, warnings.copy(), q, q)

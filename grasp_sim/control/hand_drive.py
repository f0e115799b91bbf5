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
        self.model, self.data, self.dt, self.s = model, data, dt, settings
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
        # Every control period reads and writes a few entries: the state is held as Python
        # numbers (and the data arrays' views kept), since numpy scalar arithmetic costs ten
        # times a float's. The arithmetic is the same in float64, so the values are too.
        self.qpos, self.qvel, self.ctrl = data.qpos, data.qvel, data.ctrl
        self.servo = [
            (
                float(model.actuator_gainprm[a, 0]),
                float(model.actuator_biasprm[a, 1]),
                float(model.actuator_biasprm[a, 2]),
                float(model.actuator_forcerange[a, 0]),
                float(model.actuator_forcerange[a, 1]),
            )
            for a in self.prox_act
        ]
        # Each finger's proximal actuator, proximal qpos and dof and distal qpos.
        self.read = [
            (int(a), int(q), int(v), int(dq))
            for a, q, v, dq in zip(
                self.prox_act, self.prox_q, self.prox_v, self.dist_q, strict=True
            )
        ]
        # The targets one update writes, in its order: spread, then each finger's pair.
        self.write_act = np.array(
            [self.spread_act, *np.column_stack([self.prox_act, self.dist_act]).ravel()]
        )
        self.spread_step = settings.spread_speed * dt
        self.finger_step = settings.finger_speed * dt
        self.motor = [float(x) for x in data.qpos[self.prox_q]]  # [rad], in proximal radians
        self.broken = [False, False, False]
        self.held_at = [0.0, 0.0, 0.0]  # proximal angle where each broke away [rad]
        self.spread = float(data.qpos[self.spread_q])
        self.command(np.array(self.motor) / hand.PROX_MAX, self.spread)
        data.eq_active[self.locks] = 0
        data.ctrl[self.prox_act] = self.motor
        data.ctrl[self.dist_act] = data.qpos[self.dist_q]
        data.ctrl[self.spread_act] = self.spread

    def command(self, close: float | np.ndarray, spread: float) -> None:
        """Sets the targets: closure 0..1 (one value or F1, F2, F3) and spread [rad]."""
        c = np.broadcast_to(np.clip(np.asarray(close, dtype=float), 0.0, 1.0), (3,))
        self.target = [float(x) for x in c * hand.PROX_MAX]
        self.spread_target = float(np.clip(spread, 0.0, np.pi))

    def update(self) -> None:
        """Advances the motors one control period and writes the servo targets."""
        step = self.spread_step
        # min/max for np.clip on scalars here and below: the same values, a tenth of the time
        self.spread += min(max(self.spread_target - self.spread, -step), step)
        # One read of the joints and the last targets, one write of the new targets: the
        # state does not change within an update, and Python floats hold float64 exactly.
        qpos, qvel, ctrl = self.qpos.tolist(), self.qvel.tolist(), self.ctrl.tolist()
        out = [self.spread]
        for k, (act, qp, v, qd) in enumerate(self.read):
            if self.target[k] < self.motor[k] - 1e-9:
                self.reengage(k, qpos[qp])
            elif not self.broken[k] and self.slipped(k, ctrl[act], qpos[qp], qvel[v]):
                self.break_away(k, qpos[qp])
            out += self.advance(k, qpos[qp], qpos[qd])
        self.ctrl[self.write_act] = out

    def slipped(self, k: int, ctrl: float, q: float, v: float) -> bool:
        """Whether finger k's proximal servo is at the breakaway torque with the link still,
        from its last target ``ctrl`` and its proximal's angle ``q`` and speed ``v``."""
        gain, bias_q, bias_v, lo, hi = self.servo[k]
        # The force the position servo exerts now on its target from the last period [N m].
        force = min(max(gain * ctrl + bias_q * q + bias_v * v, lo), hi)
        still = abs(v) < self.s.blocked_speed
        return force >= self.s.breakaway_fraction * hi and still

    def break_away(self, k: int, q: float) -> None:
        """The clutch of finger k slips: its proximal is held where it stands (``q``)."""
        self.broken[k], self.held_at[k] = True, q
        self.model.eq_data[self.locks[k], 0] = q
        self.data.eq_active[self.locks[k]] = 1
        self.motor[k] = q

    def reengage(self, k: int, q: float) -> None:
        """An opening command: finger k's clutch engages again from where its proximal is
        (``q``)."""
        if self.broken[k]:
            self.broken[k] = False
            self.data.eq_active[self.locks[k]] = 0
            self.motor[k] = q

    def advance(self, k: int, qp: float, qd: float) -> tuple[float, float]:
        """Moves finger k's motor towards its target (speed, stall), its proximal at ``qp``
        and distal at ``qd``; returns its (proximal, distal) servo targets."""
        s = self.s
        step = self.finger_step
        want = min(max(self.target[k] - self.motor[k], -step), step)
        if self.broken[k]:
            # Only the distal moves, 4/3 as fast as while engaged (the motor turns it at
            # 93.75:1, the proximal at rest); it stalls ``stall_lag_rad`` ahead of the link.
            held = self.held_at[k]
            m = min(self.motor[k] + want, held + (qd + s.stall_lag_rad - held / 3) * 3 / 4)
            self.motor[k] = max(m, held)
            distal = held * hand.DIST_RATIO + (self.motor[k] - held) * 4 / 3
            return held, min(distal, hand.DIST_MAX)
        m = self.motor[k] + want
        if want > 0:  # a blocked link stalls the motor
            m = min(m, qp + s.stall_lag_rad, (qd + s.stall_lag_rad) / hand.DIST_RATIO)
            m = max(m, self.motor[k])
        self.motor[k] = float(min(max(m, 0.0), hand.PROX_MAX))
        return self.motor[k], self.motor[k] * hand.DIST_RATIO

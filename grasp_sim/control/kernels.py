"""The compiled (numba) arithmetic of one control period: the BarrettHand's motors
(:class:`~grasp_sim.control.hand_drive.HandDrive`) and the runner's speed watch.

Why compiled: a grasp is about 600 control periods of 5 physics steps, and per period the
hand drive's branches over three fingers and the check of 20-odd joint speeds cost about
16 us in Python, a tenth of the grasp's wall time beside MuJoCo's steps. Here they cost
about 1 us. The arithmetic is the Python arithmetic, operation for operation, in float64
and without fastmath (no reassociation, no fused multiply-adds), and the two-argument
minimum and maximum keep Python's choices (:func:`py_min`, :func:`py_max`), so a grasp's
states are bit for bit those of the same code run uncompiled (``NUMBA_DISABLE_JIT=1``,
which ``tests/test_hand.py`` compares it with, period for period) and of the pure-Python
drive this replaced.

Reach this module through :func:`~grasp_sim.control.hand_drive.control_kernels` (it compiles
every signature once per process, under the lock of :mod:`grasp_sim.compiled`).
"""

from __future__ import annotations

from numba import njit

_JIT = {"cache": True, "boundscheck": False, "nogil": True}

# The state vector of a hand drive (float64): the spread and its target, then per finger
# (F1, F2, F3) the motor angle, its target, the proximal angle where its clutch slipped, and
# whether it has (1.0) or not (0.0).
SPREAD, SPREAD_TARGET, MOTOR, TARGET, HELD_AT, BROKEN = 0, 1, 2, 5, 8, 11
STATE_SIZE = 14
# The parameter vector (float64): spread and finger steps a period [rad], stall lag [rad],
# breakaway fraction, blocked speed [rad/s], distal ratio, distal and proximal ranges [rad],
# then each finger's proximal servo: gain, position bias, velocity bias, force range.
SPREAD_STEP, FINGER_STEP, STALL_LAG, BREAKAWAY, BLOCKED, DIST_RATIO, DIST_MAX, PROX_MAX = range(8)
SERVO, SERVO_SIZE = 8, 5
PARAMS_SIZE = SERVO + 3 * SERVO_SIZE
# The index vector (int64): per finger its proximal actuator, proximal qpos, proximal dof,
# distal qpos and lock equality (5 each), then the seven actuators one update writes
# (spread, then each finger's proximal and distal).
READ_SIZE = 5
WRITE = 3 * READ_SIZE
INDEX_SIZE = WRITE + 7


@njit(**_JIT)
def py_min(a, b):
    """Python's ``min(a, b)``: ``b`` only if it is smaller (so ``a`` on ties and NaNs)."""
    return b if b < a else a


@njit(**_JIT)
def py_max(a, b):
    """Python's ``max(a, b)``: ``b`` only if it is larger (so ``a`` on ties and NaNs)."""
    return b if b > a else a


@njit(**_JIT)
def hand_update(state, params, index, qpos, qvel, ctrl, eq_data, eq_active, out):
    """Advances the hand's motors one control period and writes the servo targets
    (:meth:`HandDrive.update`; ``out``: (7,) scratch). Every read of the joints and of the
    last targets comes before the writes, which come at the end."""
    s = params
    step = s[SPREAD_STEP]
    spread = state[SPREAD]
    spread += py_min(py_max(state[SPREAD_TARGET] - spread, -step), step)
    state[SPREAD] = spread
    out[0] = spread
    for k in range(3):
        r = k * READ_SIZE
        act, v_i, lock = index[r], index[r + 2], index[r + 4]
        qp, qd = qpos[index[r + 1]], qpos[index[r + 3]]
        if state[TARGET + k] < state[MOTOR + k] - 1e-9:  # an opening command: re-engage
            if state[BROKEN + k] != 0.0:
                state[BROKEN + k] = 0.0
                eq_active[lock] = False
                state[MOTOR + k] = qp
        elif state[BROKEN + k] == 0.0 and slipped(s, k, ctrl[act], qp, qvel[v_i]):
            state[BROKEN + k], state[HELD_AT + k] = 1.0, qp  # the clutch slips: lock
            eq_data[lock, 0] = qp
            eq_active[lock] = True
            state[MOTOR + k] = qp
        advance(state, s, k, qp, qd, out)
    for i in range(7):
        ctrl[index[WRITE + i]] = out[i]


@njit(**_JIT)
def slipped(s, k, ctrl, q, v):
    """Whether finger k's proximal servo is at the breakaway torque with the link still: the
    force it exerts now on its last target ``ctrl``, from the proximal's angle ``q`` and
    speed ``v``."""
    o = SERVO + k * SERVO_SIZE
    gain, bias_q, bias_v, lo, hi = s[o], s[o + 1], s[o + 2], s[o + 3], s[o + 4]
    force = py_min(py_max(gain * ctrl + bias_q * q + bias_v * v, lo), hi)
    still = abs(v) < s[BLOCKED]
    return force >= s[BREAKAWAY] * hi and still


@njit(**_JIT)
def advance(state, s, k, qp, qd, out):
    """Moves finger k's motor towards its target (speed, stall; a slipped clutch winds only
    the distal) and puts its (proximal, distal) servo targets in ``out[1 + 2k : 3 + 2k]``."""
    step = s[FINGER_STEP]
    motor = state[MOTOR + k]
    want = py_min(py_max(state[TARGET + k] - motor, -step), step)
    if state[BROKEN + k] != 0.0:
        held = state[HELD_AT + k]
        m = py_min(motor + want, held + (qd + s[STALL_LAG] - held / 3) * 3 / 4)
        motor = py_max(m, held)
        state[MOTOR + k] = motor
        out[1 + 2 * k] = held
        out[2 + 2 * k] = py_min(held * s[DIST_RATIO] + (motor - held) * 4 / 3, s[DIST_MAX])
        return
    m = motor + want
    if want > 0:  # a blocked link stalls the motor
        m = py_min(py_min(m, qp + s[STALL_LAG]), (qd + s[STALL_LAG]) / s[DIST_RATIO])
        m = py_max(m, motor)
    motor = py_min(py_max(m, 0.0), s[PROX_MAX])
    state[MOTOR + k] = motor
    out[1 + 2 * k] = motor
    out[2 + 2 * k] = motor * s[DIST_RATIO]


@njit(**_JIT)
def steady(warnings, warnings0, qvel, limits):
    """Whether no MuJoCo warning was added since ``warnings0`` and every dof's speed is
    within its bound (False for a NaN too: the runner then says which it was)."""
    for i in range(warnings.shape[0]):
        if warnings[i] != warnings0[i]:
            return False
    for i in range(qvel.shape[0]):
        if not abs(qvel[i]) <= limits[i]:
            return False
    return True

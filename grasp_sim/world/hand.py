"""The BarrettHand BH8-282 on the WAM's wrist: its names, its kinematics and contact queries.

The hand itself is part of ``assets/wam/wam.xml``, built on Barrett's finger kinematics
(:func:`fingertip_dh` is the same chain written out from Barrett's D-H table): F1 and F2
spread together (0..pi) about axes either side of the palm, F3 is the fixed thumb opposite
them; a flexion of zero lays a finger in the palm plane, and each distal link carries a
fixed bend of :data:`PHI3` towards the palm. Each finger's one motor is seen by MuJoCo as a
position servo on each of its two joints; :mod:`grasp_sim.control.hand_drive` runs the
TorqueSwitch between them.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    import mujoco

FINGERS = ("f1", "f2", "f3")
HAND_ACTUATORS = ("spread", "f1_prox", "f1_dist", "f2_prox", "f2_dist", "f3_prox", "f3_dist")
HAND_JOINTS = (
    "f1_spread",
    "f1_prox",
    "f1_dist",
    "f2_spread",
    "f2_prox",
    "f2_dist",
    "f3_prox",
    "f3_dist",
)
HAND_BODIES = (
    "hand",  # the palm body
    "f1_knuckle",
    "f1_prox_link",
    "f1_dist_link",
    "f2_knuckle",
    "f2_prox_link",
    "f2_dist_link",
    "f3_prox_link",
    "f3_dist_link",
)
# The links of each finger (for contact queries).
FINGER_BODIES = {
    "f1": ("f1_knuckle", "f1_prox_link", "f1_dist_link"),
    "f2": ("f2_knuckle", "f2_prox_link", "f2_dist_link"),
    "f3": ("f3_prox_link", "f3_dist_link"),
}
TIP_SITES = {f: f + "_tip" for f in FINGERS}  # fingertip pad points
PALM_SITE = "palm"  # centre of the palm surface
LOCKS = {f: f + "_lock" for f in FINGERS}  # equality constraints: the proximal held

# Barrett's finger kinematics, BH8-280/282 (assets/wam/README.md) [m, rad].
AW = 0.025  # spread axis off the palm centre
A1 = 0.050  # spread axis to the knuckle (flex) axis
A2 = 0.070  # proximal link
A3 = 0.050  # distal link
DW = 0.084  # wrist (flange) to the finger base frames, along the palm normal
D3 = 0.0095  # distal link line to its pad surface at the tip
PHI2 = 0.0  # fixed offset of the proximal joint
PHI3 = np.deg2rad(42.0)  # fixed bend of the distal link towards the palm
# Barrett's r and j per finger: spread sign and base turn (theta_1 = r * spread - j * pi/2).
R_SIGN = {"f1": -1, "f2": 1, "f3": 0}
J_SIGN = {"f1": 1, "f2": 1, "f3": -1}
# Barrett's wrist frame W to the palm frame P (= the flange frame of wam.xml): P is W
# turned -90 deg about z (x_P = -y_W, y_P = x_W), so the thumb lies on -x_P.
W_TO_P = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])

PROX_MAX = np.deg2rad(140.0)  # proximal flexion range [rad]
DIST_MAX = np.deg2rad(48.0)  # distal flexion range past the bend [rad]
DIST_RATIO = 1.0 / 3.0  # TorqueSwitch engaged: distal = proximal / 3 (125:1 and 93.75:1)
# Closure (0..1) at which a finger stands along the palm normal, its fingertip over its
# spread axis (90 deg proximal with Barrett's bent distal): F1 and F2 can turn there.
STAND_CLOSE = 90.0 / 140.0
# Spread for a cylindrical power grasp: F1 and F2 side by side opposite the thumb.
SPREAD_POWER = 0.0  # [rad]


def _dh(a: float, alpha: float, d: float, theta: float) -> np.ndarray:
    """Craig's (modified) D-H transform from frame i-1 to frame i, (4, 4)."""
    ca, sa, ct, st = np.cos(alpha), np.sin(alpha), np.cos(theta), np.sin(theta)
    return np.array(
        [
            [ct, -st, 0.0, a],
            [st * ca, ct * ca, -sa, -sa * d],
            [st * sa, ct * sa, ca, ca * d],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )


def fingertip_dh(finger: str, spread: float, prox: float, dist: float) -> np.ndarray:
    """Fingertip pad point from Barrett's D-H table, in the palm (flange) frame [m].

    Args:
        finger: "f1", "f2" or "f3".
        spread: F1/F2 spread [rad] (ignored for F3).
        prox: Proximal flexion [rad] (0: in the palm plane).
        dist: Distal flexion past the fixed bend [rad].

    Returns:
        (3,) point [m].
    """
    r, j = R_SIGN[finger], J_SIGN[finger]
    T = (
        _dh(r * AW, 0.0, DW, r * spread - j * np.pi / 2)
        @ _dh(A1, np.pi / 2, 0.0, prox + PHI2)
        @ _dh(A2, 0.0, 0.0, dist + PHI3)
        @ _dh(A3, -np.pi / 2, D3, 0.0)
    )
    return W_TO_P @ T[:3, 3]


# The hand at home: closed at spread 0, where the fingers miss each other, so the hand is
# no wider than the palm while the arm moves (open flat, the fingers span 0.3 m).
_PROX_C, _DIST_C = PROX_MAX, PROX_MAX * DIST_RATIO
TUCKED_QPOS = np.array([0.0, _PROX_C, _DIST_C, 0.0, _PROX_C, _DIST_C, _PROX_C, _DIST_C])


def servo_ctrl(close: float | np.ndarray, spread: float = SPREAD_POWER) -> np.ndarray:
    """Servo targets of :data:`HAND_ACTUATORS`, (7,), for a closure with the TorqueSwitch
    engaged (the distal at a third of the proximal).

    Args:
        close: Closure 0 (flat) .. 1 (140 deg), one value or (F1, F2, F3).
        spread: F1/F2 spread [rad].
    """
    prox = np.broadcast_to(np.clip(np.asarray(close, dtype=float), 0.0, 1.0), (3,)) * PROX_MAX
    return np.array([spread, *np.column_stack([prox, prox * DIST_RATIO]).ravel()])


def tucked_ctrl() -> np.ndarray:
    """Controls of :data:`HAND_ACTUATORS` holding :data:`TUCKED_QPOS`, (7,)."""
    return servo_ctrl(1.0, SPREAD_POWER)


class BodyContacts:
    """Counts the active contacts between any of a set of bodies and one body, in one model.

    Built once per grasp and called every control period: the geoms of each side are
    resolved at construction, and a call walks the few contacts of ``data`` in Python
    (~1 us for ten contacts; numpy's per-call overhead on arrays this small is ~10 us).

    Args:
        model: The compiled model.
        bodies_a: Body ids of the one side (the hand, a finger, the whole robot).
        body_b: Body id of the other (the object).
    """

    def __init__(self, model: mujoco.MjModel, bodies_a: np.ndarray, body_b: int):
        bodyid = np.asarray(model.geom_bodyid)
        self.a = frozenset(np.flatnonzero(np.isin(bodyid, np.asarray(bodies_a))).tolist())
        self.b = frozenset(np.flatnonzero(bodyid == int(body_b)).tolist())

    def __call__(self, data: mujoco.MjData) -> int:
        """Number of active contacts between the two sides in ``data`` now."""
        n = data.ncon
        if n == 0:
            return 0
        a, b = self.a, self.b
        return sum(
            1
            for g1, g2 in data.contact.geom[:n].tolist()
            if (g1 in a and g2 in b) or (g2 in a and g1 in b)
        )


def body_contacts(
    model: mujoco.MjModel, data: mujoco.MjData, bodies_a: np.ndarray, body_b: int
) -> int:
    """Number of active contacts between any of ``bodies_a`` and the body ``body_b`` (once;
    a check made every control period builds a :class:`BodyContacts` instead)."""
    return BodyContacts(model, bodies_a, body_b)(data)

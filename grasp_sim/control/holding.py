"""Whether the hand holds the object: contacts from opposite sides, and a perturbation."""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import mujoco
import numpy as np

from grasp_sim.control.protocols import Criterion
from grasp_sim.control.runner import ArmRunner, hold
from grasp_sim.control.touch import lowest_z
from grasp_sim.failures import Failure

GRAVITY = 9.81  # [m/s^2]
# The horizontal directions gravity is tilted towards, in turn (world x, y).
TILT_DIRECTIONS = ((1.0, 0.0), (0.0, 1.0), (-1.0, 0.0), (0.0, -1.0))


def contact_normals(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    parts: Mapping[str, Sequence[int]],
    body: int,
) -> dict[str, np.ndarray]:
    """Mean direction of the push of each hand part on the object, for the parts touching it.

    Args:
        model, data: The scene.
        parts: Hand part name -> its body ids (fingers, palm).
        body: The object's body id.

    Returns:
        Part name -> (3,) unit vector in the world (from the part into the object).
    """
    sums: dict[str, np.ndarray] = {}
    owner = {b: name for name, bodies in parts.items() for b in bodies}
    for c in data.contact[: data.ncon]:
        b1, b2 = model.geom_bodyid[c.geom[0]], model.geom_bodyid[c.geom[1]]
        n = np.asarray(c.frame[:3])  # from geom 1 to geom 2
        if b2 == body and b1 in owner:
            name = owner[b1]
        elif b1 == body and b2 in owner:
            name, n = owner[b2], -n
        else:
            continue
        sums[name] = sums.get(name, np.zeros(3)) + n
    return {k: v / np.linalg.norm(v) for k, v in sums.items() if np.linalg.norm(v) > 0}


def opposing(normals: Mapping[str, np.ndarray]) -> bool:
    """Whether two of the parts push on the object from opposite sides (> 90 deg apart)."""
    vs = list(normals.values())
    return any(float(a @ b) < 0.0 for i, a in enumerate(vs) for b in vs[i + 1 :])


def perturb(
    runner: ArmRunner,
    q: np.ndarray,
    close: float,
    spread: float,
    criterion: Criterion,
    stop: Callable[[], bool] | None = None,
) -> None:
    """Holds the arm at ``q`` while gravity tilts towards each horizontal direction in turn.

    Gravity is turned ``criterion.tilt_deg`` from the vertical towards each of
    :data:`TILT_DIRECTIONS` for ``criterion.phase_s``, then set back for
    ``criterion.settle_s``. The robot's bodies compensate gravity whatever its direction
    (``gravcomp``), so only the object feels it: the load of shaking the hand that way.

    Args:
        runner, q, close, spread: The runner, and the arm pose and hand command held.
        criterion: The tilt and the phase lengths.
        stop: Checked every control period; when true the perturbation ends there (None:
            never).

    Raises:
        SimUnstable: From the runner (gravity is set back first).
    """
    model = runner.model
    g0 = model.opt.gravity.copy()
    tilt = np.radians(criterion.tilt_deg)
    try:
        for dx, dy in TILT_DIRECTIONS:
            model.opt.gravity[:] = GRAVITY * np.array(
                [np.sin(tilt) * dx, np.sin(tilt) * dy, -np.cos(tilt)]
            )
            if not runner.run(criterion.phase_s, hold(q), close, spread, stop):
                return  # ``stop`` said the outcome is settled (gravity is set back first)
    finally:
        model.opt.gravity[:] = g0
    runner.run(criterion.settle_s, hold(q), close, spread, stop)


@dataclass(frozen=True)
class Verdict:
    """How a grasp ended, by the success criterion (both executors judge alike).

    Attributes:
        failure: None (held), ``DROPPED`` (held after the lift, not now) or ``MISSED``.
        touching: The object touches the hand now.
        lift_m: How far the object's lowest point rose over the grasp [m].
        opposite: Some two contact normals oppose each other.
        parts: The hand parts in contact.
    """

    failure: Failure | None
    touching: bool
    lift_m: float
    opposite: bool
    parts: tuple[str, ...]


def judge_grasp(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    body: int,
    parts: Mapping[str, Sequence[int]],
    held: tuple[bool, bool],
    criterion: Criterion,
    lifted: bool,
    z0: float,
) -> Verdict:
    """The verdict of a grasp at its end (:func:`judge_hold`), from the scene: the hand
    parts' contact normals on the object and how far its lowest point rose from ``z0``.

    Args:
        model, data: The scene.
        body: The object's body id.
        parts: Hand part name -> its body ids.
        held: (held high enough, touching the hand) now.
        criterion: The success criterion.
        lifted: The object was held at the end of the lift.
        z0: The object's lowest point before the grasp [m].
    """
    normals = contact_normals(model, data, parts, body)
    return judge_hold(held, normals, criterion, lifted, lowest_z(model, data, body) - z0)


def judge_hold(
    held: tuple[bool, bool],
    normals: Mapping[str, np.ndarray],
    criterion: Criterion,
    lifted: bool,
    lift_m: float,
) -> Verdict:
    """The verdict of a grasp at its end.

    Args:
        held: (held high enough, touching the hand) now.
        normals: Contact normal per touching hand part (:func:`contact_normals`).
        criterion: The success criterion (its ``opposing`` asks for opposing contacts).
        lifted: The object was held at the end of the lift.
        lift_m: How far the object's lowest point rose [m].
    """
    ok, touching = held
    opposite = opposing(normals)
    if criterion.opposing:
        ok = ok and opposite
    failure = None if ok else (Failure.DROPPED if lifted else Failure.MISSED)
    return Verdict(failure, touching, lift_m, opposite, tuple(normals))

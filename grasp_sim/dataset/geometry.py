"""The 3-D facts of a physically labelled dataset's candidates, from their true points.

What the stereo-geometry classifier (:mod:`grasp_sim.vision.geometry`) is fitted to, and the
references of ``grasp-sim outcomes`` that see where a candidate lies on the object.
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np

from grasp_sim.dataset.reader import Dataset


def candidate_flags(dataset: Dataset, i: int) -> tuple[np.ndarray, ...]:
    """The candidates of image ``i``: (pixels (N, 2) (u, v) [px], outcomes (N,) int,
    on-object flags (N,), near-object flags (N,): on it or within the off-object band)."""
    from grasp_sim.dataset.physical import near_object

    labels, mask = dataset.physical_labels(int(i)), dataset.object_mask(int(i))
    uv = np.array(labels["pixels"], int).reshape(-1, 2)
    u, v = uv[:, 0], uv[:, 1]
    return uv, np.array(labels["success"], int), mask[v, u], near_object(mask)[v, u]


def image_geometry(dataset: Dataset, i: int, middle: str = "pose") -> tuple[np.ndarray, ...]:
    """The 3-D facts of every candidate of image ``i`` from its true point: (X (N, 4) [m] in
    the order of :data:`~grasp_sim.vision.geometry.GEOMETRY_FEATURES`, NaN for a candidate
    without a finite depth; outcomes (N,) int; on-object flags (N,); near-object flags (N,):
    on it or within the off-object band).

    ``towards_hand`` is how far the point lies -y from the object's middle (along the
    approach, towards the hand that comes from -y), ``across_approach`` its offset +x,
    ``off_axis`` its horizontal distance from the vertical axis through the middle. With
    ``middle="pose"`` the middle is the object's origin and ``height`` is above the
    object's base (what the object is, a reference no camera sees); with ``"seen"`` the
    middle is the mean (x, y) of the image's candidates on the object and ``height`` is
    above the table (what a stereo head measures: the facts of
    :class:`~grasp_sim.vision.geometry.GeometryClassifier`; all NaN when no candidate with a
    depth lies on the object)."""
    from grasp_sim.vision.geometry import GEOMETRY_FEATURES, point_features
    from grasp_sim.world.layout import TABLE_TOP_Z

    if middle not in ("pose", "seen"):
        raise ValueError(f"middle must be 'pose' or 'seen', not {middle!r}")
    _, y, on, near = candidate_flags(dataset, i)
    points = [[np.nan] * 3 if p is None else p for p in dataset.physical_labels(int(i))["points"]]
    points = np.array(points, float).reshape(-1, 3)
    X = np.full((len(y), len(GEOMETRY_FEATURES)), np.nan)
    seen = on & np.isfinite(points).all(axis=1)
    if middle == "pose":
        base = np.asarray(dataset.entries[int(i)]["object_pose"]["pos"], float)
        X = point_features(points, base[:2], base[2])
    elif seen.any():
        X = point_features(points, points[seen, :2].mean(axis=0), TABLE_TOP_Z)
    return X, y, on, near


def candidate_facts(
    dataset: Dataset, indices: Iterable[int], middle: str = "pose"
) -> tuple[np.ndarray, ...]:
    """The facts (:func:`image_geometry`), outcomes and on- and near-object flags of the
    candidates of ``indices`` that have facts: (X (N, 4) [m], y (N,), on (N,), near (N,))."""
    rows = [(np.zeros((0, 4)), np.zeros(0, int), np.zeros(0, bool), np.zeros(0, bool))]
    for i in indices:
        X, y, on, near = image_geometry(dataset, int(i), middle)
        keep = np.isfinite(X).all(axis=1)
        rows.append((X[keep], y[keep], on[keep], near[keep]))
    return tuple(np.concatenate(a) for a in zip(*rows, strict=True))


def candidate_geometry(
    dataset: Dataset, indices: Iterable[int], near_only: bool = False, middle: str = "pose"
) -> tuple[np.ndarray, np.ndarray]:
    """The facts and outcomes of :func:`candidate_facts`, (X (N, 4) [m], outcomes (N,) int);
    with ``near_only`` only those on the object or within the off-object band (no
    background candidates)."""
    X, y, _, near = candidate_facts(dataset, indices, middle)
    return (X[near], y[near]) if near_only else (X, y)

"""The 3-D facts of a physically labelled dataset's candidates, from their true points.

What the stereo-geometry classifier (:mod:`grasp_sim.vision.geometry`) is fitted to, and the
references of ``grasp-sim outcomes`` that see where a candidate lies on the object.
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np

from grasp_sim.dataset.reader import Dataset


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
    from grasp_sim.dataset.physical import near_object
    from grasp_sim.vision.geometry import GEOMETRY_FEATURES, point_features
    from grasp_sim.world.layout import TABLE_TOP_Z

    if middle not in ("pose", "seen"):
        raise ValueError(f"middle must be 'pose' or 'seen', not {middle!r}")
    labels, mask = dataset.physical_labels(int(i)), dataset.object_mask(int(i))
    uv = np.array(labels["pixels"], int).reshape(-1, 2)
    y = np.array(labels["success"], int)
    points = np.array([[np.nan] * 3 if p is None else p for p in labels["points"]], float)
    points = points.reshape(-1, 3)
    on, near = mask[uv[:, 1], uv[:, 0]], near_object(mask)[uv[:, 1], uv[:, 0]]
    X = np.full((len(y), len(GEOMETRY_FEATURES)), np.nan)
    seen = on & np.isfinite(points).all(axis=1)
    if middle == "pose":
        base = np.asarray(dataset.entries[int(i)]["object_pose"]["pos"], float)
        X = point_features(points, base[:2], base[2])
    elif seen.any():
        X = point_features(points, points[seen, :2].mean(axis=0), TABLE_TOP_Z)
    return X, y, on, near


def candidate_geometry(
    dataset: Dataset, indices: Iterable[int], near_only: bool = False, middle: str = "pose"
) -> tuple[np.ndarray, np.ndarray]:
    """The facts (:func:`image_geometry`) and outcomes of the candidates of ``indices`` that
    have them, (X (N, 4) [m], outcomes (N,) int); with ``near_only`` only those on the object
    or within the off-object band (no background candidates)."""
    rows, ys = [np.zeros((0, 4))], [np.zeros(0, int)]
    for i in indices:
        X, y, _, near = image_geometry(dataset, int(i), middle)
        keep = np.isfinite(X).all(axis=1) & (near if near_only else True)
        rows.append(X[keep])
        ys.append(y[keep])
    return np.concatenate(rows), np.concatenate(ys)

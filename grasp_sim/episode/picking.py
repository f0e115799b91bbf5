"""Where in the image and where in the world: the grasp-pixel rule, the workspace ROI and
the true surface point of a pick.

The pixel rule: of the good points, components of fewer than ``min_region_px`` pixels
(8-connected) are dropped as speckle; of the rest, the chosen pixel maximises ``u - v``
(right = larger u, up = smaller v in the image), ties broken by the smaller v.
"""

from __future__ import annotations

from collections.abc import Sequence

import cv2
import numpy as np

from grasp_sim.world import layout
from grasp_sim.world.cameras import StereoRig

TABLE_EDGE_INSET_M = 0.05  # [m] keep picks this far inside the table's edges
SNAP_SURFACE_TOL_M = 0.012  # [m] depth spread of "one surface": ~1.5 px of disparity at 0.7 m


def choose_grasp_pixel(good: np.ndarray, min_region_px: int = 1) -> tuple[int, int] | None:
    """The upper-rightmost good pixel (max ``u - v``), ignoring small components.

    Args:
        good: Bool (H, W) map of good grasp points.
        min_region_px: Drop 8-connected components with fewer pixels than this [px].

    Returns:
        (u, v) [px], or None when no pixel is left.
    """
    good = np.asarray(good, dtype=bool)
    if min_region_px > 1 and good.any():
        n, labels, stats, _ = cv2.connectedComponentsWithStats(good.astype(np.uint8), 8)
        keep = np.flatnonzero(stats[:, cv2.CC_STAT_AREA] >= min_region_px)
        keep = keep[keep != 0]
        good = np.isin(labels, keep)
    v, u = np.nonzero(good)
    if v.size == 0:
        return None
    score = u.astype(np.int64) - v
    best = np.flatnonzero(score == score.max())
    i = best[np.argmin(v[best])]
    return int(u[i]), int(v[i])


def good_in_workspace(prob: np.ndarray, threshold: float, rig: StereoRig, settings) -> np.ndarray:
    """Good grasp points of a probability map: ``prob >= threshold`` within the workspace ROI
    (:func:`workspace_roi` with the episode settings' margin and height; everywhere when
    ``settings.roi_margin_m`` is None).

    Args:
        prob: (H, W) map in [0, 1].
        threshold: The map's good-point threshold.
        rig: The stereo rig of the image.
        settings: The :class:`~grasp_sim.episode.settings.EpisodeSettings`.
    """
    good = prob >= threshold
    roi = settings_roi(rig, settings)
    if roi is not None:
        good &= roi
    return good


def settings_roi(rig: StereoRig, settings) -> np.ndarray | None:
    """The workspace ROI (:func:`workspace_roi`) of episode ``settings`` in the image of
    ``rig`` (H, W) bool; None when ``settings.roi_margin_m`` is None (no ROI)."""
    if settings.roi_margin_m is None:
        return None
    return workspace_roi(
        rig, settings.scene.workspace_half_extent, settings.roi_margin_m, settings.roi_height_m
    )


def workspace_roi(
    rig: StereoRig, half_extent_xy: Sequence[float], margin_m: float, height_m: float
) -> np.ndarray:
    """Bool (H, W) mask of the left image where a grasp point may lie.

    The projection of the workspace box (the placement patch grown by ``margin_m``, from
    the table top up to ``height_m``), intersected with the projection of the table top:
    a pixel that does not look at the table looks past it, at the background.

    Args:
        rig: The stereo rig (``project`` from world to the left image).
        half_extent_xy: Half size (x, y) of the object placement patch [m].
        margin_m: Growth of the patch on every side [m].
        height_m: Box height above the table top [m].
    """
    c, z = layout.WORKSPACE_CENTER, layout.TABLE_TOP_Z
    hx, hy = np.asarray(half_extent_xy, float) + margin_m
    box = np.array(
        [
            [c[0] + sx * hx, c[1] + sy * hy, z + dz]
            for sx in (-1, 1)
            for sy in (-1, 1)
            for dz in (0.0, height_m)
        ]
    )
    tx, ty = layout.TABLE_CENTER_XY
    # Inset so that the table's own edges (strong edge responses) stay outside.
    ax, ay = np.asarray(layout.TABLE_HALF_SIZE, float) - TABLE_EDGE_INSET_M
    table = np.array([[tx + sx * ax, ty + sy * ay, z] for sx in (-1, 1) for sy in (-1, 1)])
    return _polygon_mask(rig, box) & _polygon_mask(rig, table)


def _polygon_mask(rig: StereoRig, corners_world: np.ndarray) -> np.ndarray:
    """Bool (H, W): the convex hull of world points (N, 3) [m] projected into the left image."""
    uv, depth = rig.project(corners_world, "left")
    mask = np.zeros((rig.height, rig.width), np.uint8)
    if np.all(depth > 0):
        cv2.fillConvexPoly(mask, cv2.convexHull(np.round(uv).astype(np.int32)), 1)
    return mask.astype(bool)


def true_surface_point(
    rig: StereoRig, depth: np.ndarray, u: int, v: int, snap_px: int
) -> np.ndarray | None:
    """The true point (3,) [m] that a pick at (u, v) aims at, from the rendered depth.

    The stereo triangulates the pick pixel's own ray; with ``snap_px`` > 0 it takes the
    depth of the nearest surface within that radius (for a pick just off a silhouette).
    The true point follows the same rule with the rendered depth: the pixel's ray at the
    median depth of the window's pixels within ``SNAP_SURFACE_TOL_M`` of the nearest one.
    So the recorded error measures the stereo's depth, not the snapping.

    Args:
        rig: The stereo rig (``backproject`` from the left image to the world).
        depth: Rendered left depth (H, W) along the optical axis [m].
        u, v: The pick pixel [px].
        snap_px: Radius of the nearest-surface window [px]; 0 takes the pixel's own depth.

    Returns:
        The world point [m], or None when no finite depth is there.
    """
    h, w = depth.shape
    r = max(0, int(snap_px))
    patch = depth[max(0, v - r) : min(h, v + r + 1), max(0, u - r) : min(w, u + r + 1)]
    patch = patch[np.isfinite(patch) & (patch > 0)]
    if patch.size == 0:
        return None
    z = (
        float(np.median(patch[patch <= patch.min() + SNAP_SURFACE_TOL_M]))
        if r
        else float(depth[v, u])
    )
    if not np.isfinite(z) or z <= 0:
        return None
    return rig.backproject(np.array([[u, v]], float), np.array([z]), "left")[0]

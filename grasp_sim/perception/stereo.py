"""Stereo triangulation of one pixel: rectify, semi-global block matching, reproject.

The simulated pair is ideal (identical pinhole cameras, no distortion), but this
runs the pipeline a real Bumblebee-style head needs, so the error it records in an
episode is the error of real block matching: ``cv2.stereoRectify`` from the rig's
calibration, ``cv2.StereoSGBM`` with sub-pixel disparity, ``Q``-matrix reprojection,
and the rectified-left camera frame back to the world through ``T_world_left``.

Limits (as on a real head): a blank region has no disparity (None); at the occluding
contour of a curved object the two eyes see different surface points, so a silhouette
pixel triangulates up to ~1 cm behind the surface at 0.6 m (a 3-4 cm radius bottle).

Only the grasp pixel's depth is needed, so :func:`triangulate` matches a band of
rectified rows around it (a few ms) instead of the whole 640x480 pair (~100 ms).
Frames: camera frames follow OpenCV (x right, y down, z forward); ``rig.T_world_left``
maps left-camera points to the world.

Rectification lives in ``rectification`` and block matching (with its
:class:`~grasp_sim.perception.block_matching.StereoSettings`) in ``block_matching``;
this module triangulates the pixel.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from grasp_sim.perception.block_matching import (
    DEFAULT_SETTINGS,
    StereoSettings,
    gray_image,
    match_rows,
)
from grasp_sim.perception.rectification import (
    CalibratedRig,
    Rectification,
    rectified_pixel,
    rectified_pixels,
    rectify,
)


@dataclass(frozen=True)
class StereoPoint:
    """One triangulated pixel.

    Attributes:
        point_world: (3,) world point [m].
        point_camera: (3,) the point in the left camera frame (OpenCV) [m].
        disparity_px: Pooled disparity [px].
        n_valid: Valid disparities pooled from the neighbourhood.
        pixel_rectified: (u, v) of the pixel in the rectified left image [px].
    """

    point_world: np.ndarray
    point_camera: np.ndarray
    disparity_px: float
    n_valid: int
    pixel_rectified: tuple[float, float]


def _pool(values: np.ndarray, centre: float, settings: StereoSettings) -> np.ndarray:
    """The neighbourhood disparities on the same surface as the pixel itself (or, with
    ``snap_to_near_px``, on the nearest surface around it)."""
    valid = values[np.isfinite(values)]
    if valid.size < settings.min_valid:
        return valid[:0]
    # Reference surface: the pixel's own disparity, or, where it has none (or snapping is
    # on), the nearest surface around it (a high percentile: a silhouette pixel belongs to
    # the object in front, never to what is behind it).
    near = float(np.percentile(valid, 90))
    ref = centre if np.isfinite(centre) and not settings.snap_to_near_px else near
    return valid[np.abs(valid - ref) <= settings.surface_tol_px]


def triangulate(
    left: np.ndarray,
    right: np.ndarray,
    rig: CalibratedRig,
    uv: tuple[float, float],
    settings: StereoSettings = DEFAULT_SETTINGS,
) -> StereoPoint | None:
    """Triangulates one left-image pixel by block matching a band of rows around it.

    Args:
        left: Left RGB image, uint8 (H, W, 3).
        right: Right RGB image, uint8 (H, W, 3).
        rig: The calibrated rig that took them.
        uv: (u, v) = (column, row) of the pixel in the original left image [px].
        settings: Matching settings.

    Returns:
        The triangulated point, or None when the neighbourhood holds fewer than
        ``settings.min_valid`` valid disparities on the pixel's surface.
    """
    gl, gr = gray_image(left, rig), gray_image(right, rig)
    rect = rectify(rig)
    u_r, v_r = rectified_pixel(rig, uv)
    row, col = int(round(v_r)), int(round(u_r))
    if not (0 <= row < rig.height and 0 <= col < rig.width):
        return None
    half = max(settings.window // 2, settings.snap_to_near_px)
    h = max(settings.band_half_rows, half + 1)
    r0, r1 = max(0, row - h), min(rig.height, row + h + 1)
    disparity = match_rows(gl, gr, rect, slice(r0, r1), settings)
    rr = row - r0
    patch = disparity[max(0, rr - half) : rr + half + 1, max(0, col - half) : col + half + 1]
    pooled = _pool(patch.ravel(), float(disparity[rr, col]), settings)
    if pooled.size < settings.min_valid:
        return None
    d = float(np.median(pooled))
    p_cam, p_world = reproject(rect, rig, np.array([[u_r, v_r, d]]))
    return StereoPoint(p_world[0], p_cam[0], d, int(pooled.size), (u_r, v_r))


def reproject(
    rect: Rectification, rig: CalibratedRig, uvd: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Rectified-left pixels with their disparities (N, 3) (u, v, d) through ``rect.Q``:
    (left-camera points (N, 3), world points (N, 3)) [m]; NaN where d is NaN."""
    X = np.column_stack([uvd, np.ones(len(uvd))]) @ rect.Q.T
    with np.errstate(invalid="ignore", divide="ignore"):
        p_rect = X[:, :3] / X[:, 3:4]
    p_cam = p_rect @ rect.R1  # rectified-left frame -> left camera frame (R1 transposed)
    T_wl = np.asarray(rig.T_world_left, dtype=np.float64)
    return p_cam, p_cam @ T_wl[:3, :3].T + T_wl[:3, 3]


def triangulate_pixel(
    left: np.ndarray,
    right: np.ndarray,
    rig: CalibratedRig,
    uv: tuple[float, float],
    settings: StereoSettings = DEFAULT_SETTINGS,
) -> np.ndarray | None:
    """World point (3,) [m] of the left-image pixel ``uv`` = (u, v), or None (no disparity).

    See :func:`triangulate` for the arguments and the method.
    """
    point = triangulate(left, right, rig, uv, settings)
    return None if point is None else point.point_world


def triangulate_image(
    left: np.ndarray,
    right: np.ndarray,
    rig: CalibratedRig,
    settings: StereoSettings = DEFAULT_SETTINGS,
) -> np.ndarray:
    """World points of every original-left pixel from one dense block matching of the pair.

    Each pixel takes the disparity of its nearest rectified pixel (no pooling: a dense map
    wants every pixel's own surface); the points go through :func:`reproject`, as
    :func:`triangulate`'s.

    Args:
        left, right: The pair, uint8 (H, W, 3).
        rig: The calibrated rig that took them.
        settings: Matching settings (the band and pooling fields are unused).

    Returns:
        (H, W, 3) float64 world points [m], NaN where a pixel has no valid disparity.
    """
    rect = rectify(rig)
    gl, gr = gray_image(left, rig), gray_image(right, rig)
    disparity = match_rows(gl, gr, rect, slice(None), settings)
    h, w = disparity.shape
    uv_r = rectified_grid(rig, w, h).reshape(-1, 2)
    col, row = np.rint(uv_r[:, 0]).astype(int), np.rint(uv_r[:, 1]).astype(int)
    inside = (col >= 0) & (col < w) & (row >= 0) & (row < h)
    d = np.full(h * w, np.nan)
    d[inside] = disparity[row[inside], col[inside]]
    return reproject(rect, rig, np.column_stack([uv_r, d]))[1].reshape(h, w, 3)


GRID_STEP_PX = 8  # the rectification's pixel map is solved exactly every this many pixels


def rectified_grid(rig: CalibratedRig, width: int, height: int) -> np.ndarray:
    """Where every original-left pixel lies in the rectified left image, (H, W, 2) [px].

    Solved exactly (:func:`rectified_pixels`, an iterative undistortion) on a grid every
    :data:`GRID_STEP_PX` pixels and interpolated bilinearly between (``cv2.remap``: a pixel
    sits at a multiple of 1/8 of a cell, which its 1/32 weights hold exactly): the map is
    smooth (lens distortion and a small rotation), so this is within 0.05 px of solving all
    307,200 pixels, at a fraction of the time (~180 ms).
    """
    step = GRID_STEP_PX
    gw, gh = -(-(width - 1) // step) + 1, -(-(height - 1) // step) + 1
    gu, gv = np.meshgrid(np.arange(gw) * step, np.arange(gh) * step)
    exact = rectified_pixels(rig, np.column_stack([gu.ravel(), gv.ravel()]).astype(np.float64))
    exact = exact.reshape(gh, gw, 2).astype(np.float32)
    v, u = np.mgrid[0:height, 0:width].astype(np.float32) / step
    out = cv2.remap(exact, u, v, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    return out.astype(np.float64)

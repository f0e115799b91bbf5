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
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from typing import Protocol

import cv2
import numpy as np

from grasp_sim.exceptions import ImageError


class CalibratedRig(Protocol):
    """What stereo needs from a rig (``grasp_sim.world.StereoRig`` satisfies it)."""

    K: np.ndarray  # (3, 3) intrinsics shared by both eyes [px]
    width: int  # [px]
    height: int  # [px]
    T_world_left: np.ndarray  # (4, 4) left camera (OpenCV frame) -> world
    T_world_right: np.ndarray  # (4, 4) right camera (OpenCV frame) -> world


@dataclass(frozen=True)
class StereoSettings:
    """Block matching and triangulation settings.

    Attributes:
        min_disparity: Smallest disparity searched [px]. With f ~ 493 px and B = 0.12 m,
            16 px is Z ~ 3.7 m, far beyond the table.
        num_disparities: Width of the search range [px], a multiple of 16; 16 + 128 = 144 px
            reaches Z ~ 0.41 m, nearer than anything on the table (~0.6-0.8 m away).
        block_size: SGBM matching block side [px], odd.
        uniqueness_ratio: SGBM uniqueness margin [%].
        speckle_window: Largest speckle region removed [px]; 0 disables the filter.
        speckle_range: Largest disparity step inside one speckle region [px].
        disp12_max_diff: Left-right consistency tolerance [px].
        band_half_rows: Half height of the rectified row band matched around the pixel [px].
        window: Side of the neighbourhood whose disparities are pooled [px], odd.
        min_valid: Fewest valid disparities in the neighbourhood to accept a point.
        surface_tol_px: Disparities within this of the reference are taken as the same
            surface [px]; keeps the background out of a pixel on an object's silhouette.
        min_texture: Smallest grey-level standard deviation in a matching block [0-255];
            SGBM (unlike BM) has no texture threshold and returns confident nonsense on
            blank regions, so blocks flatter than this get no disparity.
        snap_to_near_px: 0 triangulates the pixel's own surface. r > 0 takes the nearest
            surface within r pixels instead: a grasp map is blurred by its filters' support
            (a few px past an object's silhouette), so a chosen pixel just off the object
            gets the object's depth, not the table's behind it [px].
    """

    min_disparity: int = 16
    num_disparities: int = 128
    block_size: int = 5
    uniqueness_ratio: int = 10
    speckle_window: int = 100
    speckle_range: int = 2
    disp12_max_diff: int = 1
    band_half_rows: int = 24
    window: int = 7
    min_valid: int = 5
    surface_tol_px: float = 1.5
    min_texture: float = 2.0
    snap_to_near_px: int = 0


DEFAULT_SETTINGS = StereoSettings()


@dataclass(frozen=True)
class Rectification:
    """Rectification of a rig (``cv2.stereoRectify`` with zero distortion).

    Attributes:
        R1: (3, 3) rotation left camera -> rectified left camera.
        P1: (3, 4) rectified left projection [px].
        Q: (4, 4) reprojection (u, v, disparity, 1) -> homogeneous rectified-left point [m].
        maps_left: (map_x, map_y) float32 (H, W) remap tables of the left eye.
        maps_right: (map_x, map_y) float32 (H, W) remap tables of the right eye.
    """

    R1: np.ndarray
    P1: np.ndarray
    Q: np.ndarray
    maps_left: tuple[np.ndarray, np.ndarray]
    maps_right: tuple[np.ndarray, np.ndarray]
    K: np.ndarray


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


def rectify(rig: CalibratedRig) -> Rectification:
    """Rectification of a rig, cached on its calibration numbers."""
    K = np.asarray(rig.K, dtype=np.float64)
    T_wl = np.asarray(rig.T_world_left, dtype=np.float64)
    T_wr = np.asarray(rig.T_world_right, dtype=np.float64)
    return _rectify_cached(
        K.tobytes(), T_wl.tobytes(), T_wr.tobytes(), int(rig.width), int(rig.height)
    )


@lru_cache(maxsize=8)
def _rectify_cached(
    K_bytes: bytes, T_wl_bytes: bytes, T_wr_bytes: bytes, width: int, height: int
) -> Rectification:
    K = np.frombuffer(K_bytes).reshape(3, 3)
    T_wl = np.frombuffer(T_wl_bytes).reshape(4, 4)
    T_wr = np.frombuffer(T_wr_bytes).reshape(4, 4)
    # OpenCV wants the pose of the left camera in the right camera's frame: X_r = R X_l + T.
    T_rl = np.linalg.inv(T_wr) @ T_wl
    size = (width, height)
    zero = np.zeros(5)
    R1, R2, P1, P2, Q, _, _ = cv2.stereoRectify(
        K,
        zero,
        K,
        zero,
        size,
        T_rl[:3, :3].copy(),
        T_rl[:3, 3:].copy(),
        flags=cv2.CALIB_ZERO_DISPARITY,
        alpha=0,
    )
    maps_left = cv2.initUndistortRectifyMap(K, zero, R1, P1, size, cv2.CV_32FC1)
    maps_right = cv2.initUndistortRectifyMap(K, zero, R2, P2, size, cv2.CV_32FC1)
    return Rectification(R1, P1, Q, tuple(maps_left), tuple(maps_right), K.copy())


def _gray(image: np.ndarray, rig: CalibratedRig) -> np.ndarray:
    image = np.asarray(image)
    if image.shape != (rig.height, rig.width, 3) or image.dtype != np.uint8:
        raise ImageError(
            f"stereo image must be uint8 ({rig.height}, {rig.width}, 3), got "
            f"{image.dtype} {image.shape}"
        )
    return cv2.cvtColor(image, cv2.COLOR_RGB2GRAY)


def _matcher(settings: StereoSettings) -> cv2.StereoSGBM:
    if settings.num_disparities <= 0 or settings.num_disparities % 16:
        raise ValueError(f"num_disparities must be a positive multiple of 16, got {settings}")
    b = settings.block_size
    return cv2.StereoSGBM.create(
        minDisparity=settings.min_disparity,
        numDisparities=settings.num_disparities,
        blockSize=b,
        # facts.md: P1 = 8 c b^2, P2 = 32 c b^2 with c = 1 channel (grey images).
        P1=8 * b * b,
        P2=32 * b * b,
        disp12MaxDiff=settings.disp12_max_diff,
        uniquenessRatio=settings.uniqueness_ratio,
        speckleWindowSize=settings.speckle_window,
        speckleRange=settings.speckle_range,
        mode=cv2.STEREO_SGBM_MODE_SGBM,
    )


def _match_rows(
    left: np.ndarray,
    right: np.ndarray,
    rect: Rectification,
    rows: slice,
    settings: StereoSettings,
) -> np.ndarray:
    """Disparity [px] of the rectified rows ``rows`` (NaN where invalid)."""
    lx, ly = (m[rows] for m in rect.maps_left)
    rx, ry = (m[rows] for m in rect.maps_right)
    band_l = cv2.remap(left, lx, ly, cv2.INTER_LINEAR)
    band_r = cv2.remap(right, rx, ry, cv2.INTER_LINEAR)
    # SGBM leaves the first min+num columns without a disparity; padding both images on
    # the left by that much lets it search them too (the padding itself never matches).
    pad = settings.min_disparity + settings.num_disparities
    band_l = cv2.copyMakeBorder(band_l, 0, 0, pad, 0, cv2.BORDER_CONSTANT, value=0)
    band_r = cv2.copyMakeBorder(band_r, 0, 0, pad, 0, cv2.BORDER_CONSTANT, value=0)
    raw = _matcher(settings).compute(band_l, band_r)[:, pad:]
    disparity = raw.astype(np.float32) / 16.0  # fixed point, 4 fractional bits
    disparity[raw < settings.min_disparity * 16] = np.nan
    disparity[_texture(band_l[:, pad:], settings.block_size) < settings.min_texture] = np.nan
    return disparity


def _texture(gray: np.ndarray, block: int) -> np.ndarray:
    """Grey-level standard deviation over each block x block window, float32 (H, W)."""
    g = gray.astype(np.float32)
    mean = cv2.blur(g, (block, block))
    var = cv2.blur(g * g, (block, block)) - mean * mean
    return np.sqrt(np.maximum(var, 0.0))


def compute_disparity(
    left: np.ndarray,
    right: np.ndarray,
    rig: CalibratedRig,
    settings: StereoSettings = DEFAULT_SETTINGS,
) -> np.ndarray:
    """Disparity of the whole pair.

    Args:
        left: Left RGB image, uint8 (H, W, 3).
        right: Right RGB image, uint8 (H, W, 3).
        rig: The calibrated rig that took them.
        settings: Matching settings.

    Returns:
        Disparity [px], float32 (H, W), in the rectified-left image frame (see
        :func:`rectify`; for an ideal parallel rig it equals the original left frame),
        NaN where no valid match.
    """
    rect = rectify(rig)
    return _match_rows(_gray(left, rig), _gray(right, rig), rect, slice(None), settings)


def rectified_pixel(rig: CalibratedRig, uv: tuple[float, float]) -> tuple[float, float]:
    """Where the original-left pixel ``uv`` = (u, v) lies in the rectified left image."""
    rect = rectify(rig)
    pts = np.array([[uv]], dtype=np.float64)
    out = cv2.undistortPoints(pts, rect.K, None, R=rect.R1, P=rect.P1)
    return float(out[0, 0, 0]), float(out[0, 0, 1])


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
    gl, gr = _gray(left, rig), _gray(right, rig)
    rect = rectify(rig)
    u_r, v_r = rectified_pixel(rig, uv)
    row, col = int(round(v_r)), int(round(u_r))
    if not (0 <= row < rig.height and 0 <= col < rig.width):
        return None
    half = max(settings.window // 2, settings.snap_to_near_px)
    h = max(settings.band_half_rows, half + 1)
    r0, r1 = max(0, row - h), min(rig.height, row + h + 1)
    disparity = _match_rows(gl, gr, rect, slice(r0, r1), settings)
    rr = row - r0
    patch = disparity[max(0, rr - half) : rr + half + 1, max(0, col - half) : col + half + 1]
    pooled = _pool(patch.ravel(), float(disparity[rr, col]), settings)
    if pooled.size < settings.min_valid:
        return None
    d = float(np.median(pooled))
    X = rect.Q @ np.array([u_r, v_r, d, 1.0])
    p_rect = X[:3] / X[3]
    p_cam = rect.R1.T @ p_rect  # rectified-left frame -> left camera frame
    T_wl = np.asarray(rig.T_world_left, dtype=np.float64)
    p_world = T_wl[:3, :3] @ p_cam + T_wl[:3, 3]
    return StereoPoint(p_world, p_cam, d, int(pooled.size), (u_r, v_r))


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

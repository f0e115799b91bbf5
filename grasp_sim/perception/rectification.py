"""Rectification of a calibrated stereo rig (``cv2.stereoRectify``).

A rig may give each eye its own intrinsics and distortion (``K_left``, ``dist_left``,
``K_right``, ``dist_right``, as a calibrated or a camera model's rig does); without them both
eyes are the distortion-free pinhole ``K``.

Frames: camera frames follow OpenCV (x right, y down, z forward); ``rig.T_world_left``
maps left-camera points to the world.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from typing import Protocol

import cv2
import numpy as np


class CalibratedRig(Protocol):
    """What stereo needs from a rig (``grasp_sim.world.StereoRig`` satisfies it)."""

    K: np.ndarray  # (3, 3) intrinsics shared by both eyes [px]
    width: int  # [px]
    height: int  # [px]
    T_world_left: np.ndarray  # (4, 4) left camera (OpenCV frame) -> world
    T_world_right: np.ndarray  # (4, 4) right camera (OpenCV frame) -> world


@dataclass(frozen=True)
class Rectification:
    """Rectification of a rig (``cv2.stereoRectify``).

    Attributes:
        R1: (3, 3) rotation left camera -> rectified left camera.
        P1: (3, 4) rectified left projection [px].
        Q: (4, 4) reprojection (u, v, disparity, 1) -> homogeneous rectified-left point [m].
        maps_left: (map_x, map_y) float32 (H, W) remap tables of the left eye.
        maps_right: (map_x, map_y) float32 (H, W) remap tables of the right eye.
        K: (3, 3) left intrinsics [px].
        dist_left: (5,) left distortion, or None for a pinhole.
    """

    R1: np.ndarray
    P1: np.ndarray
    Q: np.ndarray
    maps_left: tuple[np.ndarray, np.ndarray]
    maps_right: tuple[np.ndarray, np.ndarray]
    K: np.ndarray
    dist_left: np.ndarray | None = None


def eye_calibration(rig: CalibratedRig, camera: str) -> tuple[np.ndarray, np.ndarray | None]:
    """(K (3, 3) [px], distortion (5,) or None) of one eye of a rig."""
    K = getattr(rig, f"K_{camera}", rig.K)
    dist = getattr(rig, f"dist_{camera}", None)
    if dist is not None and not np.any(dist):
        dist = None
    return np.asarray(K, dtype=np.float64), (None if dist is None else np.asarray(dist, float))


def rectify(rig: CalibratedRig) -> Rectification:
    """Rectification of a rig, cached on its calibration numbers."""
    T_wl = np.asarray(rig.T_world_left, dtype=np.float64)
    T_wr = np.asarray(rig.T_world_right, dtype=np.float64)
    (K1, d1), (K2, d2) = eye_calibration(rig, "left"), eye_calibration(rig, "right")
    if d1 is None and d2 is None and np.array_equal(K1, K2):
        return _rectify_cached(
            K1.tobytes(), T_wl.tobytes(), T_wr.tobytes(), int(rig.width), int(rig.height)
        )
    zero = np.zeros(5)
    T_rl = getattr(rig, "T_right_left", None)  # exact calibration numbers, where given
    if T_rl is None:
        T_rl = np.linalg.inv(T_wr) @ T_wl
    return _rectify_lens_cached(
        (K1.tobytes(), (zero if d1 is None else d1).tobytes()),
        (K2.tobytes(), (zero if d2 is None else d2).tobytes()),
        np.asarray(T_rl, dtype=np.float64).tobytes(),
        (int(rig.width), int(rig.height)),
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


@lru_cache(maxsize=8)
def _rectify_lens_cached(
    left: tuple[bytes, bytes],
    right: tuple[bytes, bytes],
    T_rl_bytes: bytes,
    size: tuple[int, int],
) -> Rectification:
    """Rectification of two eyes with their own intrinsics (K bytes, distortion bytes) and
    the left -> right camera transform (X_r = T_rl X_l)."""
    K1, d1 = np.frombuffer(left[0]).reshape(3, 3), np.frombuffer(left[1])
    K2, d2 = np.frombuffer(right[0]).reshape(3, 3), np.frombuffer(right[1])
    T_rl = np.frombuffer(T_rl_bytes).reshape(4, 4)
    R1, R2, P1, P2, Q, _, _ = cv2.stereoRectify(
        K1, d1, K2, d2, size, T_rl[:3, :3].copy(), T_rl[:3, 3:].copy(),
        flags=cv2.CALIB_ZERO_DISPARITY, alpha=0,
    )  # fmt: skip
    maps_left = cv2.initUndistortRectifyMap(K1, d1, R1, P1, size, cv2.CV_32FC1)
    maps_right = cv2.initUndistortRectifyMap(K2, d2, R2, P2, size, cv2.CV_32FC1)
    return Rectification(R1, P1, Q, tuple(maps_left), tuple(maps_right), K1.copy(), d1.copy())


def rectified_pixel(rig: CalibratedRig, uv: tuple[float, float]) -> tuple[float, float]:
    """Where the original-left pixel ``uv`` = (u, v) lies in the rectified left image."""
    out = rectified_pixels(rig, np.array([uv], dtype=np.float64))
    return float(out[0, 0]), float(out[0, 1])


def rectified_pixels(rig: CalibratedRig, uv: np.ndarray) -> np.ndarray:
    """Where original-left pixels (N, 2) lie in the rectified left image, (N, 2) [px]."""
    rect = rectify(rig)
    pts = np.asarray(uv, dtype=np.float64).reshape(-1, 1, 2)
    if rect.dist_left is not None:
        # Iterated to convergence: the default five steps leave ~0.1 px at the corners.
        criteria = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 100, 1e-12)
        out = cv2.undistortPoints(pts, rect.K, rect.dist_left, None, rect.R1, rect.P1, criteria)
    else:
        out = cv2.undistortPoints(pts, rect.K, None, R=rect.R1, P=rect.P1)
    return out.reshape(-1, 2)

"""The Bumblebee-2-like stereo head: intrinsics, extrinsics and their MuJoCo cameras.

Conventions: camera frames follow OpenCV (x right, y down, z forward along the optical
axis); pixel (u, v) = (column, row) with the centre of the top-left pixel at (0, 0).
MuJoCo cameras look along their -z with y up and use a vertical field of view; the
conversion lives here and nowhere else.

The two eyes are parallel (already rectified): the right eye sits ``baseline`` along the
left eye's +x axis, so a point at depth Z has disparity f * baseline / Z.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from grasp_sim.world import layout

CV_FROM_MJ = np.diag([1.0, -1.0, -1.0])  # OpenCV axes in MuJoCo camera axes (and back)


@dataclass(frozen=True, eq=False)
class StereoRig:
    """A parallel stereo pair.

    Attributes:
        K: Intrinsics (3, 3) [px], shared by both eyes.
        baseline: Distance between the optical centres [m].
        width, height: Image size [px].
        T_world_left, T_world_right: (4, 4) poses mapping camera-frame points (OpenCV
            convention) to world.
    """

    K: np.ndarray
    baseline: float
    width: int
    height: int
    T_world_left: np.ndarray
    T_world_right: np.ndarray

    @property
    def focal_px(self) -> float:
        """Focal length [px] (square pixels)."""
        return float(self.K[0, 0])

    @property
    def fovy_deg(self) -> float:
        """Vertical field of view [deg], MuJoCo's ``fovy``."""
        return fovy_deg(self.K, self.height)

    def pose(self, camera: str) -> np.ndarray:
        """T_world_cam (4, 4) of "left" or "right"."""
        if camera == "left":
            return self.T_world_left
        if camera == "right":
            return self.T_world_right
        raise ValueError(f"camera must be 'left' or 'right', not {camera!r}")

    def project(
        self, points_world: np.ndarray, camera: str = "left"
    ) -> tuple[np.ndarray, np.ndarray]:
        """Projects world points into an eye.

        Args:
            points_world: (N, 3) [m].
            camera: "left" or "right".

        Returns:
            (uv (N, 2) [px], depth (N,) [m] along the optical axis).
        """
        p = np.atleast_2d(points_world)
        T = np.linalg.inv(self.pose(camera))
        pc = p @ T[:3, :3].T + T[:3, 3]
        uvw = pc @ self.K.T
        return uvw[:, :2] / uvw[:, 2:3], pc[:, 2]

    def backproject(self, uv: np.ndarray, depth: np.ndarray, camera: str = "left") -> np.ndarray:
        """World points (N, 3) of pixels uv (N, 2) at depths (N,) [m] along the optical axis."""
        uv = np.atleast_2d(uv).astype(float)
        rays = np.column_stack([uv, np.ones(len(uv))]) @ np.linalg.inv(self.K).T
        pc = rays * np.asarray(depth, float).reshape(-1, 1)
        T = self.pose(camera)
        return pc @ T[:3, :3].T + T[:3, 3]


def intrinsics(width: int, height: int, hfov_deg: float) -> np.ndarray:
    """Pinhole K (3, 3) [px] for a horizontal field of view, principal point at the centre.

    MuJoCo puts the principal point at the image centre in pixel-edge coordinates, i.e.
    ((W - 1) / 2, (H - 1) / 2) for pixel centres.
    """
    f = (width / 2) / math.tan(math.radians(hfov_deg) / 2)
    return np.array([[f, 0, (width - 1) / 2], [0, f, (height - 1) / 2], [0, 0, 1.0]])


def fovy_deg(K: np.ndarray, height: int) -> float:
    """MuJoCo's vertical field of view [deg] for intrinsics K and image height [px]."""
    return math.degrees(2 * math.atan((height / 2) / K[1, 1]))


def look_at(position: np.ndarray, target: np.ndarray, up=(0.0, 0.0, 1.0)) -> np.ndarray:
    """T_world_cam (4, 4), OpenCV convention, at ``position`` looking at ``target`` with the
    image x axis horizontal (no roll)."""
    z = np.asarray(target, float) - np.asarray(position, float)
    z /= np.linalg.norm(z)
    x = np.cross(z, up)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    T = np.eye(4)
    T[:3, :3] = np.column_stack([x, y, z])
    T[:3, 3] = position
    return T


def make_rig(
    width: int = layout.IMAGE_WIDTH,
    height: int = layout.IMAGE_HEIGHT,
    *,
    head_pos: np.ndarray = layout.HEAD_POS,
    look_at_point: np.ndarray = layout.HEAD_LOOK_AT,
    baseline: float = layout.STEREO_BASELINE,
    hfov_deg: float = layout.HFOV_DEG,
    T_offset: np.ndarray | None = None,
) -> StereoRig:
    """The stereo head from the layout: midpoint ``head_pos``, optical axes parallel and
    aimed at ``look_at_point``.

    Args:
        width, height: Image size [px] (the field of view stays ``hfov_deg``).
        T_offset: Optional (4, 4) perturbation of the head applied in the head frame
            (camera jitter); both eyes move together, so the pair stays rectified.
    """
    T_head = look_at(head_pos, look_at_point)
    if T_offset is not None:
        T_head = T_head @ T_offset
    half = np.eye(4)
    half[0, 3] = baseline / 2
    return StereoRig(
        K=intrinsics(width, height, hfov_deg),
        baseline=float(baseline),
        width=int(width),
        height=int(height),
        T_world_left=T_head @ np.linalg.inv(half),
        T_world_right=T_head @ half,
    )


def jitter_transform(rng: np.random.Generator, pos_m: float, rot_deg: float) -> np.ndarray:
    """A random small rigid motion (4, 4): uniform translation in +-pos_m per axis and a
    rotation of up to rot_deg about a random axis."""
    T = np.eye(4)
    if rot_deg > 0:
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        angle = math.radians(rot_deg) * rng.uniform(-1, 1)
        T[:3, :3] = Rotation.from_rotvec(axis * angle).as_matrix()
    if pos_m > 0:
        T[:3, 3] = rng.uniform(-pos_m, pos_m, 3)
    return T


def mujoco_camera_attrs(T_world_cam: np.ndarray) -> dict[str, np.ndarray]:
    """``pos`` and ``xyaxes`` of a MuJoCo camera placed at an OpenCV-convention pose."""
    R = T_world_cam[:3, :3] @ CV_FROM_MJ  # MuJoCo axes: x right, y up, looking along -z
    return {"pos": T_world_cam[:3, 3].copy(), "xyaxes": np.concatenate([R[:, 0], R[:, 1]])}

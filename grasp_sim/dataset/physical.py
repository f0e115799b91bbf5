"""Physical grasp labels: the episode's grasp made from candidate pixels of one image.

One compiled scene an image: the object settles once (as in an episode: arm at home, then
``settle_s`` of physics), the state is saved, and every candidate's grasp starts from a
copy of it (``mujoco.mj_copyData``: bit for bit the state an episode grasps from), so the
label of a pixel is the outcome an episode would get picking that pixel with true depth.
The grasp changes two model fields while it runs (the hand's clutch targets in
``eq_data``, gravity during a perturbation); both are put back before the next candidate.
The labeller grasps with ``hold_after_miss`` off: a grasp whose miss is certain (the
object neither touches the hand nor is raised) is judged there rather than held on, which
leaves every success and failure code as the episode's and changes only the end-state
``lift_m`` of such a candidate.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import cv2
import mujoco
import numpy as np

from grasp_sim.dataset.labels import OFF_OBJECT_BAND_PX, LabelSpec
from grasp_sim.failures import Failure


@dataclass(frozen=True)
class Outcome:
    """The label of one candidate pixel.

    Attributes:
        success: The grasp held (the criterion's verdict).
        failure: A :class:`~grasp_sim.failures.Failure` value, None on success.
        point: The true surface point grasped at (3,) [m], or None without a finite depth.
        lift_m: How far the object rose [m].
    """

    success: bool
    failure: str | None
    point: np.ndarray | None
    lift_m: float


class GraspLab:
    """A settled scene with the robot whose grasps all start from the same saved state.

    Args:
        scene: A built scene with the robot (``grasp_sim.world.scene.build_scene``).
        labels: The protocol, criterion, arm dynamics and settle time.

    Building it applies the arm dynamics, puts the arm at home and lets the object settle
    (the episode's ``settle``); the images should be rendered after that.
    """

    def __init__(self, scene, labels: LabelSpec):
        from grasp_sim.episode.settings import EpisodeSettings
        from grasp_sim.world import robot

        self.scene, self.labels = scene, labels
        grasp = EpisodeSettings().with_protocol(labels.protocol, labels.criterion).grasp
        self.grasp = replace(grasp, hold_after_miss=False)  # same outcomes, fewer steps
        robot.apply_arm_dynamics(scene.model, labels.arm_dynamics)
        robot.reset_to_home(scene.model, scene.data)
        scene.settle(labels.settle_s)
        self.saved = mujoco.MjData(scene.model)
        mujoco.mj_copyData(self.saved, scene.model, scene.data)
        self.eq_data = scene.model.eq_data.copy()
        self.gravity = scene.model.opt.gravity.copy()

    def restore(self) -> None:
        """Puts the scene back in the settled state (data and the fields a grasp changes)."""
        m = self.scene.model
        mujoco.mj_copyData(self.scene.data, m, self.saved)
        m.eq_data[:] = self.eq_data
        m.opt.gravity[:] = self.gravity

    def grasp_point(self, point: np.ndarray | None, rng: np.random.Generator) -> Outcome:
        """The episode's grasp at a world point [m] from the settled state (None: no depth)."""
        from grasp_sim.control.grasp import execute_grasp

        if point is None:
            return Outcome(False, Failure.NO_DISPARITY.value, None, 0.0)
        self.restore()
        result = execute_grasp(
            self.scene.model,
            self.scene.data,
            np.asarray(point, float),
            object_body=self.scene.object_body,
            settings=self.grasp,
            rng=rng,
        )
        failure = None if result.failure is None else Failure(result.failure).value
        return Outcome(bool(result.success), failure, np.asarray(point, float), result.lift_m)

    def grasp_pixel(
        self, rig, depth: np.ndarray, pixel: tuple[int, int], rng: np.random.Generator
    ) -> Outcome:
        """The grasp at a pixel's true surface point (``episode.picking.true_surface_point``,
        snapping as for a classifier's pick).

        Args:
            rig: The true rig of the image (``backproject``).
            depth: The image's true depth (H, W) [m].
            pixel: (u, v) [px].
            rng: The grasp's generator (command noise).
        """
        from grasp_sim.episode.picking import true_surface_point

        u, v = pixel
        point = true_surface_point(rig, depth, int(u), int(v), self.labels.snap_px)
        return self.grasp_point(point, rng)


def episode_workspace(rig) -> np.ndarray:
    """Where an episode looks for grasp points in the image of ``rig`` (H, W) bool: its ROI
    under the default episode settings (``episode.picking.settings_roi``)."""
    from grasp_sim.episode.picking import settings_roi
    from grasp_sim.episode.settings import EpisodeSettings

    return settings_roi(rig, EpisodeSettings())


def image_candidates(
    object_mask: np.ndarray, labels: LabelSpec, rng: np.random.Generator, rig
) -> np.ndarray:
    """:func:`sample_candidates` of an image seen through ``rig``, the episode's workspace
    computed only when background candidates need it."""
    workspace = episode_workspace(rig) if labels.background_share else None
    return sample_candidates(object_mask, labels, rng, workspace)


def near_object(object_mask: np.ndarray) -> np.ndarray:
    """The silhouette grown by the off-object band (``OFF_OBJECT_BAND_PX`` at 640 px wide):
    where on- and off-object candidates are drawn, (H, W) bool."""
    obj = np.asarray(object_mask, bool)
    band_px = max(1, round(OFF_OBJECT_BAND_PX * obj.shape[1] / 640))
    kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * band_px + 1,) * 2)
    return cv2.dilate(obj.astype(np.uint8), kernel).astype(bool)


def sample_candidates(
    object_mask: np.ndarray,
    labels: LabelSpec,
    rng: np.random.Generator,
    workspace: np.ndarray | None = None,
) -> np.ndarray:
    """Candidate pixels of one image: most uniformly on the object, a share just off it, and
    (``labels.background_share``) a share from the rest of the workspace.

    Args:
        object_mask: The object's silhouette (H, W) bool.
        labels: How many candidates and the off-object and background shares.
        rng: Draws the pixels (on the object, then off it, then the background: without
            background candidates the draws are those of a set made before them).
        workspace: Where the episode looks for grasp points (H, W) bool (its ROI,
            :func:`episode_workspace`); needed for background candidates, which are drawn
            from it beyond the band.

    Returns:
        Pixels (N, 2) int (u, v), N = ``labels.candidates`` (fewer if the image has fewer
        such pixels), on-object ones first, background ones last.
    """
    obj = np.asarray(object_mask, bool)
    near = near_object(obj)
    ring = near & ~obj
    n_off = int(round(labels.off_object_share * labels.candidates))
    n_bg = int(round(labels.background_share * labels.candidates))
    pools = [(obj, labels.candidates - n_off - n_bg), (ring, n_off)]
    if n_bg:
        if workspace is None:
            raise ValueError("background candidates need the workspace mask")
        pools.append((np.asarray(workspace, bool) & ~near, n_bg))
    out = []
    for mask, n in pools:
        v, u = np.nonzero(mask)
        if n and len(u):
            pick = rng.choice(len(u), size=min(n, len(u)), replace=False)
            out.append(np.column_stack([u[pick], v[pick]]))
    return np.concatenate(out) if out else np.zeros((0, 2), int)


def candidate_rng(grasp_seed: int, k: int) -> np.random.Generator:
    """The grasp generator of candidate ``k`` of an image (independent of the others)."""
    return np.random.default_rng(np.random.SeedSequence([int(grasp_seed), int(k)]))


def label_candidates(
    lab: GraspLab, rig, depth: np.ndarray, pixels: np.ndarray, grasp_seed: int
) -> dict:
    """Grasps from every candidate pixel; the image's sparse labels, JSON-ready.

    Returns:
        ``{"pixels": [[u, v], ...], "success": [0/1, ...], "failure": [code or None, ...],
        "lift_m": [...], "points": [[x, y, z] or None, ...]}`` plus the protocol,
        criterion and hand the outcomes are of.
    """
    rows = [
        lab.grasp_pixel(rig, depth, (int(u), int(v)), candidate_rng(grasp_seed, k))
        for k, (u, v) in enumerate(pixels)
    ]
    spec = lab.labels
    return {
        "kind": spec.kind,
        "protocol": spec.protocol,
        "criterion": spec.criterion,
        "hand": spec.hand,
        "pixels": [[int(u), int(v)] for u, v in pixels],
        "success": [int(r.success) for r in rows],
        "failure": [r.failure for r in rows],
        "lift_m": [round(float(r.lift_m), 6) for r in rows],
        "points": [None if r.point is None else np.round(r.point, 6).tolist() for r in rows],
    }

"""One labelled image: a scene drawn from a generator, rendered with its masks."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from grasp_sim.dataset.plan import DatasetSpec

# Synthetic images: the head jittered around its fixed pose (the view changes from image to
# image, the 66 deg lens and 640x480 stay the episode's), the object scaled within a
# plausible spread of real household sizes.
SYNTHETIC_CAMERA_JITTER_M = 0.06  # [m] per axis; the object stays in view
SYNTHETIC_CAMERA_JITTER_DEG = 6.0  # [deg]
SCALE_RANGE = (0.85, 1.15)  # object scale factor, uniform
MIN_GRASP_PIXELS = 20  # [px at 640x480] an image must show this much of the grasp region
MAX_ATTEMPTS = 20  # redraws of a pose whose grasp region is hidden (e.g. a handle behind)


# labeller(lab, view, rgb, object_mask, rng) -> labels: grasps made in a settled image scene
# (lab: a physical.GraspLab).
Labeller = Callable[..., dict]


@dataclass(frozen=True)
class Sample:
    """One rendered training image.

    Attributes:
        rgb: Left image (H, W, 3) uint8.
        grasp_mask: Good grasping points (H, W) bool.
        object_mask: The object's silhouette (H, W) bool.
        meta: JSON-ready description (object, scale, camera, lighting, object pose).
        labels: Physical labels (``physical.label_candidates``), or None for human ones.
    """

    rgb: np.ndarray
    grasp_mask: np.ndarray
    object_mask: np.ndarray
    meta: dict
    labels: dict | None = None


def scene_settings(spec: DatasetSpec):
    """The world's SceneSettings for a split: jittered head (synthetic) or the robot's own
    left camera with the arm in the scene (novel). Physical labels need the arm in every
    scene (it grasps there)."""
    from grasp_sim.world.scene_settings import SceneSettings

    if spec.split == "synthetic":
        return SceneSettings(
            width=spec.width,
            height=spec.height,
            camera_jitter_m=SYNTHETIC_CAMERA_JITTER_M,
            camera_jitter_deg=SYNTHETIC_CAMERA_JITTER_DEG,
            with_robot=spec.labels.physical,
        )
    return SceneSettings(with_robot=True, width=spec.width, height=spec.height)


def render_sample(
    cls: str, rng: np.random.Generator, spec: DatasetSpec, labeller: Labeller | None = None
) -> Sample:
    """Renders one image of ``cls`` with everything drawn from ``rng``.

    Draws, in order: the scale (synthetic only), then the scene (build_scene: pose, camera
    jitter, lighting, colours); a scene whose grasp region is hidden or tiny is redrawn
    from the same generator, so the result still depends on the seed alone. With physical
    labels the object settles before the image (:class:`~grasp_sim.dataset.physical.GraspLab`)
    and the candidates and their grasps are drawn after the image's noise, by ``labeller``
    (default :func:`physical_labels`; another one may grasp elsewhere in the same state).
    """
    from grasp_sim.perception.camera_chain import scene_settings_for
    from grasp_sim.world.objects import get_object
    from grasp_sim.world.scene import build_scene

    base = get_object(cls)
    settings = scene_settings_for(scene_settings(spec), spec.perception)
    min_pixels = max(3, round(MIN_GRASP_PIXELS * spec.width * spec.height / (640 * 480)))
    for attempt in range(1, MAX_ATTEMPTS + 1):
        scale = float(rng.uniform(*SCALE_RANGE)) if spec.split == "synthetic" else 1.0
        obj = scaled_object(base, scale) if scale != 1.0 else base
        scene = build_scene(obj, rng, settings)
        view = lab = None
        try:
            if spec.labels.physical:
                from grasp_sim.dataset.physical import GraspLab

                lab = GraspLab(scene, spec.labels)
            view = LeftView(scene, spec.perception)
            grasp, whole = view.masks()
            if grasp.sum() < min_pixels:
                continue
            rgb = view.rgb(rng)
            meta = _describe(scene, scale, attempt, grasp, whole)
            if spec.perception != "ideal":
                meta["perception"] = spec.perception
            labeller = labeller or physical_labels
            labels = None if lab is None else labeller(lab, view, rgb, whole, rng)
        finally:
            if view is not None:
                view.close()
            scene.close()
        return Sample(rgb, grasp, whole, meta, labels)
    raise RuntimeError(f"{cls}: grasp region hidden in {MAX_ATTEMPTS} drawn scenes")


def physical_labels(
    lab, view: LeftView, rgb: np.ndarray, whole: np.ndarray, rng: np.random.Generator
) -> dict:
    """Candidates drawn from ``rng`` and their grasps' outcomes in the lab's scene (``rgb``,
    the image, is not looked at)."""
    from grasp_sim.dataset.physical import image_candidates, label_candidates

    depth, rig = view.depth_and_rig()
    pixels = image_candidates(whole, lab.labels, rng, rig)
    grasp_seed = int(rng.integers(2**63))
    return label_candidates(lab, rig, depth, pixels, grasp_seed)


class LeftView:
    """The left image and masks of a scene, through a camera model (the scene's own
    renders for ``ideal``)."""

    def __init__(self, scene, perception: str):
        from grasp_sim.world.camera_model import get_camera_model

        self.scene, self.model = scene, get_camera_model(perception)
        self.head = None
        if not self.model.is_ideal:
            from grasp_sim.world.camera_head import CameraHead

            self.head = CameraHead(scene.model, scene.rig, self.model)

    def masks(self) -> tuple[np.ndarray, np.ndarray]:
        """(grasp mask, object mask), bool (H, W)."""
        if self.head is None:
            return self.scene.render_masks("left")
        seg = self.head.geom_ids(self.scene.data, "left")
        return np.isin(seg, self.scene.grasp_geom_ids), np.isin(seg, self.scene.object_geom_ids)

    def rgb(self, rng: np.random.Generator) -> np.ndarray:
        """Left RGB (H, W, 3) uint8; the sensor noise (if any) drawn from ``rng``."""
        if self.head is None:
            return self.scene.render_rgb("left")
        return self.head.rgb(self.scene.data, "left", rng)

    def depth_and_rig(self) -> tuple[np.ndarray, object]:
        """True left depth (H, W) [m] per (distorted) pixel and the true rig to back-project
        it with (what an episode's ``observe`` gives its true-depth picks)."""
        if self.head is None:
            return self.scene.render_depth("left"), self.scene.rig
        return self.head.depth(self.scene.data, "left"), self.head.truth

    def close(self) -> None:
        """Frees the camera head's renderer (the scene's own stays)."""
        if self.head is not None:
            self.head.close()


def scaled_object(obj, factor: float):
    """``obj`` (an ObjectSpec) scaled about its frame origin by ``factor``, mass by factor^3.

    Hand-written here because the object library has no scaling; the grasp height bands
    scale with the object.
    """

    def band(rule):
        return rule if isinstance(rule, str) else (rule[0] * factor, rule[1] * factor)

    parts = tuple(
        replace(
            p,
            visual=p.visual.copy().apply_scale(factor),
            hulls=tuple(h.copy().apply_scale(factor) for h in p.hulls),
            grasp=band(p.grasp),
        )
        for p in obj.parts
    )
    return replace(obj, parts=parts, mass_kg=obj.mass_kg * factor**3)


def _describe(scene, scale: float, attempt: int, grasp: np.ndarray, whole: np.ndarray) -> dict:
    """Manifest fields of a rendered scene (rounded to keep the manifest small)."""
    m, d = scene.model, scene.data

    def r(a) -> list:
        return np.round(np.asarray(a, dtype=float), 6).tolist()

    body = scene.object_body_id
    return {
        "object": scene.object_name,
        "scale": round(scale, 6),
        "attempts": attempt,
        "grasp_pixels": int(grasp.sum()),
        "object_pixels": int(whole.sum()),
        "camera": {"K": r(scene.rig.K), "T_world_camera": r(scene.rig.T_world_left)},
        "lighting": {
            "headlight_ambient": r(m.vis.headlight.ambient),
            "headlight_diffuse": r(m.vis.headlight.diffuse),
            "lights": [
                {"pos": r(m.light_pos[i]), "dir": r(m.light_dir[i]), "diffuse": r(diff)}
                for i, diff in enumerate(m.light_diffuse)
            ],
        },
        "object_pose": {"pos": r(d.xpos[body]), "quat": r(d.xquat[body])},
    }

"""One grasp episode end to end: the only place where the world meets the classifier.

Data flow (paper section V.C): build the seeded scene, render the stereo pair, classify the
left image, choose the upper-rightmost good grasp point, triangulate it by block matching,
plan an approach from the right (Pinocchio IK), execute it in MuJoCo (move, approach,
close fully, lift, hold) and judge the grasp.

Grasp-point sources (``features``): any feature set of :data:`grasp_sim.vision.FEATURE_SETS`
(the shipped classifier in ``models/``), ``oracle`` (the upper-rightmost pixel of the
ground-truth grasp region and its true depth: the ceiling of the manipulation part) and
``random`` (a random pixel on the object, triangulated like a classifier's: the floor).

Choosing the grasp pixel: good points are the pixels with ``P >= threshold`` (paper
Figure 3: 98%). Components of fewer than ``min_region_px`` good pixels (8-connected) are
dropped as speckle. Of the rest, the chosen pixel maximises ``u - v`` (right = larger u,
up = smaller v in the image), ties broken by the smaller v. The same rule picks the oracle's
pixel on the ground-truth mask.

Failure codes of the record (``failure``; ``None`` on success):
    ``no_grasp_point``: no pixel reached the threshold (or the oracle/random source saw no
        grasp region/object pixel).
    ``no_disparity``: stereo block matching found no valid disparity around the pixel.
    ``ik_unreachable``, ``missed``, ``dropped``, ``sim_unstable``: from the executor, see
        :func:`grasp_sim.control.grasp.execute_grasp`.
"""

from __future__ import annotations

import time
import zlib
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from grasp_sim.episode_settings import EpisodeSettings
from grasp_sim.picking import (
    BASELINES,
    _classifier,
    _true_surface_point,
    check_source,
    choose_grasp_pixel,
    workspace_roi,
)

FAILURE_CODES = (
    "no_grasp_point",
    "no_disparity",
    "ik_unreachable",
    "missed",
    "dropped",
    "sim_unstable",
)
RECORD_KEYS = (
    "object",
    "features",
    "seed",
    "success",
    "failure",
    "grasp_pixel",
    "grasp_point_world",
    "grasp_point_true_world",
    "grasp_point_error_m",
    "lift_m",
    "timings",
)
TIMING_KEYS = ("build_s", "render_s", "classify_s", "stereo_s", "ik_s", "sim_s", "total_s")


@dataclass(frozen=True)
class EpisodeRecord:
    """The outcome of one episode (see DESIGN.md, "Episode record").

    Attributes:
        object, features, seed: What was run.
        success: The object ended held at least 5 cm above the table.
        failure: None or one of :data:`FAILURE_CODES`.
        grasp_pixel: [u, v] of the chosen left-image pixel, or None.
        grasp_point_world: Triangulated (or, for the oracle, true) point [m], or None.
        grasp_point_true_world: The true surface point at the pixel (rendered depth) [m].
        grasp_point_error_m: Distance between the two [m], or None.
        lift_m: Rise of the object's lowest point [m].
        timings: Seconds per stage (``TIMING_KEYS``).
        extra: Further diagnostics (probabilities, IK error, object pose, ...).
    """

    object: str
    features: str
    seed: int
    success: bool
    failure: str | None
    grasp_pixel: list[int] | None
    grasp_point_world: list[float] | None
    grasp_point_true_world: list[float] | None
    grasp_point_error_m: float | None
    lift_m: float
    timings: dict[str, float]
    extra: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON types; ``extra`` keys are merged at the top level."""
        d = {k: getattr(self, k) for k in RECORD_KEYS}
        d.update(self.extra)
        return d


def episode_streams(seed: int) -> tuple[np.random.Generator, ...]:
    """Independent generators (scene, pick, grasp) derived from the seed alone.

    The scene stream does not depend on the grasp-point source, so every feature set
    meets the same pose, lighting and colours for a seed.
    """
    children = np.random.SeedSequence([int(seed), zlib.crc32(b"episode")]).spawn(3)
    return tuple(np.random.default_rng(c) for c in children)


@dataclass
class EpisodeArtifacts:
    """What an episode saw, for pictures: images, the map, the pick, the video frames."""

    left: np.ndarray | None = None
    prob: np.ndarray | None = None
    good: np.ndarray | None = None
    pixel: tuple[int, int] | None = None
    frames: list[np.ndarray] = field(default_factory=list)


def run_episode(
    object_name: str,
    features: str,
    seed: int,
    settings: EpisodeSettings = EpisodeSettings(),  # noqa: B008 (frozen, so shareable)
    *,
    artifacts: EpisodeArtifacts | None = None,
    video_every: int = 0,
) -> EpisodeRecord:
    """Runs one grasp trial and returns its record.

    Args:
        object_name: A built-in object name or the path of a mesh file.
        features: A feature set name, ``oracle`` or ``random``.
        seed: Episode seed; the same seed and source give the same record, timings aside.
        settings: Episode settings.
        artifacts: If given, filled with the left image, probability map, chosen pixel
            and (with ``video_every``) overview-camera frames.
        video_every: Physics steps between overview frames (0 = no frames).

    Raises:
        UnknownNameError, MeshError, ModelFileError: bad object, source or model file.
    """
    from grasp_sim.control.grasp import execute_grasp
    from grasp_sim.perception import stereo
    from grasp_sim.world import robot
    from grasp_sim.world.objects import get_object
    from grasp_sim.world.scene import build_scene

    t_start = time.perf_counter()
    check_source(features)
    spec = get_object(object_name, grasp_region=settings.grasp_region)
    clf = _classifier(features) if features not in BASELINES else None
    scene_rng, pick_rng, grasp_rng = episode_streams(seed)
    timings = dict.fromkeys(TIMING_KEYS, 0.0)
    extra: dict[str, Any] = {"threshold": settings.threshold}

    def record(failure, pixel=None, point=None, true_point=None, lift=0.0, success=False):
        timings["total_s"] = time.perf_counter() - t_start
        err = None
        if point is not None and true_point is not None:
            err = float(np.linalg.norm(np.asarray(point) - np.asarray(true_point)))
        return EpisodeRecord(
            object=object_name,
            features=features,
            seed=int(seed),
            success=bool(success),
            failure=failure,
            grasp_pixel=None if pixel is None else [int(pixel[0]), int(pixel[1])],
            grasp_point_world=None if point is None else [float(x) for x in point],
            grasp_point_true_world=None if true_point is None else [float(x) for x in true_point],
            grasp_point_error_m=err,
            lift_m=float(lift),
            timings={k: round(float(v), 6) for k, v in timings.items()},
            extra=extra,
        )

    t = time.perf_counter()
    scene = build_scene(spec, scene_rng, settings.scene_settings())
    try:
        robot.reset_to_home(scene.model, scene.data)
        scene.settle(settings.settle_s)
        pose = scene.object_pose()
        extra["object_xy_yaw"] = [
            float(pose[0, 3]),
            float(pose[1, 3]),
            float(np.arctan2(pose[1, 0], pose[0, 0])),
        ]
        timings["build_s"] = time.perf_counter() - t

        t = time.perf_counter()
        left, right = scene.render_stereo()
        depth = scene.render_depth("left")
        grasp_mask, object_mask = scene.render_masks("left")
        timings["render_s"] = time.perf_counter() - t
        if artifacts is not None:
            artifacts.left = left

        # -- where to grasp -------------------------------------------------------------
        t = time.perf_counter()
        if features == "oracle":
            good = grasp_mask
            pixel = choose_grasp_pixel(good)
        elif features == "random":
            good = object_mask
            v, u = np.nonzero(object_mask)
            pixel = None
            if v.size:
                i = int(pick_rng.integers(v.size))
                pixel = (int(u[i]), int(v[i]))
        else:
            prob = clf.probability_map(left)
            good = prob >= settings.threshold
            if settings.roi_margin_m is not None:
                good &= workspace_roi(
                    scene.rig,
                    scene.settings.workspace_half_extent,
                    settings.roi_margin_m,
                    settings.roi_height_m,
                )
            pixel = choose_grasp_pixel(good, settings.min_region_px)
            extra["max_prob"] = float(prob.max())
            extra["n_good_points"] = int(good.sum())
            if artifacts is not None:
                artifacts.prob = prob
        timings["classify_s"] = time.perf_counter() - t
        if artifacts is not None:
            artifacts.good, artifacts.pixel = good, pixel
        if pixel is None:
            return record("no_grasp_point")
        u, v = pixel
        extra["pixel_on_object"] = bool(object_mask[v, u])
        extra["pixel_on_grasp_region"] = bool(grasp_mask[v, u])
        snap = settings.snap_px if clf is not None else 0
        true_point = _true_surface_point(scene.rig, depth, u, v, snap)

        # -- where it is in 3-d -----------------------------------------------------------
        t = time.perf_counter()
        if features == "oracle":
            point = true_point
        else:
            # See EpisodeSettings.snap_px: a pick just off a silhouette takes the nearest
            # surface (the object stands in front of the table).
            point = stereo.triangulate_pixel(
                left, right, scene.rig, (u, v), stereo.StereoSettings(snap_to_near_px=snap)
            )
        timings["stereo_s"] = time.perf_counter() - t
        if point is None:
            return record("no_disparity", pixel, None, true_point)

        # -- grasp it ---------------------------------------------------------------------
        on_frame: Callable | None = None
        if artifacts is not None and video_every > 0:

            def on_frame(_data) -> None:
                artifacts.frames.append(scene.render_rgb("overview"))

        result = execute_grasp(
            scene.model,
            scene.data,
            np.asarray(point, dtype=float),
            object_body=scene.object_body,
            settings=settings.grasp_settings(),
            rng=grasp_rng,
            on_frame=on_frame,
            frame_every=max(1, video_every),
        )
        timings["ik_s"] = float(result.ik_s)
        timings["sim_s"] = float(result.sim_s) - timings["ik_s"]
        extra["ik_pos_err_m"] = float(result.ik_pos_err_m)
        extra["touching"] = bool(result.touching)
        return record(result.failure, pixel, point, true_point, result.lift_m, result.success)
    finally:
        scene.close()


def run_trial(trial: Mapping[str, Any]) -> dict[str, Any]:
    """What the experiment runner calls in a worker: a trial dict in, a record dict out.

    Args:
        trial: ``{"object", "features", "seed", "settings"}``; ``settings`` is the
            experiment's episode table (see :meth:`EpisodeSettings.from_dict`).
    """
    settings = EpisodeSettings.from_dict(trial.get("settings"))
    rec = run_episode(str(trial["object"]), str(trial["features"]), int(trial["seed"]), settings)
    return rec.to_dict()


def strip_timings(record: Mapping[str, Any]) -> dict[str, Any]:
    """A record without its wall-clock timings (for determinism checks)."""
    return {k: v for k, v in record.items() if k != "timings"}

"""One grasp episode end to end: the only place where the world meets the classifier.

Data flow (paper section V.C): build the seeded scene and let the object settle, render the
stereo pair, ask the grasp-point source where to grasp (for a classifier: its map of the
left image, thresholded, the upper-rightmost good point chosen), find that point in 3-D
(block-matching stereo, or the true depth for a source allowed to see it), plan an approach
from the right (Pinocchio IK), execute it in MuJoCo (move, approach, close fully, lift,
hold) and judge the grasp.

Failure codes of the record (``failure``, a :class:`grasp_sim.failures.Failure` value;
``None`` on success):
    ``no_grasp_point``: no pixel reached the threshold (or a baseline saw no grasp region or
        object pixel).
    ``no_disparity``: stereo block matching found no valid disparity around the pixel (or
        there is no finite true depth at it).
    ``too_wide``: the robot's gripper opens less than the object is wide every way round
        (a parallel gripper; see :mod:`grasp_sim.episode.robot_episode`).
    ``ik_unreachable``, ``missed``, ``dropped``, ``sim_unstable``: from the executor, see
        :func:`grasp_sim.control.grasp.execute_grasp`.
"""

from __future__ import annotations

import contextlib
import dataclasses
import time
import zlib
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from typing import Any

import mujoco
import numpy as np

from grasp_sim.control.grasp_settings import GraspResult
from grasp_sim.episode.arms import resolve_arm
from grasp_sim.episode.motion_settings import motion_stream
from grasp_sim.episode.moving import Sighting, run_moving
from grasp_sim.episode.picking import choose_grasp_pixel, good_in_workspace, true_surface_point
from grasp_sim.episode.record import TIMING_KEYS, EpisodeRecord
from grasp_sim.episode.robot_episode import EpisodeRobot, GraspHint
from grasp_sim.episode.scene_cache import KeptScene, thread_scene_cache
from grasp_sim.episode.settings import EpisodeSettings
from grasp_sim.episode.sources import GraspSource, Observation, Pick, check_source, make_source
from grasp_sim.failures import Failure
from grasp_sim.perception import StereoSettings, triangulate_pixel
from grasp_sim.perception.camera_chain import StereoView, observe, scene_settings_for
from grasp_sim.world import robot
from grasp_sim.world.motion import SupportMotion
from grasp_sim.world.object_spec import ObjectSpec
from grasp_sim.world.objects import get_object
from grasp_sim.world.robots.labels import split_label
from grasp_sim.world.robots.registry import ROBOTS
from grasp_sim.world.scene import Scene, SceneSettings

Pixel = tuple[int, int]


def episode_streams(seed: int) -> tuple[np.random.Generator, ...]:
    """Independent generators (scene, pick, grasp) derived from the seed alone.

    The scene stream does not depend on the grasp-point source, so every source meets the
    same pose, lighting and colours for a seed.
    """
    children = np.random.SeedSequence([int(seed), zlib.crc32(b"episode")]).spawn(3)
    return tuple(np.random.default_rng(c) for c in children)


@dataclass
class EpisodeArtifacts:
    """What an episode saw, for pictures.

    Attributes:
        left: Left RGB image (H, W, 3), uint8.
        prob: The source's probability map (H, W), or None for a source that picks a pixel.
        good: Bool (H, W) map of the good points the pixel was chosen from.
        pixel: The chosen (u, v) [px], or None.
        frames: Overview-camera RGB frames (H, W, 3) of the grasp.
    """

    left: np.ndarray | None = None
    prob: np.ndarray | None = None
    good: np.ndarray | None = None
    pixel: Pixel | None = None
    frames: list[np.ndarray] = field(default_factory=list)


def run_episode(
    object_name: str,
    source: str | GraspSource,
    seed: int,
    settings: EpisodeSettings = EpisodeSettings(),  # noqa: B008 (frozen, so shareable)
    *,
    artifacts: EpisodeArtifacts | None = None,
    video_every: int = 0,
    reuse_scenes: bool = True,
) -> EpisodeRecord:
    """Runs one grasp trial and returns its record.

    Args:
        object_name: A built-in object name or the path of a mesh file.
        source: A source name (a feature set, ``oracle`` or ``random``) or a
            :class:`GraspSource`; its name is the record's ``features``.
        seed: Episode seed; the same seed and source give the same record, timings aside.
        settings: Episode settings.
        artifacts: If given, filled with the left image, probability map, chosen pixel
            and (with ``video_every``) overview-camera frames.
        video_every: Physics steps between overview frames (0 = no frames).
        reuse_scenes: Take the scene from this thread's cache (compiled once per object and
            scene settings, redrawn per seed; :mod:`grasp_sim.episode.scene_cache`) and keep
            it there; False builds a scene for this episode and frees it. The record is the
            same either way. Only the WAM's static scenes are kept (another robot's,
            or a moving support's, are built per episode).

    Raises:
        UnknownNameError, MeshError, ModelFileError: bad object, source or model file.
    """
    t_start = time.perf_counter()
    if isinstance(source, str):
        check_source(source)  # a bad source name is reported before a bad object
    spec = get_object(object_name, grasp_region=settings.grasp_region)
    if isinstance(source, str):
        source = make_source(source, settings.perception)
    log = _EpisodeLog(object_name, source.name, int(seed), t_start)
    log.extra["threshold"] = settings.threshold
    log.extra["protocol"] = settings.protocol
    log.extra["criterion"] = settings.criterion
    log.extra["attempts"] = 0  # approaches made; set by the grasp
    log.extra["arm_dynamics"] = settings.arm_dynamics
    if settings.motion.kind != "none":
        log.extra.update(settings.motion.labels())
    support = settings.motion.support(motion_stream(seed))
    log.extra["robot"] = settings.robot
    arm = EpisodeRobot.named(settings.robot)
    scene_rng, pick_rng, grasp_rng = episode_streams(seed)
    with log.timed("build_s"):
        scene_settings = dataclasses.replace(settings.scene, with_robot=True)
        scene_settings = scene_settings_for(scene_settings, settings.perception)
        kept, view = None, None
        if reuse_scenes and arm.is_wam and not support.moving:
            kept, view = _kept_scene(object_name, spec, seed, scene_rng, scene_settings, settings)
            scene = kept.scene
            robot.apply_arm_dynamics(scene.model, settings.arm_dynamics)
        else:
            scene = arm.build_scene(spec, scene_rng, scene_settings, settings.arm_dynamics, support)
    try:
        run = _EpisodeRun(
            scene, source, settings, log, artifacts, video_every, arm, support, kept=kept, view=view
        )
        return run.run(pick_rng, grasp_rng)
    finally:
        if kept is None:
            scene.close()


def _settle_key(seed: int, settings: EpisodeSettings) -> tuple:
    """What an episode's settled state and observation depend on besides its scene."""
    return (int(seed), settings.settle_s, settings.arm_dynamics, settings.perception)


def _kept_scene(
    object_name: str,
    spec: ObjectSpec,
    seed: int,
    scene_rng: np.random.Generator,
    scene_settings: SceneSettings,
    settings: EpisodeSettings,
) -> tuple[KeptScene, StereoView | None]:
    """The cached scene of the episode and, when it was last settled for this seed and
    settings, its restored observation (else the scene is redrawn for the seed)."""
    cache = thread_scene_cache()
    # repr: settings from a config may hold lists (unhashable); equal reprs, equal settings
    key = (object_name, settings.grasp_region, repr(scene_settings))
    kept = cache.peek(key)
    view = None if kept is None else kept.restore(_settle_key(seed, settings))
    if view is None:
        kept = cache.scene(key, spec, scene_rng, scene_settings)
    return kept, view


def run_trial(trial: Mapping[str, Any]) -> dict[str, Any]:
    """What the experiment runner calls in a worker: a trial dict in, a record dict out.

    Args:
        trial: ``{"object", "features", "seed", "settings"}`` and optionally ``"model"``;
            ``features`` is the arm's name and ``model`` its model file (see
            :func:`grasp_sim.episode.arms.resolve_arm`); ``settings`` is the experiment's
            episode table (see :meth:`EpisodeSettings.from_dict`). The record gets the arm's
            ``arm`` and ``model_sha256``. An ``ARM@ROBOT`` name (a robot axis,
            :mod:`grasp_sim.world.robots.labels`) runs the arm on that robot and keeps
            the label as the record's ``arm``.
    """
    label = str(trial["features"])
    name, robot = split_label(label, list(ROBOTS))  # an arm on a robot of a robot axis
    settings = EpisodeSettings.from_dict(trial.get("settings"))
    if robot is not None:
        settings = dataclasses.replace(settings, robot=robot)
    size = (settings.scene.width, settings.scene.height)
    arm = resolve_arm(name, trial.get("model"), image_size=size, perception=settings.perception)
    rec = run_episode(str(trial["object"]), arm.source(), int(trial["seed"]), settings)
    out = arm.annotate(rec.to_dict())
    if robot is not None:
        out["arm"] = label
    return out


@dataclass
class _EpisodeLog:
    """The bookkeeping of one episode: what runs, its stage timings [s] and diagnostics."""

    object_name: str
    features: str
    seed: int
    t_start: float
    timings: dict[str, float] = field(default_factory=lambda: dict.fromkeys(TIMING_KEYS, 0.0))
    extra: dict[str, Any] = field(default_factory=dict)

    @contextlib.contextmanager
    def timed(self, stage: str) -> Iterator[None]:
        """Adds the wall time of the block to ``stage`` (a :data:`TIMING_KEYS` key or a
        physics stage's ``stage_<name>_s``) [s]."""
        t = time.perf_counter()
        yield
        self.timings[stage] = self.timings.get(stage, 0.0) + time.perf_counter() - t

    def record(
        self,
        failure: str | None,
        pixel: Pixel | None = None,
        point: np.ndarray | None = None,
        true_point: np.ndarray | None = None,
        lift_m: float = 0.0,
        success: bool = False,
    ) -> EpisodeRecord:
        """The episode's record, with its total time taken now."""
        self.timings["total_s"] = time.perf_counter() - self.t_start
        err = None
        if point is not None and true_point is not None:
            err = float(np.linalg.norm(np.asarray(point) - np.asarray(true_point)))
        return EpisodeRecord(
            object=self.object_name,
            features=self.features,
            seed=self.seed,
            success=bool(success),
            failure=None if failure is None else Failure(failure).value,
            grasp_pixel=None if pixel is None else [int(pixel[0]), int(pixel[1])],
            grasp_point_world=None if point is None else [float(x) for x in point],
            grasp_point_true_world=None if true_point is None else [float(x) for x in true_point],
            grasp_point_error_m=err,
            lift_m=float(lift_m),
            timings={k: round(float(v), 6) for k, v in self.timings.items()},
            extra=self.extra,
        )


@dataclass
class _OverviewFrames:
    """The executor's frame callback: appends an overview-camera render to ``frames``."""

    scene: Scene
    frames: list[np.ndarray]

    def __call__(self, _data: mujoco.MjData) -> None:
        self.frames.append(self.scene.render_rgb("overview"))


@dataclass
class _EpisodeRun:
    """The steps of one episode in its built scene, each on a screen."""

    scene: Scene
    source: GraspSource
    settings: EpisodeSettings
    log: _EpisodeLog
    artifacts: EpisodeArtifacts | None
    video_every: int
    arm: EpisodeRobot
    support: SupportMotion = SupportMotion()  # the moving support (kind none: static)
    hint: GraspHint | None = None  # what a parallel gripper's planner is told (set by perceive)
    pipeline_rig: Any = None  # the rig stereo triangulates with (set by observe)
    kept: KeptScene | None = None  # the scene's place in the cache, if it has one
    view: StereoView | None = None  # a restored scene's observation (used by the first look)

    def run(self, pick_rng: np.random.Generator, grasp_rng: np.random.Generator) -> EpisodeRecord:
        """Settle, look, choose, locate, grasp: the record of the episode."""
        with self.log.timed("build_s"), self.log.timed("stage_settle_s"):
            if self.view is None:
                self.settle()
            self.log_pose()
        self.log.timings["stage_settle_sim_s"] = self.scene.data.time
        if self.support.moving:
            return run_moving(self, self.support, pick_rng, grasp_rng)
        seen = self.perceive(pick_rng)
        if seen.failure is not None:
            return self.finish(seen)
        if self.arm.too_wide(self.scene.spec):
            return self.finish(dataclasses.replace(seen, failure=Failure.TOO_WIDE.value))
        return self.finish(seen, self.grasp(seen.point, grasp_rng))

    def perceive(self, pick_rng: np.random.Generator) -> Sighting:
        """Look, choose, locate: the grasp pixel and its 3-D point from one stereo pair."""
        with self.log.timed("render_s"):
            obs = self.observe(pick_rng)
        t = time.perf_counter()
        with self.log.timed("classify_s"):
            pick, pixel = self.choose(obs)
        if pixel is None:
            return Sighting(Failure.NO_GRASP_POINT.value, wall_s=time.perf_counter() - t)
        u, v = pixel
        self.log.extra["pixel_on_object"] = bool(obs.object_mask[v, u])
        self.log.extra["pixel_on_grasp_region"] = bool(obs.grasp_mask[v, u])
        snap_px = self.settings.snap_px if pick.snap else 0
        true_point = true_surface_point(obs.rig, obs.depth, u, v, snap_px)
        with self.log.timed("stereo_s"):
            point = true_point if pick.true_depth else self.triangulate(obs, pixel, snap_px)
        wall_s = time.perf_counter() - t
        if point is None:
            return Sighting(Failure.NO_DISPARITY.value, pixel, None, true_point, wall_s)
        with self.log.timed("stereo_s"):
            self.hint = self.arm.look(obs, self.pipeline_rig or obs.rig, pixel, point)
        return Sighting(None, pixel, np.asarray(point, dtype=float), true_point, wall_s)

    def finish(self, seen: Sighting, result: GraspResult | None = None) -> EpisodeRecord:
        """The record of a sighting that stopped the episode, or of its grasp's result."""
        if result is None:
            return self.log.record(seen.failure, seen.pixel, seen.point, seen.true_point)
        return self.log.record(
            result.failure, seen.pixel, seen.point, seen.true_point, result.lift_m, result.success
        )

    def settle(self) -> None:
        """Arm at home, the object at rest."""
        self.arm.reset(self.scene)
        self.scene.settle(self.settings.settle_s)

    def log_pose(self) -> None:
        """Records the object's pose (x [m], y [m], yaw)."""
        pose = self.scene.object_pose()
        self.log.extra["object_xy_yaw"] = [
            float(pose[0, 3]),
            float(pose[1, 3]),
            float(np.arctan2(pose[1, 0], pose[0, 0])),
        ]

    def observe(self, pick_rng: np.random.Generator) -> Observation:
        """Renders the stereo pair and the left ground truth (depth, grasp and object masks)
        through the settings' camera model (``grasp_sim.perception.camera_chain``), unless
        the scene was restored with its ``view`` (the first look only); a kept scene
        remembers what it saw."""
        view, self.view = self.view, None
        if view is None:
            view = observe(self.scene, self.settings.perception, self.log.seed)
            if self.kept is not None:
                self.kept.remember(_settle_key(self.log.seed, self.settings), view)
        self.log.extra["perception"] = view.perception
        self.pipeline_rig = view.pipeline
        left, right = view.left, view.right
        if self.artifacts is not None:
            self.artifacts.left = left
        return Observation(
            left,
            right,
            view.truth,
            pick_rng,
            view.depth,
            view.grasp_mask,
            view.object_mask,
            view.pipeline,
        )

    def choose(self, obs: Observation) -> tuple[Pick, Pixel | None]:
        """The source's pick and the grasp pixel: its own, or chosen from its map."""
        pick = self.source.propose(obs)
        good, pixel = pick.region, pick.pixel
        if pick.prob is not None:
            good, pixel = self.choose_from_map(obs, pick.prob, pick.threshold)
        if self.artifacts is not None:
            self.artifacts.prob = pick.prob
            self.artifacts.good, self.artifacts.pixel = good, pixel
        return pick, pixel

    def choose_from_map(
        self, obs: Observation, prob: np.ndarray, threshold: float | None = None
    ) -> tuple[np.ndarray, Pixel | None]:
        """Good points (threshold, workspace ROI) and the pixel rule on them, without speckle.

        ``threshold`` is the map's own (a model file's operating point); None, or the
        settings' ``model_thresholds`` off, takes the settings' ``threshold``.
        """
        s = self.settings
        threshold = s.map_threshold(threshold)
        self.log.extra["threshold"] = threshold
        good = good_in_workspace(prob, threshold, obs.rig, s)
        pixel = choose_grasp_pixel(good, s.min_region_px)
        self.log.extra["max_prob"] = float(prob.max())
        self.log.extra["n_good_points"] = int(good.sum())
        return good, pixel

    def triangulate(self, obs: Observation, pixel: Pixel, snap_px: int) -> np.ndarray | None:
        """Stereo's world point [m] of the pixel; a pick just off a silhouette may snap
        to the nearest surface within ``snap_px`` (the object stands in front of the table).
        """
        return triangulate_pixel(
            obs.left,
            obs.right,
            self.pipeline_rig or obs.rig,
            pixel,
            StereoSettings(snap_to_near_px=snap_px),
        )

    def grasp(
        self, point: np.ndarray, grasp_rng: np.random.Generator, retarget: Any = None
    ) -> GraspResult:
        """Executes the grasp at the world point [m]; records its IK and physics times.

        ``retarget`` (the closed loop's, see :mod:`grasp_sim.episode.moving`) may move the
        target during the grasp; a parallel gripper's planner gets the latest ``hint``.
        """
        on_frame = None
        if self.artifacts is not None and self.video_every > 0:
            on_frame = _OverviewFrames(self.scene, self.artifacts.frames)
        result = self.arm.grasp(
            self.scene,
            point,
            self.settings.grasp,
            grasp_rng,
            on_frame,
            max(1, self.video_every),
            self.hint,
            retarget,
        )
        self.log.timings["ik_s"] = float(result.ik_s)
        self.log.timings["sim_s"] = float(result.sim_s) - self.log.timings["ik_s"]
        for stage, (wall, simulated) in result.stages.items():
            self.log.timings[f"stage_{stage}_s"] = wall
            self.log.timings[f"stage_{stage}_sim_s"] = simulated
        self.log.extra["ik_pos_err_m"] = float(result.ik_pos_err_m)
        self.log.extra["touching"] = bool(result.touching)
        self.log.extra["attempts"] = int(result.attempts)
        self.log.extra["opposing_contacts"] = bool(result.opposing)
        self.log.extra["hand_parts_touching"] = list(result.parts)
        self.log.extra["struck_before_approach"] = bool(result.struck_before_approach)
        return result

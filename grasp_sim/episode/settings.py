"""How one episode runs: :class:`EpisodeSettings`, and reading it from a config's tables."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from grasp_sim.control.grasp_settings import GraspSettings
from grasp_sim.control.protocols import get_criterion, get_protocol
from grasp_sim.episode.motion_settings import MotionSettings
from grasp_sim.exceptions import ConfigError
from grasp_sim.world.camera_model import DEFAULT_PRESET
from grasp_sim.world.robot import get_arm_dynamics
from grasp_sim.world.robots.registry import DEFAULT_ROBOT, get_robot
from grasp_sim.world.scene_settings import SceneSettings

# The episode's scene always holds the arm and hand that grasp.
EPISODE_SCENE = SceneSettings(with_robot=True)

# Keys of a config's [pose] and [lighting] tables, and the SceneSettings fields they set.
_POSE_KEYS = {
    "workspace_half_extent": "workspace_half_extent",
    "yaw_range_deg": "yaw_range_deg",
    "object_xy": "object_xy",
}
# Keys of a config's [episode] table naming a preset, and how each is looked up.
_CHOICES = {"protocol": get_protocol, "criterion": get_criterion}
_LIGHTING_KEYS = {
    "randomize": "randomize_lighting",
    "randomize_lighting": "randomize_lighting",
    "shadows": "shadows",
    "randomize_colors": "randomize_colors",
}


@dataclass(frozen=True)
class EpisodeSettings:
    """How one episode runs. Variants through ``dataclasses.replace``.

    Attributes:
        threshold: Good grasp points have ``P(z=1|x) >= threshold`` (paper Figure 3: 0.98).
        model_thresholds: A model file with its own good-point threshold (a map of grasp
            outcomes: ``train --labels physical`` writes 0.5, "more likely to hold than
            not") is thresholded there instead; False holds every map to ``threshold``.
            The records' ``threshold`` is the one used.
        min_region_px: Good-point components smaller than this are dropped [px].
        settle_s: Physics time for the object to come to rest before the images [s].
        scene: How the scene is built (pose and lighting ranges, image size, timestep). The
            episode always builds it with the robot, whatever ``scene.with_robot`` says.
        grasp: How the grasp is executed (timing, thresholds, IK, approach offsets).
        roi_margin_m: Good points are looked for only where the workspace box (the
            object patch grown by this margin, from the table top up to ``roi_height_m``)
            projects into the left image; None looks everywhere. The robot knows where its
            table is (the paper's camera is fixed and the objects are placed on taped
            marks), and without this the far table edge, a strong edge filter response,
            is often the upper-rightmost "good" point [m].
        roi_height_m: Height of the workspace box above the table top [m].
        snap_px: A classifier's good points straddle an object's silhouette by a few
            pixels (its filter and window footprint), so the upper-rightmost pick often sits
            just off the object, on the table behind it; for a source whose picks snap
            (:attr:`grasp_sim.episode.Pick.snap`), stereo then takes the nearest surface
            within this radius [px]. 0 triangulates the pixel's own surface.
        grasp_region: How a mesh file's good grasping points are marked (see
            :func:`grasp_sim.world.objects.get_object`); None = its documented default.
        perception: The camera model preset (:mod:`grasp_sim.world.camera_model`):
            "bumblebee2" (the default) or "ideal" (pinholes, no noise, true calibration).
        arm_dynamics: The arm's servos and gravity compensation:
            ``barrett`` (libbarrett's gains and torque limits, gravity compensated
            through the actuators) or ``ideal`` (stiff servos, exact gravity
            compensation outside them), see :data:`grasp_sim.world.robot.ARM_DYNAMICS`.
            The WAM's only; another robot keeps its own servos.
        robot: The manipulator (:func:`grasp_sim.world.robots.get_robot`): ``wam`` (the
            WAM + BarrettHand), ``panda`` (Franka Panda, parallel gripper) or the path of a
            URDF with its TOML beside it.
        motion: How the object moves and the robot copes (a config's ``[motion]`` table,
            one grid cell; kind ``none``, the default, is the static episode).

    The protocol and the success criterion live in ``grasp`` (:attr:`protocol`,
    :attr:`criterion` name them); a config sets them with ``protocol = ...`` and
    ``criterion = ...`` in its ``[episode]`` table.
    """

    threshold: float = 0.98
    model_thresholds: bool = True
    min_region_px: int = 20
    settle_s: float = 0.3
    scene: SceneSettings = EPISODE_SCENE
    grasp: GraspSettings = field(default_factory=GraspSettings)
    roi_margin_m: float | None = 0.08
    roi_height_m: float = 0.30
    snap_px: int = 6
    grasp_region: str | None = None
    perception: str = DEFAULT_PRESET
    arm_dynamics: str = "barrett"
    motion: MotionSettings = MotionSettings()
    robot: str = DEFAULT_ROBOT

    def __post_init__(self) -> None:
        get_arm_dynamics(self.arm_dynamics)  # an unknown name is a UnknownNameError
        get_robot(self.robot)  # an unknown name or a bad URDF is a GraspSimError
        if self.motion.strategy == "closed_loop" and self.robot != DEFAULT_ROBOT:
            raise ConfigError(
                f"motion strategy 'closed_loop' runs on the {DEFAULT_ROBOT} only, "
                f"not on robot {self.robot!r} (use open_loop or predictive)"
            )

    def map_threshold(self, own: float | None) -> float:
        """The good-point threshold of a map whose own threshold is ``own`` (a model
        file's, None if it has none): ``own`` under ``model_thresholds``, else
        ``threshold``."""
        return float(own) if own is not None and self.model_thresholds else self.threshold

    @property
    def protocol(self) -> str:
        """The protocol's name (``paper``, ``touch_retry``)."""
        return self.grasp.protocol.name

    @property
    def criterion(self) -> str:
        """The success criterion's name (``held``, ``lift_only``)."""
        return self.grasp.criterion.name

    def with_protocol(self, protocol: str | None, criterion: str | None) -> EpisodeSettings:
        """These settings with the named protocol and criterion (None keeps the present).

        Raises:
            UnknownNameError: An unknown name (the message lists the known ones).
        """
        grasp = self.grasp
        if protocol is not None:
            grasp = dataclasses.replace(grasp, protocol=get_protocol(protocol))
        if criterion is not None:
            grasp = dataclasses.replace(grasp, criterion=get_criterion(criterion))
        return dataclasses.replace(self, grasp=grasp)

    @classmethod
    def from_dict(cls, settings: Mapping[str, Any] | None) -> EpisodeSettings:
        """Builds settings from an experiment config's tables (a trial's ``settings``).

        Accepted keys: this class's fields, with ``scene`` and ``grasp`` as tables of
        :class:`SceneSettings` and :class:`GraspSettings` fields (nested tables for nested
        settings, e.g. ``grasp.approach``), plus ``pose`` (``workspace_half_extent``,
        ``yaw_range_deg``, ``object_xy``) and ``lighting`` (``randomize`` ->
        ``randomize_lighting``, ``shadows``, ``randomize_colors``), which are folded into
        ``scene``, and ``protocol`` and ``criterion`` (preset names), which are folded
        into ``grasp``, and ``motion``, a table of :class:`MotionSettings` fields.

        Raises:
            ConfigError: An unknown key, at any level (the message lists the known ones).
            UnknownNameError: An unknown protocol or criterion name.
        """
        d = dict(settings or {})
        chosen = {k: d.pop(k) for k in _CHOICES if k in d}
        scene = dict(d.pop("scene", {}) or {})
        scene.update(_rename(d.pop("pose", {}) or {}, _POSE_KEYS, "pose"))
        scene.update(_rename(d.pop("lighting", {}) or {}, _LIGHTING_KEYS, "lighting"))
        grasp = dict(d.pop("grasp", {}) or {})
        motion = dict(d.pop("motion", {}) or {})
        known = {f.name for f in dataclasses.fields(cls)} - {"scene", "grasp", "motion"}
        unknown = sorted(set(d) - known)
        if unknown:
            tables = {"scene", "grasp", "motion", "pose", "lighting", *_CHOICES}
            raise ConfigError(
                f"unknown episode setting(s) {', '.join(unknown)}; known: "
                f"{', '.join(sorted(known | tables))}"
            )
        for key, value in chosen.items():
            if not isinstance(value, str):
                raise ConfigError(f"episode {key} must be a name, got {value!r}")
            grasp[key] = _CHOICES[key](value)
        return cls(
            scene=_replace(SceneSettings(), {**scene, "with_robot": True}, "scene"),
            grasp=_replace(GraspSettings(), grasp, "grasp"),
            motion=_replace(MotionSettings(), motion, "motion"),
            **d,
        )


def _rename(table: Mapping[str, Any], names: Mapping[str, str], what: str) -> dict[str, Any]:
    """The table with its keys renamed by ``names``; an unknown key is a ConfigError."""
    unknown = sorted(set(table) - set(names))
    if unknown:
        raise ConfigError(
            f"unknown {what} setting(s) {', '.join(unknown)}; known: {', '.join(sorted(names))}"
        )
    return {names[k]: v for k, v in table.items()}


def _replace(base: Any, overrides: Mapping[str, Any], what: str) -> Any:
    """``base`` (a frozen dataclass) with fields from a table, nested tables recursively.

    Lists become tuples where the field's default is a tuple (TOML has no tuples).
    """
    fields = {f.name for f in dataclasses.fields(base)}
    unknown = sorted(set(overrides) - fields)
    if unknown:
        raise ConfigError(
            f"unknown {what} setting(s) {', '.join(unknown)}; known: {', '.join(sorted(fields))}"
        )
    values = {}
    for key, value in overrides.items():
        default = getattr(base, key)
        if dataclasses.is_dataclass(default) and isinstance(value, Mapping):
            value = _replace(default, value, f"{what}.{key}")  # e.g. grasp.approach
        elif isinstance(default, tuple):
            value = tuple(value)
        values[key] = value
    return dataclasses.replace(base, **values)

"""Experiment configs: which feature sets meet which objects, how often, from which seed.

A config is a TOML file (the shipped ones live in ``experiments/``)::

    features = ["full", "hyp12", "oracle"]   # feature sets and baselines
    objects  = ["eraser", "mug"]             # built-in names or mesh paths
    trials   = 2                             # per object x feature set
    seed     = 0

    [lighting]            # optional, handed to the episode as settings["lighting"]
    [pose]                # optional, handed to the episode as settings["pose"]
    [episode]             # optional episode settings; two keys belong to the runner:
    function  = "grasp_sim.episode:run_trial"   # the trial callable, "module:function"
    timeout_s = 180                             # a trial running longer is recorded as an error

Trial ``i`` of an object uses the seed :func:`trial_seed` derives from (``seed``, object,
``i``) alone, so every feature set meets the same poses and lighting, whatever the worker or
backend that runs it.
"""

from __future__ import annotations

import dataclasses
import math
import zlib
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from grasp_sim.exceptions import ConfigError, InputFileError
from grasp_sim.paths import EXPERIMENTS_DIR

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10: the same parser, packaged as tomli
    import tomli as tomllib  # type: ignore[no-redef]

DEFAULT_TRIAL_FN = "grasp_sim.episode:run_trial"
# Generous against the ~3 s of an episode: a worker's first trial also pays its imports.
DEFAULT_TIMEOUT_S = 180.0
DEFAULT_CONFIG = "default"

_REQUIRED = ("features", "objects", "trials", "seed")
_TABLES = ("lighting", "pose", "episode")
_KNOWN_KEYS = frozenset(_REQUIRED + _TABLES + ("name", "description"))
_RUNNER_KEYS = ("function", "timeout_s")


@dataclass(frozen=True)
class Trial:
    """One grasp trial of an experiment's grid.

    Attributes:
        object: Object name or mesh path.
        features: Feature set or baseline.
        index: Index of the trial within its object x feature-set pair.
        seed: The episode seed, :func:`trial_seed` of (experiment seed, object, index).
    """

    object: str
    features: str
    index: int
    seed: int

    @property
    def key(self) -> tuple[str, str, int]:
        """What identifies the trial in the log: (object, features, index)."""
        return self.object, self.features, self.index

    def payload(self, settings: Mapping[str, Any]) -> dict[str, Any]:
        """The dict the trial callable receives (API.md, ``run_trial``)."""
        return {
            "object": self.object,
            "features": self.features,
            "seed": self.seed,
            "settings": dict(settings),
        }


@dataclass(frozen=True)
class ExperimentConfig:
    """One experiment: the grid of feature sets x objects x trials, and its settings.

    Attributes:
        features: Feature sets and baselines, in report order.
        objects: Built-in object names or mesh paths, in report order.
        trials: Trials per object x feature set.
        seed: Base seed of every trial seed.
        lighting: Lighting ranges, handed to the episode as ``settings["lighting"]``.
        pose: Pose ranges, handed to the episode as ``settings["pose"]``.
        episode: Episode settings (the ``[episode]`` table less the runner's keys).
        trial_fn: The trial callable, ``"module:function"``, taking a trial dict and
            returning an episode record dict.
        timeout_s: Wall-clock limit of one trial [s].
        name: A label for the report (the config file's stem by default).
        description: Free text from the config.
    """

    features: tuple[str, ...]
    objects: tuple[str, ...]
    trials: int
    seed: int
    lighting: Mapping[str, Any] = field(default_factory=dict)
    pose: Mapping[str, Any] = field(default_factory=dict)
    episode: Mapping[str, Any] = field(default_factory=dict)
    trial_fn: str = DEFAULT_TRIAL_FN
    timeout_s: float = DEFAULT_TIMEOUT_S
    name: str = "experiment"
    description: str = ""

    def settings(self) -> dict[str, Any]:
        """The settings dict every trial of this experiment hands to the episode."""
        settings = dict(self.episode)
        if self.lighting:
            settings["lighting"] = dict(self.lighting)
        if self.pose:
            settings["pose"] = dict(self.pose)
        return settings

    def to_dict(self) -> dict[str, Any]:
        """The config as a TOML-shaped dict; :func:`parse_config` reads it back."""
        return {
            "name": self.name,
            "description": self.description,
            "features": list(self.features),
            "objects": list(self.objects),
            "trials": self.trials,
            "seed": self.seed,
            "lighting": dict(self.lighting),
            "pose": dict(self.pose),
            "episode": {**self.episode, "function": self.trial_fn, "timeout_s": self.timeout_s},
        }

    def identity(self) -> dict[str, Any]:
        """What makes two runs the same experiment.

        The trial count is left out on purpose: trial seeds do not depend on it, so a
        larger ``--trials`` extends the same grid. The label and time limit change no record.
        """
        identity = self.to_dict()
        for key in ("name", "description", "trials"):
            del identity[key]
        del identity["episode"]["timeout_s"]
        return identity

    def plan(self) -> list[Trial]:
        """Every trial of the grid, trial index outermost.

        Interleaving objects and feature sets means a run stopped half-way has tallied every
        pair about equally often.
        """
        return [
            Trial(obj, features, index, trial_seed(self.seed, obj, index))
            for index in range(self.trials)
            for obj in self.objects
            for features in self.features
        ]

    def with_trials(self, trials: int) -> ExperimentConfig:
        """The same experiment with another trial count (``--trials``)."""
        _check_int("trials", trials, minimum=1)
        return dataclasses.replace(self, trials=trials)


def trial_seed(seed: int, obj: str, index: int) -> int:
    """The seed of trial ``index`` of object ``obj``: a function of these three alone.

    Args:
        seed: The experiment's base seed (>= 0).
        obj: The object's name or mesh path, as written in the config.
        index: The trial's index within its object x feature-set pair (>= 0).

    Returns:
        A seed in [0, 2**32), the same for every feature set.
    """
    # SeedSequence mixes the three words well, so neighbouring trials get unrelated seeds;
    # crc32 (unlike hash()) is the same in every process.
    words = [seed, zlib.crc32(obj.encode("utf-8")), index]
    return int(np.random.SeedSequence(words).generate_state(1, dtype=np.uint32)[0])


def resolve_config_path(config: str | Path | None) -> Path:
    """The file a CONFIG argument names: a path, or a shipped config's name.

    Args:
        config: A TOML path, the stem of a file in ``experiments/`` (``"smoke"``), or
            None for the default experiment (the paper's robot validation).
    """
    name = DEFAULT_CONFIG if config is None else str(config)
    path = Path(name).expanduser()
    if path.is_file():
        return path
    shipped = EXPERIMENTS_DIR / f"{name}.toml"
    if path.suffix == "" and shipped.is_file():
        return shipped
    known = sorted(p.stem for p in EXPERIMENTS_DIR.glob("*.toml"))
    raise InputFileError(
        f"no experiment config {name!r}: not a file, nor a shipped config"
        f" (shipped: {', '.join(known) or 'none'})"
    )


def load_config(config: str | Path | None = None) -> ExperimentConfig:
    """Reads and checks a TOML experiment config (its names are checked by
    :func:`validate_config`).

    Args:
        config: See :func:`resolve_config_path`.

    Raises:
        InputFileError: No such file or shipped config.
        ConfigError: Not TOML, or keys missing, unknown or of the wrong type.
    """
    path = resolve_config_path(config)
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: not valid TOML: {exc}") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputFileError(f"cannot read experiment config {path}: {exc}") from None
    try:
        cfg = parse_config(data, name=path.stem)
    except ConfigError as exc:
        raise ConfigError(f"{path}: {exc}") from None
    # Mesh paths in a config are relative to the config's folder, not to the caller's.
    objects = tuple(_resolve_mesh(obj, path.parent) for obj in cfg.objects)
    return dataclasses.replace(cfg, objects=objects)


def parse_config(data: Mapping[str, Any], *, name: str = "experiment") -> ExperimentConfig:
    """Builds a config from a TOML-shaped dict, checking keys and types.

    Raises:
        ConfigError: A key missing, unknown or of the wrong type.
    """
    if not isinstance(data, Mapping):
        raise ConfigError("an experiment config must be a table")
    missing = [key for key in _REQUIRED if key not in data]
    if missing:
        raise ConfigError(f"missing key(s): {', '.join(missing)}")
    unknown = sorted(set(data) - _KNOWN_KEYS)
    if unknown:
        raise ConfigError(
            f"unknown key(s): {', '.join(unknown)}; known: {', '.join(sorted(_KNOWN_KEYS))}"
        )
    for table in _TABLES:
        if not isinstance(data.get(table, {}), Mapping):
            raise ConfigError(f"{table!r} must be a table")
    episode = dict(data.get("episode", {}))
    trial_fn = episode.pop("function", DEFAULT_TRIAL_FN)
    if not isinstance(trial_fn, str) or trial_fn.count(":") != 1:
        raise ConfigError(f"episode.function must be 'module:function', not {trial_fn!r}")
    timeout_s = episode.pop("timeout_s", DEFAULT_TIMEOUT_S)
    if isinstance(timeout_s, bool) or not isinstance(timeout_s, int | float):
        raise ConfigError(f"episode.timeout_s must be a number, not {timeout_s!r}")
    if not (math.isfinite(timeout_s) and timeout_s > 0):
        raise ConfigError(f"episode.timeout_s must be positive, not {timeout_s!r}")
    for text in ("name", "description"):
        if not isinstance(data.get(text, ""), str):
            raise ConfigError(f"{text!r} must be a string")
    return ExperimentConfig(
        features=_names("features", data["features"]),
        objects=_names("objects", data["objects"]),
        trials=_check_int("trials", data["trials"], minimum=1),
        seed=_check_int("seed", data["seed"], minimum=0),
        lighting=dict(data.get("lighting", {})),
        pose=dict(data.get("pose", {})),
        episode=episode,
        trial_fn=trial_fn,
        timeout_s=float(timeout_s),
        name=data.get("name", name),
        description=data.get("description", ""),
    )


def validate_config(config: ExperimentConfig) -> None:
    """Checks what a worker would trip over: names, and the episode settings.

    Raises:
        UnknownNameError: An unknown feature set or object name.
        MeshError: An object mesh that cannot be loaded.
        ConfigError: Episode settings the episode does not know (default trial function).
        ModelFileError: A feature set without its trained model (default trial function).
    """
    # Lazy: the episode, world and vision packages are heavy, and a config parses without them.
    from grasp_sim.episode import BASELINES, EpisodeSettings, check_source
    from grasp_sim.vision import load_model
    from grasp_sim.world.objects import get_object

    for features in config.features:
        check_source(features)
    for obj in config.objects:
        get_object(obj)
    if config.trial_fn == DEFAULT_TRIAL_FN:
        EpisodeSettings.from_dict(config.settings())
        for features in config.features:
            if features not in BASELINES:
                load_model(features)


def _names(key: str, value: Any) -> tuple[str, ...]:
    if isinstance(value, str):
        value = [value]
    if not isinstance(value, list) or not value:
        raise ConfigError(f"{key!r} must be a non-empty list of names")
    if not all(isinstance(v, str) and v for v in value):
        raise ConfigError(f"{key!r} must hold non-empty strings, not {value!r}")
    repeated = sorted({v for v in value if value.count(v) > 1})
    if repeated:
        raise ConfigError(f"{key!r} names {', '.join(repeated)} more than once")
    return tuple(value)


def _check_int(key: str, value: Any, *, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        raise ConfigError(f"{key!r} must be an integer >= {minimum}, not {value!r}")
    return value


def _resolve_mesh(obj: str, folder: Path) -> str:
    from grasp_sim.world.objects import MESH_SUFFIXES

    path = Path(obj).expanduser()
    if path.suffix.lower() in MESH_SUFFIXES and not path.is_absolute():
        candidate = folder / path
        if candidate.exists():
            return str(candidate.resolve())
    return obj

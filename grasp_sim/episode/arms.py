"""Arms of a comparison: a grasp-point source with a name, and the file that makes it.

An experiment compares arms, and a record says which arm made it (``arm``) and which model
file or code it ran (``model_sha256``). An arm name is one of:

    a feature set (``full``, ``hyp1``, ...): its shipped model ``models/<set>.npz``, or the
        model file given for it (``models = {full = "path.npz"}``, ``--models DIR``), which
        must be a model of that feature set;
    a baseline (``oracle``, ``random``, ``silhouette``): the truth-seeing pick rules;
    a control (``objectness``): a ``full`` classifier trained on whole-object labels, shipped
        as ``models/objectness.npz``;
    ``geometry``: the shipped stereo-geometry model ``models/physical/geometry.npz``
        (:data:`SHIPPED_MODELS`), or the model file given for it;
    any other name given a model file: that file's classifier, of whatever feature set, or a
        stereo-geometry model (``grasp-sim train --features geometry``; its records'
        ``features`` say ``stereo_geometry``);
    a predictor ``module:callable`` or ``path/file.py:callable`` (see :mod:`predictors`).

The record's ``features`` stays the feature-set or baseline name (a predictor's: its arm
name), so logs written before arms existed still report.
"""

from __future__ import annotations

import functools
import hashlib
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from grasp_sim.episode.predictors import (
    PredictorSource,
    is_predictor_spec,
    load_predictor,
    probe,
)
from grasp_sim.episode.sources import (
    BASELINE_SOURCES,
    BASELINES,
    ClassifierSource,
    GeometrySource,
    GraspSource,
)
from grasp_sim.exceptions import ModelFileError, UnknownNameError
from grasp_sim.paths import MODELS_DIR, REPO_ROOT
from grasp_sim.vision import (
    FEATURE_SETS,
    GraspClassifier,
    model_path,
    shipped_path,
)
from grasp_sim.vision.geometry import MODEL_KIND, GeometryClassifier, load_classifier
from grasp_sim.world import layout

PROBE_SIZE = (layout.IMAGE_WIDTH, layout.IMAGE_HEIGHT)  # the episode's default image [px]

# Control arms: a model file in models/ and the feature set it must be of.
CONTROLS = {"objectness": "full"}
CONTROL_COMMAND = (
    "grasp-sim train --data data/synthetic-s1-n100 --features full --labels object"
    " --name objectness --fraction 0.2 --out models/ --seed 0 (see models/README.md)"
)

# Shipped model files an arm of that name runs when given none (relative to models/): the
# stereo-geometry classifier trained on simulated grasp outcomes (models/README.md).
SHIPPED_MODELS = {"geometry": "physical/geometry.npz"}

KIND_FEATURE_SET = "feature_set"
KIND_MODEL = "model"  # a name that is no feature set, given a model file
KIND_BASELINE = "baseline"
KIND_CONTROL = "control"
KIND_PREDICTOR = "predictor"


@dataclass(frozen=True)
class Arm:
    """One arm of a comparison.

    Attributes:
        name: The arm's name, as the config lists it (a predictor: its spec).
        kind: One of the ``KIND_*`` values.
        features: What a record's ``features`` says: the feature set, baseline or, for a
            predictor, the arm name.
        model: The model file (a predictor: its module file), or None.
        model_sha256: SHA-256 (hex) of ``model``, or None.
    """

    name: str
    kind: str
    features: str
    model: str | None = None
    model_sha256: str | None = None

    def source(self) -> GraspSource:
        """The grasp-point source of the arm (models are loaded once per process).

        Raises:
            ModelFileError, PredictorError: As :func:`resolve_arm`.
        """
        if self.kind == KIND_BASELINE:
            return BASELINE_SOURCES[self.name]()
        if self.kind == KIND_PREDICTOR:
            return PredictorSource(self.name, load_predictor(self.name))
        expect = None if self.kind == KIND_MODEL else self.features
        classifier = _classifier(str(self.model), expect, self.model_sha256)
        if isinstance(classifier, GeometryClassifier):
            return GeometrySource(self.features, classifier)
        return ClassifierSource(self.features, classifier)

    def identity(self) -> dict[str, Any]:
        """What identifies the arm in ``experiment.json``: name, kind, features, model, hash."""
        return {
            "arm": self.name,
            "kind": self.kind,
            "features": self.features,
            "model": _shown_path(self.model),
            "model_sha256": self.model_sha256,
        }

    def annotate(self, record: Mapping[str, Any]) -> dict[str, Any]:
        """The record with ``arm`` and ``model_sha256`` after ``features`` (set to the arm's)."""
        out: dict[str, Any] = {}
        for key, value in record.items():
            if key in ("arm", "model_sha256"):
                continue
            out[key] = self.features if key == "features" else value
            if key == "features":
                out["arm"], out["model_sha256"] = self.name, self.model_sha256
        return out


def known_arm_names() -> list[str]:
    """Every arm name that needs no model file or code: feature sets, baselines, controls and
    shipped models."""
    return [*FEATURE_SETS, *BASELINES, *CONTROLS, *SHIPPED_MODELS]


def check_arm_name(name: str, model: str | Path | None = None) -> str:
    """Checks that a name can be an arm, without loading anything.

    Raises:
        UnknownNameError: Not a known name, a predictor spec, nor given a model file.
    """
    if name in known_arm_names() or is_predictor_spec(name) or model is not None:
        return name
    raise UnknownNameError("arm", name, [*known_arm_names(), "module:callable"])


def resolve_arm(
    name: str,
    model: str | Path | None = None,
    *,
    image_size: tuple[int, int] = PROBE_SIZE,
    perception: str | None = None,
) -> Arm:
    """The arm of a name, its model file checked and hashed (a predictor imported and probed).

    Args:
        name: An arm name (see the module docstring).
        model: A model file for the arm, or None for the shipped one.
        image_size: (width, height) [px] of the images a predictor is probed with.
        perception: The camera preset the arm will see: a shipped model trained on that
            preset's images (``models/<preset>/``) is taken where there is one.

    Raises:
        UnknownNameError: An unknown name (the message lists the known ones).
        ModelFileError: A missing or corrupt model file, or one of another feature set than
            the arm's; a model file given to a baseline or predictor.
        PredictorError: A predictor that cannot be imported, or fails on the probe image.
    """
    check_arm_name(name, model)
    if name in BASELINES or is_predictor_spec(name):
        if model is not None:
            raise ModelFileError(f"arm {name!r} takes no model file (given {model})")
        if name in BASELINES:
            return Arm(name, KIND_BASELINE, name)
        _probed(name, *image_size)
        module_file = load_predictor(name).module_file
        sha = None if module_file is None else file_sha256(module_file)
        return Arm(name, KIND_PREDICTOR, name, module_file, sha)
    if name in FEATURE_SETS:
        kind, expect, path = KIND_FEATURE_SET, name, Path(model or model_path(name, perception))
    elif name in CONTROLS:
        kind, expect, path = KIND_CONTROL, CONTROLS[name], _control_path(name, model, perception)
    else:
        kind, expect = KIND_MODEL, None
        path = Path(model) if model is not None else MODELS_DIR / SHIPPED_MODELS[name]
    sha = file_sha256(path) if path.is_file() else None
    classifier = _classifier(str(path), expect, sha)
    if isinstance(classifier, GeometryClassifier):
        return Arm(name, kind, MODEL_KIND, str(path), sha)
    return Arm(name, kind, classifier.feature_set.name, str(path), sha)


def _control_path(name: str, model: str | Path | None, perception: str | None = None) -> Path:
    """The model file of a control arm: the given one, ``models/<preset>/<name>.npz`` where
    the camera preset has its own, or ``models/<name>.npz``.

    Raises:
        ModelFileError: No file given and none shipped (the message says how to make it).
    """
    if model is not None:
        return Path(model)
    path = shipped_path(name, perception)
    if not path.is_file():
        raise ModelFileError(
            f"no model for control arm {name!r} at {path}; make it with `{CONTROL_COMMAND}`"
        )
    return path


def resolve_arms(
    names: list[str] | tuple[str, ...],
    models: Mapping[str, str] | None = None,
    *,
    image_size: tuple[int, int] = PROBE_SIZE,
    perception: str | None = None,
) -> list[Arm]:
    """:func:`resolve_arm` of each name, with its model file from ``models`` if given.

    Raises:
        UnknownNameError: ``models`` names an arm that is not in ``names``; as resolve_arm.
    """
    models = dict(models or {})
    stray = sorted(set(models) - set(names))
    if stray:
        raise UnknownNameError("arm with a model file", stray[0], names)
    return [
        resolve_arm(name, models.get(name), image_size=image_size, perception=perception)
        for name in names
    ]


def models_in_dir(names: list[str] | tuple[str, ...], folder: str | Path) -> dict[str, str]:
    """The model file ``folder/<arm>.npz`` of every classifier arm among ``names``: each
    feature set, control and shipped model (``geometry``), and any other name (no baseline
    or predictor) whose file is there.

    Raises:
        ModelFileError: ``folder`` lacks the file of a feature set, control or shipped model.
    """
    folder = Path(folder)
    models = {}
    for name in names:
        path = folder / f"{name}.npz"
        if name in FEATURE_SETS or name in CONTROLS or name in SHIPPED_MODELS:
            if not path.is_file():
                raise ModelFileError(f"--models {folder}: no {path.name} for arm {name!r}")
            models[name] = str(path)
        elif name not in BASELINES and not is_predictor_spec(name) and path.is_file():
            models[name] = str(path)
    return models


@functools.cache
def _probed(spec: str, width: int, height: int) -> None:
    """Probes a predictor once per process and image size (:func:`probe`)."""
    probe(PredictorSource(spec, load_predictor(spec)), width, height)


@functools.cache
def _classifier(
    path: str, expect: str | None, sha256: str | None
) -> GraspClassifier | GeometryClassifier:
    """A model file's classifier, loaded once per process and content (``sha256``): a
    feature set's, or a stereo-geometry model (which no feature set's arm may take)."""
    return load_classifier(path, expect)


def _shown_path(path: str | None) -> str | None:
    """A path inside the repository relative to its root (a shipped model: ``models/x.npz``),
    so that ``experiment.json`` names no machine's folders; others as they are."""
    if path is None:
        return None
    try:
        return str(Path(path).resolve().relative_to(REPO_ROOT))
    except ValueError:
        return path


def file_sha256(path: str | Path) -> str:
    """SHA-256 (hex) of a file's bytes.

    Raises:
        ModelFileError: The file cannot be read.
    """
    try:
        return hashlib.sha256(Path(path).read_bytes()).hexdigest()  # small files: one read
    except OSError as exc:
        raise ModelFileError(f"cannot read {path}: {exc.strerror or exc}") from None

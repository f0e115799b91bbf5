"""The grasp-point classifier: logistic regression on filter energies (paper eq. 1).

``P(z = 1 | x) = 1 / (1 + exp(-(x·theta + bias)))`` for the feature vector x of a pixel.
Training (maximum likelihood with scikit-learn) lives in ``fitting``; the probability map of
an image comes from the dense map (``dense.dense_logit_map``, compiled or plain OpenCV
engine), never from materialized vectors.

Model file: one ``.npz`` (numpy's zip of arrays, read with ``allow_pickle=False``) holding
``format_version``, ``filter_bank_version``, ``feature_set``, ``dim``, ``energy``,
``theta`` (dim,), ``bias``, ``fingerprint`` (of the training data) and two JSON strings,
``metrics`` and ``metadata``.
"""

from __future__ import annotations

import json
import math
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from grasp_sim.exceptions import ModelFileError, UnknownNameError
from grasp_sim.paths import MODELS_DIR
from grasp_sim.vision.dense import DEFAULT_ENGINE, dense_logit_map
from grasp_sim.vision.features import FEATURE_SETS, FeatureSet, get_feature_set
from grasp_sim.vision.filters import DEFAULT_ENERGY, FILTER_BANK_VERSION, Energy, get_energy

MODEL_FORMAT_VERSION = 1
MAX_ABS_WEIGHT = 1e20
"""Largest weight or bias magnitude accepted. The dense map sums dim products of weights and
features in float32 (largest 3.4e38): the filter energies of a [0, 1] image stay below 1, so
no sum of 500 can overflow; fitted weights lie far below the bound (the shipped models' below
1e5)."""
GEOMETRY_MODEL_KIND = "stereo_geometry"
"""``model_kind`` of a stereo-geometry model file (:mod:`grasp_sim.vision.geometry`), which
this loader refuses: a feature set's file has no ``model_kind``."""
MAX_MODEL_ARRAY_BYTES = 16 * 2**20
"""Largest array a model file may hold [B] (theta of ``full`` is 4 KB; metadata a few KB)."""
_KEYS = (
    "format_version",
    "filter_bank_version",
    "feature_set",
    "dim",
    "energy",
    "theta",
    "bias",
    "fingerprint",
    "metrics",
    "metadata",
)


@dataclass(frozen=True, eq=False)
class GraspClassifier:
    """A trained grasp-point classifier for one feature set.

    Attributes:
        feature_set: The feature set its weights are laid out for.
        theta: Weights on raw (unstandardised) features, shape (dim,), float64.
        bias: Intercept.
        energy: Energy the features were computed with.
        fingerprint: Hex digest of the training data ("" if unknown).
        metrics: Training metrics (accuracy, log-loss, sizes, fit time).
        metadata: Free-form provenance (dataset seed, size, ...), JSON-serialisable; its
            ``pick_threshold`` (written by ``train`` for maps of grasp outcomes) is the
            model's own good-point threshold, see :attr:`pick_threshold`.
    """

    feature_set: FeatureSet
    theta: np.ndarray = field(repr=False)
    bias: float
    energy: Energy = DEFAULT_ENERGY
    fingerprint: str = ""
    metrics: dict[str, Any] = field(default_factory=dict)
    metadata: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        theta, bias = check_weights(self.theta, self.bias, self.feature_set, "classifier")
        theta.setflags(write=False)
        object.__setattr__(self, "theta", theta)
        object.__setattr__(self, "bias", bias)
        object.__setattr__(self, "energy", get_energy(self.energy))

    @property
    def pick_threshold(self) -> float | None:
        """The model's own good-point threshold, or None (the episode's ``threshold``).

        A map trained on the hand-drawn regions is thresholded at the paper's 0.98; one
        trained on simulated outcomes is P(the grasp holds), calibrated to how often grasps
        hold (a third to a half of the candidates), which rarely reaches 0.98: its
        operating point is "more likely to hold than not" (see ``training``).
        """
        value = self.metadata.get("pick_threshold")
        return None if value is None else float(value)

    def logit_map(self, image: np.ndarray, *, engine: str = DEFAULT_ENGINE) -> np.ndarray:
        """Logit x·theta + bias of every pixel, shape (H, W), float32 (the dense map).

        Args:
            image: RGB image, shape (H, W, 3), uint8 (see check_image).
            engine: Engine of the dense map, ``compiled`` or ``opencv``.
        """
        return dense_logit_map(
            image, self.feature_set, self.theta, self.bias, energy=self.energy, engine=engine
        )

    def probability_map(self, image: np.ndarray, *, engine: str = DEFAULT_ENGINE) -> np.ndarray:
        """P(good grasping point) of every pixel, shape (H, W), float32, in [0, 1].

        Args:
            image: RGB image, shape (H, W, 3), uint8 (see check_image).
            engine: Engine of the dense map, ``compiled`` or ``opencv``.
        """
        logit = self.logit_map(image, engine=engine)
        # 1 / (1 + exp(-z)) without overflow warnings for very negative z.
        np.clip(logit, -80.0, 80.0, out=logit)
        np.negative(logit, out=logit)
        np.exp(logit, out=logit)
        logit += 1.0
        return np.reciprocal(logit, out=logit)

    classify = probability_map

    def save(self, path: str | Path) -> Path:
        """Writes the model file (``.npz``) and returns its path."""
        arrays = {
            "format_version": np.int64(MODEL_FORMAT_VERSION),
            "filter_bank_version": np.int64(FILTER_BANK_VERSION),
            "feature_set": np.str_(self.feature_set.name),
            "dim": np.int64(self.feature_set.dim),
            "energy": np.str_(self.energy.value),
            "theta": self.theta,
            "bias": np.float64(self.bias),
            "fingerprint": np.str_(self.fingerprint),
            "metrics": np.str_(metadata_json(self.metrics)),
            "metadata": np.str_(metadata_json(self.metadata)),
        }
        return write_model_arrays(path, arrays)

    @classmethod
    def load(cls, path: str | Path, *, expect: str | FeatureSet | None = None) -> GraspClassifier:
        """Reads and validates a model file.

        Args:
            path: The ``.npz`` file.
            expect: Feature set the model must be for, or None for any.

        Raises:
            ModelFileError: Missing, truncated, corrupt or oversized file, unknown version,
                unknown or unexpected feature set, wrong dimension, weights that are not
                real, not finite or too large for the float32 map.
        """
        path = Path(path)
        if not path.is_file():
            raise ModelFileError(f"no model file at {path}")
        if is_geometry_model(path):
            raise ModelFileError(
                f"model file {path} is a {GEOMETRY_MODEL_KIND} model (it maps a stereo pair: give"
                " it to an experiment or episode arm), not a feature set's"
            )
        raw = read_model_arrays(path)
        try:
            version = int(raw["format_version"])
            bank = int(raw["filter_bank_version"])
            name, energy = str(raw["feature_set"]), str(raw["energy"])
            dim = int(raw["dim"])
            metrics, metadata = json.loads(str(raw["metrics"])), json.loads(str(raw["metadata"]))
        except (TypeError, ValueError) as exc:
            raise ModelFileError(f"model file {path} has malformed fields ({exc})") from None
        if version != MODEL_FORMAT_VERSION:
            raise ModelFileError(
                f"model file {path} has format version {version}; this grasp_sim reads "
                f"{MODEL_FORMAT_VERSION}"
            )
        if bank != FILTER_BANK_VERSION:
            raise ModelFileError(
                f"model file {path} was trained with filter bank version {bank}; this grasp_sim "
                f"has version {FILTER_BANK_VERSION}: retrain it (grasp-sim train)"
            )
        if name not in FEATURE_SETS:
            raise ModelFileError(f"model file {path} is for unknown feature set {name!r}")
        fs = FEATURE_SETS[name]
        wanted = None if expect is None else get_feature_set(expect).name
        if wanted is not None and wanted != name:
            raise ModelFileError(f"model file {path} is for feature set {name!r}, not {wanted!r}")
        if dim != fs.dim:
            raise ModelFileError(
                f"model file {path}: feature set {name!r} has dim {fs.dim}, the file says {dim}"
            )
        theta, bias = check_weights(raw["theta"], raw["bias"], fs, f"model file {path}")
        if energy not in {e.value for e in Energy}:
            raise ModelFileError(f"model file {path} names unknown energy {energy!r}")
        if not isinstance(metrics, dict) or not isinstance(metadata, dict):
            raise ModelFileError(f"model file {path}: metrics and metadata must be JSON objects")
        check_pick_threshold(metadata.get("pick_threshold"), f"model file {path}")
        return cls(fs, theta, bias, Energy(energy), str(raw["fingerprint"]), metrics, metadata)


def check_weights(
    theta: object, bias: object, fs: FeatureSet, where: str
) -> tuple[np.ndarray, float]:
    """Validates a classifier's weights and returns them as float64 (dim,) and a float.

    Args:
        theta: Weights, a real 1-D array of length ``fs.dim``.
        bias: Intercept, one real number.
        fs: The feature set the weights are for.
        where: What the message names (``model file models/hyp12.npz``).

    Raises:
        ModelFileError: Not real numbers (complex, strings), not 1-D, the wrong length, not
            finite, or larger in magnitude than MAX_ABS_WEIGHT.
    """
    theta, bias = np.asarray(theta), np.asarray(bias)
    for key, value in (("theta", theta), ("bias", bias)):
        if value.dtype.kind not in "fiu":
            raise ModelFileError(f"{where}: {key} must hold real numbers, got dtype {value.dtype}")
    if theta.ndim != 1:
        raise ModelFileError(f"{where}: theta must be 1-D, got shape {theta.shape}")
    if bias.ndim != 0:
        raise ModelFileError(f"{where}: bias must be one number, got shape {bias.shape}")
    if theta.size != fs.dim:
        raise ModelFileError(
            f"{where}: feature set {fs.name!r} has dim {fs.dim}, theta holds {theta.size} weights"
        )
    theta, bias = theta.astype(np.float64), float(bias)
    if not (np.isfinite(theta).all() and np.isfinite(bias)):
        raise ModelFileError(f"{where} holds non-finite weights")
    peak = max(float(np.abs(theta).max(initial=0.0)), abs(bias))
    if peak > MAX_ABS_WEIGHT:
        raise ModelFileError(
            f"{where}: a weight of magnitude {peak:.3g} overflows the float32 dense map "
            f"(at most {MAX_ABS_WEIGHT:g})"
        )
    return theta, bias


def is_geometry_model(path: str | Path) -> bool:
    """Whether a file is a stereo-geometry model file (a zip holding ``model_kind.npy``)."""
    try:
        with zipfile.ZipFile(Path(path)) as archive:
            return "model_kind.npy" in archive.namelist()
    except (OSError, zipfile.BadZipFile):
        return False


def write_model_arrays(path: str | Path, arrays: dict[str, np.ndarray]) -> Path:
    """Writes a model file (``np.savez`` of ``arrays``, its folder made) and returns its path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("wb") as handle:
        np.savez(handle, **arrays)
    return path


def check_pick_threshold(value: object, where: str) -> None:
    """Checks a model file's ``pick_threshold`` (None, or a number in (0, 1)).

    Raises:
        ModelFileError: Anything else (the message names ``where``).
    """
    if value is not None and not (isinstance(value, (int, float)) and 0.0 < float(value) < 1.0):
        raise ModelFileError(f"{where}: pick_threshold must be a number in (0, 1), got {value!r}")


def read_model_arrays(path: Path, keys: tuple[str, ...] = _KEYS) -> dict[str, np.ndarray]:
    """The arrays ``keys`` of a model file, each checked from its header before it is read.

    Raises:
        ModelFileError: Not a zip archive (a ``.npy`` renamed, a truncated file), a key
            missing, an array larger than MAX_MODEL_ARRAY_BYTES, or corrupt data.
    """
    if not zipfile.is_zipfile(path):
        with path.open("rb") as fh:
            npy = fh.read(6) == b"\x93NUMPY"
        kind = "a .npy array" if npy else "truncated or not numpy's zip of arrays"
        raise ModelFileError(f"model file {path} is not a whole .npz archive ({kind})")
    try:
        with zipfile.ZipFile(path) as archive:
            names = set(archive.namelist())
            missing = [k for k in keys if f"{k}.npy" not in names]
            if missing:
                raise ModelFileError(f"model file {path} lacks {', '.join(missing)}")
            return {k: _read_member(archive, f"{k}.npy", path) for k in keys}
    except ModelFileError:
        raise
    except Exception as exc:  # zipfile, zlib and numpy's header parser raise many kinds
        reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise ModelFileError(f"model file {path} is truncated or corrupt ({reason})") from None


def _read_member(archive: zipfile.ZipFile, member: str, path: Path) -> np.ndarray:
    """One array of the archive; its size is read from the .npy header before any data."""
    from numpy.lib import format as npy

    with archive.open(member) as fh:
        version = npy.read_magic(fh)
        if version not in ((1, 0), (2, 0)):
            raise ValueError(f"{member} has unsupported .npy version {version}")
        read_header = npy.read_array_header_1_0 if version == (1, 0) else npy.read_array_header_2_0
        shape, _, dtype = read_header(fh)
        size = math.prod(shape) * dtype.itemsize
        if size > MAX_MODEL_ARRAY_BYTES:
            raise ModelFileError(
                f"model file {path}: {member} claims {size:,} bytes (shape {shape}); a model "
                f"array holds at most {MAX_MODEL_ARRAY_BYTES:,}"
            )
        fh.seek(0)
        return npy.read_array(fh, allow_pickle=False)


def metadata_json(value: dict[str, Any]) -> str:
    """JSON of a model file's metrics or metadata dict (keys sorted); numpy scalars and
    arrays become plain numbers and lists, paths strings."""

    def plain(obj: Any) -> Any:
        if isinstance(obj, np.generic | np.ndarray):
            return obj.tolist()
        if isinstance(obj, Path):
            return str(obj)
        raise TypeError(f"metadata value {obj!r} is not JSON-serialisable")

    return json.dumps(value, sort_keys=True, default=plain)


def model_path(features: str, perception: str | None = None) -> Path:
    """Where the shipped model of a feature set lives: ``MODELS_DIR/<name>.npz``.

    Args:
        features: Feature set name.
        perception: The camera model preset the model will see (overrides allowed). When
            ``MODELS_DIR/<preset>/<name>.npz`` exists (``models/ideal/``: trained on that
            preset's images), that file; None or no such file: ``MODELS_DIR/<name>.npz``.
    """
    return shipped_path(get_feature_set(features).name, perception)


def shipped_path(name: str, perception: str | None = None) -> Path:
    """A shipped model file by its name (a feature set's or a control's, such as
    ``objectness``): ``MODELS_DIR/<preset>/<name>.npz`` where the camera preset has its own
    (overrides allowed), else ``MODELS_DIR/<name>.npz``.
    """
    if perception:
        own = MODELS_DIR / str(perception).split(",")[0] / f"{name}.npz"
        if own.is_file():
            return own
    return MODELS_DIR / f"{name}.npz"


def load_model(
    name_or_path: str | Path, *, expect: str | None = None, perception: str | None = None
) -> GraspClassifier:
    """Loads a model by feature-set name (from MODELS_DIR, see :func:`model_path`) or by path.

    Raises:
        ModelFileError: As GraspClassifier.load; a missing shipped model says how to make it.
    """
    if isinstance(name_or_path, str) and name_or_path in FEATURE_SETS:
        path = model_path(name_or_path, perception)
        if not path.is_file():
            raise ModelFileError(
                f"no trained model for feature set {name_or_path!r} at {path}; make one with "
                f"`grasp-sim train --data DIR --features {name_or_path}`"
            )
        return GraspClassifier.load(path, expect=expect or name_or_path)
    path = Path(name_or_path)
    if not path.suffix and not path.exists():
        raise UnknownNameError("feature set or model file", str(name_or_path), FEATURE_SETS)
    return GraspClassifier.load(path, expect=expect)

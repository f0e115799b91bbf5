"""The grasp-point classifier: logistic regression on filter energies (paper eq. 1).

``P(z = 1 | x) = 1 / (1 + exp(-(x·theta + bias)))`` for the feature vector x of a pixel.
Training is maximum likelihood with scikit-learn; the probability map of an image comes from
the dense path (features.dense_logit_map), never from materialized vectors.

Model file: one ``.npz`` (numpy's zip of arrays, read with ``allow_pickle=False``) holding
``format_version``, ``filter_bank_version``, ``feature_set``, ``dim``, ``energy``,
``theta`` (dim,), ``bias``, ``fingerprint`` (of the training data) and two JSON strings,
``metrics`` and ``metadata``.
"""

from __future__ import annotations

import hashlib
import json
import time
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from grasp_sim.exceptions import ModelFileError, UnknownNameError
from grasp_sim.paths import MODELS_DIR
from grasp_sim.vision.dense import dense_logit_map
from grasp_sim.vision.features import FEATURE_SETS, FeatureSet, get_feature_set
from grasp_sim.vision.filters import DEFAULT_ENERGY, FILTER_BANK_VERSION, Energy, get_energy

MODEL_FORMAT_VERSION = 1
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

# sklearn minimises C * sum(log-loss) + |w|^2 / 2. With C = 1 / (RIDGE * n) that is the mean
# log-loss plus RIDGE / 2 |w|^2 on whitened features: a ridge far below the likelihood's
# curvature (so the fit is maximum likelihood in effect) that keeps separable data finite.
RIDGE = 1e-5
# Principal directions whose variance is below this fraction of the largest are dropped
# before fitting: they are exact linear combinations up to float32 rounding (the 500
# features are strongly correlated, paper Fig. 1) and would only amplify noise.
_EIG_FLOOR = 1e-6
_MAX_ITER = 1000
_CHUNK_ROWS = 65_536  # rows standardised at once while whitening (bounds memory)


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
        metadata: Free-form provenance (dataset seed, size, ...), JSON-serialisable.
    """

    feature_set: FeatureSet
    theta: np.ndarray = field(repr=False)
    bias: float
    energy: Energy = DEFAULT_ENERGY
    fingerprint: str = ""
    metrics: dict[str, Any] = field(default_factory=dict)
    metadata: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        theta = np.asarray(self.theta, dtype=np.float64).reshape(-1)
        if theta.shape != (self.feature_set.dim,):
            raise ModelFileError(
                f"weights of length {theta.size} do not fit feature set "
                f"{self.feature_set.name!r} (dim {self.feature_set.dim})"
            )
        if not (np.isfinite(theta).all() and np.isfinite(self.bias)):
            raise ModelFileError("classifier weights are not finite")
        theta.setflags(write=False)
        object.__setattr__(self, "theta", theta)
        object.__setattr__(self, "bias", float(self.bias))
        object.__setattr__(self, "energy", get_energy(self.energy))

    def logit_map(self, image: np.ndarray) -> np.ndarray:
        """Logit x·theta + bias of every pixel, shape (H, W), float32 (dense path)."""
        return dense_logit_map(image, self.feature_set, self.theta, self.bias, energy=self.energy)

    def probability_map(self, image: np.ndarray) -> np.ndarray:
        """P(good grasping point) of every pixel, shape (H, W), float32, in [0, 1]."""
        logit = self.logit_map(image)
        # 1 / (1 + exp(-z)) without overflow warnings for very negative z.
        np.clip(logit, -80.0, 80.0, out=logit)
        np.negative(logit, out=logit)
        np.exp(logit, out=logit)
        logit += 1.0
        return np.reciprocal(logit, out=logit)

    classify = probability_map

    def save(self, path: str | Path) -> Path:
        """Writes the model file (``.npz``) and returns its path."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        arrays = {
            "format_version": np.int64(MODEL_FORMAT_VERSION),
            "filter_bank_version": np.int64(FILTER_BANK_VERSION),
            "feature_set": np.str_(self.feature_set.name),
            "dim": np.int64(self.feature_set.dim),
            "energy": np.str_(self.energy.value),
            "theta": self.theta,
            "bias": np.float64(self.bias),
            "fingerprint": np.str_(self.fingerprint),
            "metrics": np.str_(json.dumps(self.metrics, sort_keys=True)),
            "metadata": np.str_(json.dumps(self.metadata, sort_keys=True)),
        }
        with path.open("wb") as handle:
            np.savez(handle, **arrays)
        return path

    @classmethod
    def load(cls, path: str | Path, *, expect: str | FeatureSet | None = None) -> GraspClassifier:
        """Reads and validates a model file.

        Args:
            path: The ``.npz`` file.
            expect: Feature set the model must be for, or None for any.

        Raises:
            ModelFileError: Missing, truncated or corrupt file, unknown version, unknown or
                unexpected feature set, wrong dimension, non-finite weights.
        """
        path = Path(path)
        if not path.is_file():
            raise ModelFileError(f"no model file at {path}")
        try:
            with np.load(path, allow_pickle=False) as npz:
                missing = [k for k in _KEYS if k not in npz.files]
                if missing:
                    raise ModelFileError(f"model file {path} lacks {', '.join(missing)}")
                raw = {k: npz[k] for k in _KEYS}
        except ModelFileError:
            raise
        except (OSError, ValueError, EOFError, zipfile.BadZipFile, KeyError) as exc:
            raise ModelFileError(f"model file {path} is truncated or corrupt ({exc})") from None
        try:
            version = int(raw["format_version"])
            bank = int(raw["filter_bank_version"])
            name, energy = str(raw["feature_set"]), str(raw["energy"])
            dim, bias = int(raw["dim"]), float(raw["bias"])
            metrics, metadata = json.loads(str(raw["metrics"])), json.loads(str(raw["metadata"]))
            theta = np.asarray(raw["theta"], dtype=np.float64)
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
        if dim != fs.dim or theta.shape != (fs.dim,):
            raise ModelFileError(
                f"model file {path}: feature set {name!r} has dim {fs.dim}, the file holds "
                f"{theta.size} weights"
            )
        if not (np.isfinite(theta).all() and np.isfinite(bias)):
            raise ModelFileError(f"model file {path} holds non-finite weights")
        if energy not in {e.value for e in Energy}:
            raise ModelFileError(f"model file {path} names unknown energy {energy!r}")
        if not isinstance(metrics, dict) or not isinstance(metadata, dict):
            raise ModelFileError(f"model file {path}: metrics and metadata must be JSON objects")
        return cls(fs, theta, bias, Energy(energy), str(raw["fingerprint"]), metrics, metadata)


def model_path(features: str) -> Path:
    """Where the shipped model of a feature set lives: ``MODELS_DIR/<name>.npz``."""
    return MODELS_DIR / f"{get_feature_set(features).name}.npz"


def load_model(name_or_path: str | Path, *, expect: str | None = None) -> GraspClassifier:
    """Loads a model by feature-set name (from MODELS_DIR) or by file path.

    Raises:
        ModelFileError: As GraspClassifier.load; a missing shipped model says how to make it.
    """
    if isinstance(name_or_path, str) and name_or_path in FEATURE_SETS:
        path = model_path(name_or_path)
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


def sample_pixels(
    mask: np.ndarray, n: int, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray]:
    """Draws a class-balanced sample of pixels from a label mask.

    Half the pixels (rounded down) come from the good-grasp pixels, the rest from the others,
    without replacement while a class has enough pixels, with replacement beyond. A mask with
    one class only yields n pixels of that class.

    Args:
        mask: Good grasping points, shape (H, W), bool.
        n: Number of pixels.
        rng: Random generator.

    Returns:
        pixels (n, 2) int of (v, u), labels (n,) int8 in {0, 1}; positives first.
    """
    mask = np.asarray(mask, dtype=bool)
    if mask.ndim != 2:
        raise ValueError(f"mask must be (H, W), got shape {mask.shape}")
    flat = mask.ravel()
    positives, negatives = np.flatnonzero(flat), np.flatnonzero(~flat)
    n_pos = n // 2 if len(negatives) else n
    n_pos = 0 if not len(positives) else n_pos
    chosen = []
    for pool, count in ((positives, n_pos), (negatives, n - n_pos)):
        if count:
            chosen.append(rng.choice(pool, size=count, replace=count > len(pool)))
    index = np.concatenate(chosen) if chosen else np.empty(0, dtype=np.intp)
    labels = np.concatenate([np.ones(n_pos, np.int8), np.zeros(n - n_pos, np.int8)])
    pixels = np.stack(np.unravel_index(index, mask.shape), axis=1).astype(np.int64)
    return pixels, labels


def fingerprint(x: np.ndarray, y: np.ndarray) -> str:
    """Short hex digest of a training sample (features and labels)."""
    digest = hashlib.blake2b(digest_size=12)
    for array in (np.ascontiguousarray(x), np.ascontiguousarray(y)):
        digest.update(str((array.shape, array.dtype.str)).encode())
        digest.update(memoryview(array).cast("B"))
    return digest.hexdigest()


def _whitening(x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mean (D,), scale (D,) and whitening matrix (D, K) of the rows of ``x``.

    ``z = ((x - mean) / scale) @ white`` has zero mean and identity covariance; directions
    with relative variance below _EIG_FLOOR are left out (K <= D).
    """
    mean = x.mean(axis=0, dtype=np.float64)
    scale = x.std(axis=0, dtype=np.float64)
    scale[scale < 1e-12] = 1.0  # a constant feature carries nothing; leave it unscaled
    mean32, scale32 = mean.astype(np.float32), scale.astype(np.float32)
    cov = np.zeros((x.shape[1], x.shape[1]))
    for start in range(0, len(x), _CHUNK_ROWS):
        z = (x[start : start + _CHUNK_ROWS] - mean32) / scale32
        cov += (z.T @ z).astype(np.float64)
    eigval, eigvec = np.linalg.eigh(cov / len(x))
    keep = eigval > _EIG_FLOOR * eigval.max()
    return mean, scale, eigvec[:, keep] / np.sqrt(eigval[keep])


def fit(
    x: np.ndarray,
    y: np.ndarray,
    fs: FeatureSet | str,
    *,
    rng: np.random.Generator,
    energy: Energy | str = DEFAULT_ENERGY,
    balanced: bool = True,
    metadata: dict[str, Any] | None = None,
    data_fingerprint: str | None = None,
) -> GraspClassifier:
    """Fits theta and bias by maximum likelihood (logistic regression, eq. 1).

    The solver (scikit-learn's L-BFGS) sees standardised, PCA-whitened features, which makes
    the strongly correlated filter energies well conditioned; the transform is folded back
    into theta and bias, so inference reads raw features. The only penalty is a vanishing
    ridge (RIDGE = 1e-5 times the mean log-loss's scale) that keeps separable data finite.

    Args:
        x: Features, shape (N, fs.dim), float32 or float64.
        y: Labels, shape (N,), in {0, 1}.
        fs: Feature set the columns follow.
        rng: Random generator (seeds the solver).
        energy: Energy the features were computed with (recorded in the model).
        balanced: Weight the classes inversely to their frequency.
        metadata: Provenance to store (dataset seed, size, ...), JSON-serialisable.
        data_fingerprint: Digest of the training data; by default one of (x, y).

    Returns:
        The classifier; its metrics hold n, positives, accuracy, log_loss (on the training
        sample), iterations, fit_s, balanced and ridge.
    """
    import warnings

    from sklearn.exceptions import ConvergenceWarning
    from sklearn.linear_model import LogisticRegression

    fs = get_feature_set(fs)
    x = np.asarray(x)
    y = np.asarray(y).reshape(-1)
    if x.ndim != 2 or x.shape[1] != fs.dim:
        raise ValueError(f"x must be (N, {fs.dim}) for feature set {fs.name!r}, got {x.shape}")
    if len(y) != len(x):
        raise ValueError(f"{len(x)} feature rows but {len(y)} labels")
    classes = np.unique(y)
    if not np.array_equal(classes, [0, 1]):
        raise ValueError(f"labels must contain both 0 and 1, got {classes.tolist()}")
    start = time.perf_counter()
    x = x.astype(np.float32, copy=False)
    mean, scale, white = _whitening(x)
    # One projection of raw rows: ((x - mean) / scale) @ white == x @ proj - offset.
    proj = (white / scale[:, None]).astype(np.float32)
    z = x @ proj
    z -= (mean @ (white / scale[:, None])).astype(np.float32)
    model = LogisticRegression(
        C=1.0 / (RIDGE * len(y)),
        class_weight="balanced" if balanced else None,
        solver="lbfgs",
        max_iter=_MAX_ITER,
        random_state=int(rng.integers(2**31 - 1)),
    )
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", ConvergenceWarning)
        model.fit(z, y)
    converged = not any(issubclass(w.category, ConvergenceWarning) for w in caught)
    fit_s = time.perf_counter() - start
    w = model.coef_.ravel().astype(np.float64)
    theta = (white @ w) / scale
    bias = float(model.intercept_[0] - np.dot(theta, mean))
    logit = z @ w.astype(np.float32) + np.float32(model.intercept_[0])
    del z
    prob = 1.0 / (1.0 + np.exp(-np.clip(logit, -80, 80)))
    eps = 1e-12
    metrics = {
        "n": int(len(y)),
        "positives": int(y.sum()),
        "accuracy": float(np.mean((prob >= 0.5) == (y == 1))),
        "log_loss": float(-np.mean(y * np.log(prob + eps) + (1 - y) * np.log(1 - prob + eps))),
        "iterations": int(np.max(model.n_iter_)),
        "converged": converged,
        "components": int(white.shape[1]),
        "fit_s": round(fit_s, 3),
        "balanced": balanced,
        "ridge": RIDGE,
    }
    return GraspClassifier(
        feature_set=fs,
        theta=theta,
        bias=bias,
        energy=get_energy(energy),
        fingerprint=data_fingerprint if data_fingerprint is not None else fingerprint(x, y),
        metrics=metrics,
        metadata=dict(metadata or {}),
    )


def top_k(prob: np.ndarray, k: int) -> list[tuple[int, int, float]]:
    """The k most probable pixels, best first (ties: lower row, then lower column).

    Args:
        prob: Probability map, shape (H, W).
        k: How many (at most H * W are returned).

    Returns:
        List of (u, v, p): column, row, probability.
    """
    prob = np.asarray(prob)
    flat = prob.ravel()
    k = max(0, min(int(k), flat.size))
    if k == 0:
        return []
    # The k-th largest value; ties at it go to the lowest raster indices, so the result
    # depends on the map alone.
    kth = np.partition(flat, flat.size - k)[flat.size - k]
    above = np.flatnonzero(flat > kth)
    tied = np.flatnonzero(flat == kth)[: k - len(above)]
    chosen = np.concatenate([above, tied])
    chosen = chosen[np.lexsort((chosen, -flat[chosen]))]
    rows, cols = np.unravel_index(chosen, prob.shape)
    return [(int(u), int(v), float(flat[i])) for u, v, i in zip(cols, rows, chosen, strict=True)]


def good_points(prob: np.ndarray, threshold: float) -> np.ndarray:
    """Pixels whose probability reaches ``threshold``, shape (N, 2) int of (v, u), raster order."""
    return np.argwhere(np.asarray(prob) >= threshold).astype(np.int64)

"""Maximum-likelihood training of the grasp-point classifier (paper eq. 1).

``theta* = argmax_theta prod_i P(z_i | x_i; theta)`` with scikit-learn's logistic regression
on class-balanced pixels sampled from labelled images.
"""

from __future__ import annotations

import hashlib
import time
import warnings
from typing import Any

import numpy as np

from grasp_sim.vision.classifier import GraspClassifier
from grasp_sim.vision.features import FeatureSet, get_feature_set
from grasp_sim.vision.filters import DEFAULT_ENERGY, Energy, get_energy

# sklearn minimises C * sum(log-loss) + |w|^2 / 2. With C = 1 / (RIDGE * n) that is the mean
# log-loss plus RIDGE / 2 |w|^2 on whitened features: a ridge far below the likelihood's
# curvature (so the fit is maximum likelihood in effect) that keeps separable data finite.
RIDGE = 1e-5
# Principal directions whose variance is below this fraction of the largest are dropped
# before fitting: they are exact linear combinations up to float32 rounding (the 500
# features are strongly correlated, paper Fig. 1) and would only amplify noise.
_EIG_FLOOR = 1e-6
_MAX_ITER = 1000
_COV_ROWS = 131_072  # rows the whitening covariance is estimated on
_CHUNK_ROWS = 65_536  # rows centred at once before the projection (bounds memory)
_FINGERPRINT_ROWS = 65_536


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
    """Short hex digest of a training sample: its shape, all labels and a row subsample.

    Hashing every row of a million-pixel sample would cost about as much as the fit; an
    evenly spaced subsample of at most _FINGERPRINT_ROWS rows identifies it just as well.
    """
    step = max(1, len(x) // _FINGERPRINT_ROWS)
    digest = hashlib.blake2b(digest_size=12)
    for array in (np.ascontiguousarray(x[::step]), np.ascontiguousarray(y)):
        digest.update(str((len(x), array.shape, array.dtype.str)).encode())
        digest.update(memoryview(array).cast("B"))
    return digest.hexdigest()


def _whitening(x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mean (D,), scale (D,) and whitening matrix (D, K) of the rows of ``x``.

    ``z = ((x - mean) / scale) @ white`` has zero mean and about identity covariance;
    directions with relative variance below _EIG_FLOOR are left out (K <= D). The mean uses
    every row; the covariance an evenly spaced subsample of at most _COV_ROWS rows, since it
    only preconditions the solver (any invertible transform has the same optimum).
    """
    mean = x.mean(axis=0, dtype=np.float64)
    sample = x[:: max(1, len(x) // _COV_ROWS)]
    centred = sample - mean  # float64: the eigenvalues decide which directions are kept
    cov = (centred.T @ centred) / len(sample)
    scale = np.sqrt(np.diag(cov))
    scale[scale < 1e-12 * max(1.0, scale.max())] = 1.0  # a constant feature carries nothing
    eigval, eigvec = np.linalg.eigh(cov / np.outer(scale, scale))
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
    started = time.perf_counter()
    x = x.astype(np.float32, copy=False)
    mean, scale, white = _whitening(x)
    # Centre before projecting: the raw energies have large means that would otherwise
    # cancel in float32. Chunks bound the temporary copy.
    proj = (white / scale[:, None]).astype(np.float32)
    mean32 = mean.astype(np.float32)
    z = np.empty((len(x), proj.shape[1]), dtype=np.float32)
    for row in range(0, len(x), _CHUNK_ROWS):
        np.matmul(x[row : row + _CHUNK_ROWS] - mean32, proj, out=z[row : row + _CHUNK_ROWS])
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
    fit_s = time.perf_counter() - started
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

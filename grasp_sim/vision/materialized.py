"""Materialized features: the vectors of chosen pixels (training data and the reference path).

Each pixel's vector is read from energy maps computed once for the image (``energies``), in
the documented order (``features``); ``materialized_logit_map`` builds every pixel's vector
and takes the dot product, the slow reference the dense map is checked and timed against.
"""

from __future__ import annotations

import numpy as np

from grasp_sim.vision.energies import channels8, energy_maps
from grasp_sim.vision.features import FeatureSet, get_feature_set, prepare_image
from grasp_sim.vision.filters import DEFAULT_ENERGY, Energy, get_energy


def _gather(
    maps: tuple[np.ndarray, dict[int, np.ndarray]], fs: FeatureSet, v: np.ndarray, u: np.ndarray
) -> np.ndarray:
    """Feature vectors of pixels (v, u) read from precomputed energy maps, (N, D) float32."""
    stack, scales = maps
    n_filters, n_window = len(fs.filters), fs.window**2 * len(fs.filters)
    out = np.empty((len(v), fs.dim), dtype=np.float32)
    offsets = fs.offsets()
    rows = v[:, None] + (fs.pad + offsets[:, 0])[None, :]
    cols = u[:, None] + (fs.pad + offsets[:, 1])[None, :]
    out[:, :n_window] = stack[rows, cols].reshape(len(v), n_window)
    for i, (level, small) in enumerate(scales.items()):
        start = n_window + i * n_filters
        out[:, start : start + n_filters] = small[v >> level, u >> level]
    return out


def materialize(
    image: np.ndarray,
    fs: FeatureSet | str,
    pixels: np.ndarray,
    *,
    energy: Energy | str = DEFAULT_ENERGY,
) -> np.ndarray:
    """Feature vectors of chosen pixels (training data and the reference path).

    Args:
        image: RGB image, shape (H, W, 3), uint8 (see check_image).
        fs: Feature set or its name.
        pixels: Pixel coordinates, rows of (v, u) = (row, column), shape (N, 2), int.
        energy: Energy of the filter responses.

    Returns:
        Features in the documented order, shape (N, fs.dim), float32.
    """
    fs, energy = get_feature_set(fs), get_energy(energy)
    image = prepare_image(image, fs)
    pixels = np.asarray(pixels)
    height, width = image.shape[:2]
    if pixels.ndim != 2 or pixels.shape[1] != 2 or pixels.dtype.kind not in "iu":
        raise ValueError(f"pixels must be an (N, 2) int array of (v, u), got {pixels.shape}")
    v, u = pixels[:, 0].astype(np.intp), pixels[:, 1].astype(np.intp)
    if len(pixels) and (v.min() < 0 or u.min() < 0 or v.max() >= height or u.max() >= width):
        raise ValueError(f"pixels outside the {width}x{height} image")
    return _gather(energy_maps(channels8(image, fs), fs, energy), fs, v, u)


def materialized_logit_map(
    image: np.ndarray,
    fs: FeatureSet | str,
    theta: np.ndarray,
    bias: float,
    *,
    energy: Energy | str = DEFAULT_ENERGY,
    rows_per_chunk: int = 16,
) -> np.ndarray:
    """Logit of every pixel by building every feature vector (the slow reference).

    Args:
        image: RGB image, shape (H, W, 3), uint8.
        fs: Feature set or its name.
        theta: Weights, shape (fs.dim,).
        bias: Intercept.
        energy: Energy of the filter responses.
        rows_per_chunk: Image rows whose vectors are held at once (bounds memory).

    Returns:
        x·theta + bias per pixel, shape (H, W), float32.
    """
    fs, energy = get_feature_set(fs), get_energy(energy)
    image = prepare_image(image, fs)
    height, width = image.shape[:2]
    maps = energy_maps(channels8(image, fs), fs, energy)
    theta = np.asarray(theta, dtype=np.float32)
    out = np.empty((height, width), dtype=np.float32)
    cols = np.arange(width)
    for start in range(0, height, rows_per_chunk):
        rows = np.arange(start, min(start + rows_per_chunk, height))
        v = np.repeat(rows, width)
        u = np.tile(cols, len(rows))
        x = _gather(maps, fs, v, u)
        out[rows] = (x @ theta + np.float32(bias)).reshape(len(rows), width)
    return out

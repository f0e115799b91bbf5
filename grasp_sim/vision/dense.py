"""Dense logits: the classifier's score of every pixel without building feature vectors.

x·theta is a sum over filters f and window offsets o of theta[o, f] E_f(p + o), so the logit
map is ``bias + sum_f corr(E_f, Theta_f)``: each energy map correlated (cv2.filter2D) with its
filter's window of weights. The scale features of ``saxena`` add ``sum_f theta[l, f] E^l_f``
computed at low resolution and read at (v >> l, u >> l).

Speed: the image is swept in strips of rows so that a strip's response, energy and
correlation buffers stay in cache; every buffer is reused; the energy is taken in place and
the correlations accumulate into the output. Numbers: ``grasp-sim bench classify``.
"""

from __future__ import annotations

import cv2
import numpy as np

from grasp_sim.vision.features import (
    FeatureSet,
    channels8,
    extended_planes,
    filter_energy,
    get_feature_set,
    prepare_image,
    scale_planes,
)
from grasp_sim.vision.filters import DEFAULT_ENERGY, Energy, get_energy

# Pixels per strip: its few float32 buffers then fit in a core's L2 cache (measured on
# 640x480: 120-row strips beat whole-image passes by about 25%).
_STRIP_PIXELS = 80_000


def window_kernels(fs: FeatureSet, theta: np.ndarray) -> np.ndarray:
    """The window weights of each filter, shape (F, window, window), float32.

    ``Theta_f[dv + r, du + r] = theta[offset_index * F + f]`` (the documented order).
    """
    n_filters, w = len(fs.filters), fs.window
    window = np.asarray(theta, dtype=np.float32)[: w * w * n_filters]
    return np.ascontiguousarray(window.reshape(w, w, n_filters).transpose(2, 0, 1))


def dense_logit_map(
    image: np.ndarray,
    fs: FeatureSet | str,
    theta: np.ndarray,
    bias: float,
    *,
    energy: Energy | str = DEFAULT_ENERGY,
) -> np.ndarray:
    """Logit ``x·theta + bias`` of every pixel, computed densely.

    Args:
        image: RGB image, shape (H, W, 3), uint8 (see check_image).
        fs: Feature set or its name.
        theta: Weights in the documented feature order, shape (fs.dim,).
        bias: Intercept.
        energy: Energy of the filter responses.

    Returns:
        Logits, shape (H, W), float32; equal to materialized_logit_map up to rounding.
    """
    fs, energy = get_feature_set(fs), get_energy(energy)
    image = prepare_image(image, fs)
    theta = np.asarray(theta, dtype=np.float32).reshape(-1)
    if theta.shape != (fs.dim,):
        raise ValueError(f"theta must have shape ({fs.dim},), got {theta.shape}")
    height, width = image.shape[:2]
    channels = channels8(image, fs)
    out = np.empty((height, width), dtype=np.float32)
    _window_logits(out, extended_planes(channels, fs.pad), fs, window_kernels(fs, theta), energy, bias)
    if fs.scales:
        _add_scale_logits(out, scale_planes(channels, fs), fs, theta, energy)
    return out


def _add_scale_logits(
    out: np.ndarray,
    planes_by_level: dict[int, dict[str, np.ndarray]],
    fs: FeatureSet,
    theta: np.ndarray,
    energy: Energy,
) -> None:
    """Adds ``sum_f theta[l, f] E^l_f(v >> l, u >> l)`` of every scale level into ``out``."""
    height, width = out.shape
    n_filters, pad = len(fs.filters), fs.filter_radius
    start = fs.window**2 * n_filters
    for i, (level, planes) in enumerate(planes_by_level.items()):
        weights = theta[start + i * n_filters : start + (i + 1) * n_filters]
        shape = planes["Y"].shape
        low = np.zeros((shape[0] - 2 * pad, shape[1] - 2 * pad), dtype=np.float32)
        buf = np.empty(shape, dtype=np.float32)
        for filt, weight in zip(fs.bank, weights, strict=True):
            filter_energy(planes[filt.channel], filt, energy, out=buf)
            cv2.scaleAdd(buf[pad:-pad, pad:-pad], float(weight), low, dst=low)
        factor = 1 << level
        out += np.repeat(np.repeat(low, factor, axis=0)[:height], factor, axis=1)[:, :width]


def _window_logits(
    out: np.ndarray,
    planes: dict[str, np.ndarray],
    fs: FeatureSet,
    kernels: np.ndarray,
    energy: Energy,
    bias: float,
) -> None:
    """Writes ``bias + sum_f corr(E_f, Theta_f)`` into ``out`` (H, W), strip by strip.

    Args:
        out: Output, shape (H, W), float32.
        planes: Channels extended by ``fs.pad`` (features.extended_planes).
        fs: Feature set.
        kernels: Window weights, shape (F, window, window) (window_kernels).
        energy: Energy of the responses.
        bias: Intercept.
    """
    height, width = out.shape
    r, rk = fs.radius, fs.filter_radius
    wide = width + 2 * r  # a strip's energies are needed over the window's reach
    strip = int(np.clip(_STRIP_PIXELS // wide, 8, height))
    corr = np.empty((strip + 2 * r, wide), dtype=np.float32)
    responses = {
        rf: np.empty((strip + 2 * r + 2 * rf, wide + 2 * rf), dtype=np.float32)
        for rf in {f.radius for f in fs.bank}
    }
    for top in range(0, height, strip):
        rows = min(strip, height - top)
        acc = out[top : top + rows]
        c = corr[: rows + 2 * r]
        for i, filt in enumerate(fs.bank):
            rf = filt.radius
            lo = rk - rf  # planes are extended by rk + r; this filter reads only rf + r
            src = planes[filt.channel][top + lo : top + lo + rows + 2 * (r + rf), lo : lo + wide + 2 * rf]
            buf = responses[rf][: rows + 2 * (r + rf)]
            filter_energy(src, filt, energy, out=buf)
            cv2.filter2D(
                buf[rf : rf + rows + 2 * r, rf : rf + wide],
                cv2.CV_32F,
                kernels[i],
                dst=c,
                delta=bias if i == 0 else 0.0,
            )
            if i == 0:
                np.copyto(acc, c[r : r + rows, r : r + width])
            else:
                cv2.add(acc, c[r : r + rows, r : r + width], dst=acc)

"""Dense logits: the classifier's score of every pixel without building feature vectors.

x·theta is a sum over filters f and window offsets o of theta[o, f] E_f(p + o), so the logit
map is ``bias + sum_f corr(E_f, Theta_f)``: each energy map correlated with its filter's
window of weights. The scale features of ``saxena`` add ``sum_f theta[l, f] E^l_f``
computed at low resolution and read at (v >> l, u >> l).

Speed (numbers: ``grasp-sim bench classify``):

* the filter responses are compiled 1-D and 2-D passes over the valid region only
  (``_window.line_pass``, ``plane_pass``), as few as possible (``passes``), reading the
  8-bit channels with the scaling to [0, 1] folded into their taps;
* with squared energy a mirror pair needs only S^2 + A^2 and S A (``passes``);
* energies and window correlations are one compiled step a filter or pair (``_window``):
  the energies never become maps, and a separable response that no other filter shares
  gets its second 1-D pass inside the step, fused with its energy, so it never becomes a
  map either;
* every row a step sweeps starts on a cache line (``workspace``);
* the image is swept in strips of rows so a strip's buffers stay in cache, and every call of
  the strip loop (its views, kernels and buffers) is planned once per feature set and image
  size, so a map is a flat list of calls (``workspace``).

Measured (``full``, 640x480, one thread, per-call minima, 6.6 ms in all): the window steps
are 65% (4.3 ms), the passes 27% (1.8 ms), the extended channels, sums of terms and Python
calls the rest. A step's output row costs about 400 ns warm: column sums 200 ns (25
multiply-adds a pixel at about 70 G/s, the vector FMA peak of this core), the combine 95 ns
(four of its five loads are shifted by 1-4 floats), the energy 35 ns. Without the in-step
second passes the map takes 1.1x as long, with OpenCV correlations instead of the compiled
step (an energy map, a cv2.filter2D and a cv2.accumulate a filter) 1.4x. Tried and slower or
no faster: cv2.dnn convolutions (20 -> 1 and depthwise), a BLAS product over offsets, the
FFT, uint8 input to OpenCV's passes, a 25-tap direct loop in place of the column sums, one
step for two filters sharing one combine (85.8 us a strip against 84.3 for two steps: two
rings, the columns and both responses outgrow L1), column sums and combine in blocks of
64-256 pixels, column tiles of the strip, LLVM "noalias" on the kernel arguments, and one
sweep down the image doing every filter a row (all 20 filters' rings outgrow L1: 9.0 ms
against 8.8).
"""

from __future__ import annotations

import cv2
import numpy as np

from grasp_sim.vision.energies import channels8, filter_energy, scale_planes
from grasp_sim.vision.features import FeatureSet, get_feature_set, prepare_image
from grasp_sim.vision.filters import DEFAULT_ENERGY, Energy, get_energy
from grasp_sim.vision.workspace import aligned_empty, get_workspace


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
    out = aligned_empty((height, width))
    channels = channels8(image, fs)
    get_workspace(fs, height, width, energy).window_logits(
        out, channels, window_kernels(fs, theta), bias
    )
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
        low_h, low_w = shape[0] - 2 * pad, shape[1] - 2 * pad
        low = np.zeros((low_h, low_w), dtype=np.float32)
        buf = np.empty(shape, dtype=np.float32)
        for filt, weight in zip(fs.bank, weights, strict=True):
            filter_energy(planes[filt.channel], filt, energy, out=buf)
            cv2.scaleAdd(buf[pad : pad + low_h, pad : pad + low_w], float(weight), low, dst=low)
        # Nearest-neighbour upscaling by exactly 2**l maps output (v, u) to (v >> l, u >> l).
        factor = 1 << level
        up = cv2.resize(low, None, fx=factor, fy=factor, interpolation=cv2.INTER_NEAREST)
        cv2.add(out, up[:height, :width], dst=out)

"""Dense logits: the classifier's score of every pixel without building feature vectors.

x·theta is a sum over filters f and window offsets o of theta[o, f] E_f(p + o), so the logit
map is ``bias + sum_f corr(E_f, Theta_f)``: each energy map correlated (cv2.filter2D) with its
filter's window of weights. The scale features of ``saxena`` add ``sum_f theta[l, f] E^l_f``
computed at low resolution and read at (v >> l, u >> l).

Speed (numbers: ``grasp-sim bench classify``): the image is swept in strips of rows so that
a strip's response, energy and correlation buffers stay in cache; the buffers live in a
per-thread workspace reused across images; separable kernels run as two 1-D passes; each
left-right mirror pair of Nevatia-Babu masks comes from its symmetric and antisymmetric parts
(fewer taps); energies are taken in place and the correlations accumulate into the output.
About 60% of the time is the window correlations (F x window^2 multiply-adds a pixel).
"""

from __future__ import annotations

import threading

import cv2
import numpy as np

from grasp_sim.vision.features import (
    FeatureSet,
    channels8,
    filter_energy,
    get_feature_set,
    prepare_image,
    scale_planes,
)
from grasp_sim.vision.filters import DEFAULT_ENERGY, Energy, get_energy
from grasp_sim.vision.image import to_unit

# Pixels per strip: its few float32 buffers then fit in a core's L2 cache (measured on
# 640x480: 124-row strips beat whole-image passes by 5-25%, noisy; 2 MB L2 per core).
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
    out = np.empty((height, width), dtype=np.float32)
    workspace = _workspace(fs, height, width)
    channels = channels8(image, fs)
    workspace.window_logits(out, channels, window_kernels(fs, theta), energy, bias)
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


def _trim(kernel: np.ndarray) -> np.ndarray:
    """Drops all-zero outer row pairs and column pairs (same centre, fewer taps)."""
    while kernel.shape[0] > 1 and not kernel[[0, -1]].any():
        kernel = kernel[1:-1]
    while kernel.shape[1] > 1 and not kernel[:, [0, -1]].any():
        kernel = kernel[:, 1:-1]
    return np.ascontiguousarray(kernel)


def _mirror_pairs(fs: FeatureSet) -> dict[int, int]:
    """Filters of ``fs`` whose kernel is another's left-right mirror: {first: second}.

    For such a pair (nb30/nb150, nb60/nb120) both responses come from the column-symmetric
    part S and the antisymmetric part A, ``S + A`` and ``S - A``; one of the two has zero
    outer rows or columns, so the pair costs fewer taps than two full 5x5 masks.
    """
    bank, pairs, taken = fs.bank, {}, set()
    for i, a in enumerate(bank):
        for j in range(i + 1, len(bank)):
            b = bank[j]
            if i in taken or j in taken or a.channel != b.channel or a.separable is not None:
                continue
            if a.size == b.size and np.array_equal(b.kernel, a.kernel[:, ::-1]):
                pairs[i] = j
                taken |= {i, j}
    return pairs


class _Workspace:
    """Buffers and a per-filter plan for one feature set and image size, reused across calls.

    Reusing the buffers spares the page faults of fresh allocations on every image, and the
    plan keeps Python work out of the strip loop.
    """

    def __init__(self, fs: FeatureSet, height: int, width: int):
        self.fs, self.height, self.width = fs, height, width
        r, rk, pad = fs.radius, fs.filter_radius, fs.pad
        self.r = r
        self.wide = width + 2 * r  # a strip's energies are needed over the window's reach
        self.strip = int(np.clip(_STRIP_PIXELS // self.wide, 8, height))
        self.corr = np.empty((self.strip + 2 * r, self.wide), dtype=np.float32)
        radii = sorted({f.radius for f in fs.bank})
        self.responses = {
            rf: np.empty((3, self.strip + 2 * (r + rf), self.wide + 2 * rf), dtype=np.float32)
            for rf in radii
        }
        n_channels = 3 if fs.uses_color else 1
        self.ext8 = np.empty((height + 2 * pad, width + 2 * pad), dtype=np.uint8)
        self.planes = {
            name: np.empty((height + 2 * pad, width + 2 * pad), dtype=np.float32)
            for name in ("Y", "Cb", "Cr")[:n_channels]
        }
        # Steps: (filter indices, plane, radius, first row/column read, kernels). Planes are
        # extended by rk + r; a filter of radius rf reads only rf + r of that.
        pairs = _mirror_pairs(fs)
        self.plan = []
        for i, f in enumerate(fs.bank):
            if i in pairs.values():
                continue
            step = (self.planes[f.channel], f.radius, rk - f.radius)
            if i in pairs:
                j = pairs[i]
                sym = _trim((f.kernel + fs.bank[j].kernel) / 2)
                anti = _trim((f.kernel - fs.bank[j].kernel) / 2)
                self.plan.append(((i, j), *step, (sym.astype(np.float32), anti.astype(np.float32))))
            else:
                self.plan.append(((i,), *step, (f.kernel, f.separable)))

    def extend(self, channels: np.ndarray) -> None:
        """Fills the extended [0, 1] planes from the 8-bit channels (H, W, C)."""
        pad = self.fs.pad
        for index, plane in enumerate(self.planes.values()):
            cv2.copyMakeBorder(
                np.ascontiguousarray(channels[..., index]),
                pad,
                pad,
                pad,
                pad,
                cv2.BORDER_REFLECT_101,
                dst=self.ext8,
            )
            to_unit(self.ext8, out=plane)

    def window_logits(
        self,
        out: np.ndarray,
        channels: np.ndarray,
        kernels: np.ndarray,
        energy: Energy,
        bias: float,
    ) -> None:
        """Writes ``bias + sum_f corr(E_f, Theta_f)`` into ``out`` (H, W), strip by strip.

        Args:
            out: Output, shape (H, W), float32.
            channels: 8-bit channels, shape (H, W, C) (features.channels8).
            kernels: Window weights, shape (F, window, window) (window_kernels).
            energy: Energy of the responses.
            bias: Intercept.
        """
        self.extend(channels)
        r, wide, width = self.r, self.wide, self.width
        squared = energy is Energy.SQUARED
        # With squared energy a mirror pair needs no S + A and S - A maps:
        # Ta (S + A)^2 + Tb (S - A)^2 = (Ta + Tb)(S^2 + A^2) + 2 (Ta - Tb) S A.
        pair_kernels = {
            step[0]: (
                kernels[step[0][0]] + kernels[step[0][1]],
                2.0 * (kernels[step[0][0]] - kernels[step[0][1]]),
            )
            for step in self.plan
            if len(step[0]) == 2
        }
        for top in range(0, self.height, self.strip):
            rows = min(self.strip, self.height - top)
            acc = out[top : top + rows]
            c = self.corr[: rows + 2 * r]
            first = True
            for indices, plane, rf, lo, (k1, k2) in self.plan:
                span = rows + 2 * (r + rf)
                src = plane[top + lo : top + lo + span, lo : lo + wide + 2 * rf]
                bufs = self.responses[rf][:, :span]
                if len(indices) == 2:  # mirror pair from its parts S and A
                    cv2.filter2D(src, cv2.CV_32F, k1, dst=bufs[0])
                    cv2.filter2D(src, cv2.CV_32F, k2, dst=bufs[1])
                    if squared:
                        np.multiply(bufs[0], bufs[1], out=bufs[2])
                        np.multiply(bufs[0], bufs[0], out=bufs[0])
                        cv2.accumulateSquare(bufs[1], bufs[0])
                        terms = (
                            (bufs[0], pair_kernels[indices][0]),
                            (bufs[2], pair_kernels[indices][1]),
                        )
                    else:
                        cv2.add(bufs[0], bufs[1], dst=bufs[0])
                        cv2.scaleAdd(bufs[1], -2.0, bufs[0], dst=bufs[1])
                        np.abs(bufs[:2], out=bufs[:2])
                        terms = ((bufs[0], kernels[indices[0]]), (bufs[1], kernels[indices[1]]))
                else:
                    if k2 is None:
                        cv2.filter2D(src, cv2.CV_32F, k1, dst=bufs[0])
                    else:
                        cv2.sepFilter2D(src, cv2.CV_32F, k2[1], k2[0], dst=bufs[0])
                    if squared:
                        np.multiply(bufs[0], bufs[0], out=bufs[0])
                    else:
                        np.abs(bufs[0], out=bufs[0])
                    terms = ((bufs[0], kernels[indices[0]]),)
                for buf, kernel in terms:
                    core = buf[rf : rf + rows + 2 * r, rf : rf + wide]
                    if first:
                        cv2.filter2D(core, cv2.CV_32F, kernel, dst=c, delta=bias)
                        np.copyto(acc, c[r : r + rows, r : r + width])
                        first = False
                    else:
                        cv2.filter2D(core, cv2.CV_32F, kernel, dst=c)
                        cv2.add(acc, c[r : r + rows, r : r + width], dst=acc)


_local = threading.local()  # one workspace cache per thread: buffers are not shareable
_CACHE_SIZE = 8


def _workspace(fs: FeatureSet, height: int, width: int) -> _Workspace:
    cache = getattr(_local, "cache", None)
    if cache is None:
        cache = _local.cache = {}
    key = (fs, height, width)
    workspace = cache.pop(key, None) or _Workspace(fs, height, width)
    cache[key] = workspace  # most recently used last
    while len(cache) > _CACHE_SIZE:
        cache.pop(next(iter(cache)))
    return workspace

"""Dense logits: the classifier's score of every pixel without building feature vectors.

x·theta is a sum over filters f and window offsets o of theta[o, f] E_f(p + o), so the logit
map is ``bias + sum_f corr(E_f, Theta_f)``: each energy map correlated with its filter's
window of weights. The scale features of ``saxena`` add ``sum_f theta[l, f] E^l_f``
computed at low resolution and read at (v >> l, u >> l).

Speed (numbers: ``grasp-sim bench classify``). The filter responses are OpenCV 1-D and 2-D
passes, whose cost is mostly per pass, not per tap (one 5-tap 1-D pass costs a third of a
5x5 pass, and cv2.sepFilter2D costs 1.5 times two 1-D cv2.filter2D passes), so the plan
minimises passes:

* every separable response is two 1-D passes, and responses whose row (or column) factors
  are equal up to scale share the first pass (Laws' 9 masks need 3 + 9 passes, the Sobel
  pairs share their smoothing);
* each left-right mirror pair of Nevatia-Babu masks comes from its symmetric and
  antisymmetric parts S and A; a part that is another filter of the set plus a rank-one
  rest (A of nb30 is nb0 plus one outer product) reuses that filter's passes;
* with squared energy a pair needs only S^2 + A^2 and S A (see ``_Workspace``);
* energies and window correlations are one compiled step a filter or pair
  (``_window``): the energies never become maps;
* the image is swept in strips of rows so a strip's buffers stay in cache, and every call of
  the strip loop (its views, kernels and buffers) is planned once per feature set and image
  size, so a map is a flat list of calls.

Measured (``full``, 640x480, one thread, per-call minima): the window steps are about half
of the time (20 x 25 multiply-adds a pixel at ~30 G/s), the OpenCV responses 45%, the
extended planes 5%. With OpenCV correlations instead of the compiled step (an energy map, a
cv2.filter2D and a cv2.accumulate a filter) the map took 1.3x as long; also tried and slower:
cv2.dnn convolutions (20 -> 1 and depthwise), a BLAS product over offsets, the FFT, uint8
input to the first passes, a 25-tap direct loop in place of the column sums.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from dataclasses import dataclass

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
from grasp_sim.vision.filters import DEFAULT_ENERGY, Energy, Filter, get_energy

# Pixels per strip (the strips are of equal height): its few float32 buffers then fit in a
# core's L2 cache (measured on 640x480: 5 strips of 96 rows beat whole-image passes by
# 5-25% and 3, 4 or 8 strips by 0-5%, noisy; 2 MB L2 per core).
_STRIP_PIXELS = 65_000
# A factorisation is used only where it reproduces the kernel to float32 rounding.
_EXACT_RTOL = 1e-6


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
    channels = channels8(image, fs)
    _workspace(fs, height, width, energy).window_logits(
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


# ---------------------------------------------------------------------------------------
# The plan: each filter response as 1-D passes, shared passes, or one 2-D pass.


def _trim(kernel: np.ndarray) -> np.ndarray:
    """Drops all-zero outer row pairs and column pairs (same centre, fewer taps)."""
    while kernel.shape[0] > 1 and not kernel[[0, -1]].any():
        kernel = kernel[1:-1]
    while kernel.shape[1] > 1 and not kernel[:, [0, -1]].any():
        kernel = kernel[:, 1:-1]
    return kernel


def _rank_one(kernel: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    """Exact factors ``(column, row)`` with ``outer(column, row) == kernel``, or None."""
    peak = np.unravel_index(np.argmax(np.abs(kernel)), kernel.shape)
    if kernel[peak] == 0:
        return None
    row = kernel[peak[0]]
    col = kernel[:, peak[1]] / kernel[peak]
    if np.abs(np.outer(col, row) - kernel).max() > _EXACT_RTOL * np.abs(kernel).max():
        return None
    return _trim(col[:, None])[:, 0], _trim(row[None, :])[0]


@dataclass(frozen=True, eq=False)
class _Term:
    """One separable piece ``outer(col, row)`` of a response, on one plane (float64)."""

    plane: str
    col: np.ndarray
    row: np.ndarray


# A response: a signed sum of separable terms, or one 2-D kernel (float64, trimmed).
_Response = tuple[tuple[int, _Term], ...] | np.ndarray


def _canonical(vector: np.ndarray) -> tuple[tuple, float]:
    """``(key, scale)`` with ``vector ~ scale * key``: equal keys share a 1-D pass.

    The key is rounded so that factors stored in float32 still match; the pass itself runs
    with the first user's unrounded vector / scale.
    """
    scale = float(vector[np.argmax(np.abs(vector))])
    return tuple(np.round(vector / scale, 6) + 0.0), scale


def _responses(fs: FeatureSet) -> list[tuple[tuple[int, ...], tuple[_Response, ...]]]:
    """The energy steps of ``fs``: (filter indices, responses to compute).

    A step is one filter and its response, or a left-right mirror pair (a, b) of 2-D kernels
    and the responses of its parts S = (a + b) / 2 and A = (a - b) / 2.
    """
    bank = fs.bank
    terms = {
        i: _Term(f.channel, *(np.asarray(s, dtype=np.float64) for s in f.separable))
        for i, f in enumerate(bank)
        if f.separable is not None
    }

    def response(kernel: np.ndarray, channel: str) -> _Response:
        factors = _rank_one(kernel)
        if factors is not None:
            return ((1, _Term(channel, *factors)),)
        # Another separable filter of the set plus a rank-one rest reuses that filter's passes.
        for i, term in terms.items():
            if term.plane != channel or bank[i].kernel.shape != kernel.shape:
                continue
            for sign in (1, -1):
                rest = _rank_one(kernel - sign * bank[i].kernel.astype(np.float64))
                if rest is not None:
                    return ((1, _Term(channel, *rest)), (sign, term))
        return _trim(kernel)

    steps, paired = [], set()
    for i, f in enumerate(bank):
        if i in paired:
            continue
        j = _mirror(bank, i, paired) if f.separable is None else None
        if j is None:
            kernel = f.kernel.astype(np.float64)
            steps.append(((i,), (((1, terms[i]),) if i in terms else response(kernel, f.channel),)))
            continue
        paired |= {i, j}
        a, b = f.kernel.astype(np.float64), bank[j].kernel.astype(np.float64)
        steps.append(((i, j), (response((a + b) / 2, f.channel), response((a - b) / 2, f.channel))))
    # Pairs first: a filter whose passes a pair reuses then comes last and owns its buffer.
    return sorted(steps, key=lambda step: len(step[0]) == 1)


def _mirror(bank: tuple[Filter, ...], i: int, paired: set[int]) -> int | None:
    """Index of a later unpaired 2-D filter whose kernel is bank[i]'s left-right mirror."""
    a = bank[i]
    for j in range(i + 1, len(bank)):
        b = bank[j]
        if j in paired or b.separable is not None or b.channel != a.channel:
            continue
        if b.size == a.size and np.array_equal(b.kernel, a.kernel[:, ::-1]):
            return j
    return None


def _first_passes(steps) -> dict[_Term, tuple[str, tuple, float, np.ndarray]]:
    """Which 1-D pass each term starts with: ``{term: (axis, key, scale, kernel)}``.

    ``kernel`` (the pass's 1-D kernel) times ``scale`` is the term's factor along ``axis``.

    Greedy set cover: the pass shared by most terms first (Laws' row factors, the Sobel
    smoothing), so the fewest first passes cover all terms.
    """
    all_terms = list({t: None for _, rs in steps for r in rs if isinstance(r, tuple) for _, t in r})
    candidates = {}
    for term in all_terms:
        for axis, vector in (("row", term.row), ("col", term.col)):
            key, scale = _canonical(vector)
            candidates.setdefault((term.plane, axis, key), []).append((term, scale))
    chosen: dict[_Term, tuple[str, tuple, float, np.ndarray]] = {}
    while len(chosen) < len(all_terms):
        (plane, axis, key), users = max(
            candidates.items(), key=lambda kv: sum(t not in chosen for t, _ in kv[1])
        )
        users = [(t, scale) for t, scale in users if t not in chosen]
        first, scale0 = users[0]
        kernel = (first.row if axis == "row" else first.col) / scale0
        for term, scale in users:
            chosen[term] = (axis, key, scale, kernel)
        del candidates[(plane, axis, key)]
    return chosen


def _kernel(vector: np.ndarray, axis: str) -> np.ndarray:
    """A 1-D kernel for cv2.filter2D along ``axis`` ("row": 1 x n, "col": n x 1), float32."""
    shape = (1, -1) if axis == "row" else (-1, 1)
    return np.ascontiguousarray(np.asarray(vector, dtype=np.float32).reshape(shape))


# ---------------------------------------------------------------------------------------
# The workspace: buffers and the flat call list for one feature set, image size and energy.

_Call = tuple[Callable, tuple, dict]


class _Pool:
    """Equal-sized float32 buffers handed out and returned as the plan runs (fewer buffers,
    so a strip's working set stays in cache)."""

    def __init__(self, shape: tuple[int, int]):
        self.shape, self.buffers, self.free = shape, [], []

    def take(self) -> np.ndarray:
        if not self.free:
            self.buffers.append(np.empty(self.shape, dtype=np.float32))
            return self.buffers[-1]
        return self.free.pop()

    def give(self, buffer: np.ndarray) -> None:
        self.free.append(buffer)


class _Workspace:
    """Buffers and the call list of ``window_logits`` for one feature set, image size and
    energy, reused across calls: reused buffers spare page faults, and the planned calls keep
    Python work out of the strip loop.

    With squared energy a mirror pair (responses S + A and S - A, weights Ta and Tb) needs no
    sum and difference maps: Ta (S + A)^2 + Tb (S - A)^2 = (Ta + Tb)(S^2 + A^2) + 2 (Ta - Tb) SA.
    """

    def __init__(self, fs: FeatureSet, height: int, width: int, energy: Energy):
        self.fs, self.height, self.width, self.energy = fs, height, width, energy
        r, rk, pad = fs.radius, fs.filter_radius, fs.pad
        n_strips = -(-height * (width + 2 * r) // _STRIP_PIXELS)  # equal strips, ceil
        self.strip = -(-height // max(1, n_strips))
        n_channels = 3 if fs.uses_color else 1
        self.ext8 = np.empty((height + 2 * pad, width + 2 * pad), dtype=np.uint8)
        self.planes = {
            name: np.empty((height + 2 * pad, width + 2 * pad), dtype=np.float32)
            for name in ("Y", "Cb", "Cr")[:n_channels]
        }
        self.steps = _responses(fs)
        self.first = _first_passes(self.steps)
        # Window kernels of every step (two for a pair), refilled from theta on each call:
        # (a, b, sign) is T_a, T_a + T_b (sign 1) or 2 (T_a - T_b) (sign -1).
        w = fs.window
        self.kernel_sources: list[tuple[tuple[int, int, float], ...]] = []
        for indices, _ in self.steps:
            if len(indices) == 1:
                self.kernel_sources.append(((indices[0], -1, 0.0),))
            elif energy is Energy.SQUARED:
                self.kernel_sources.append(((*indices, 1.0), (*indices, -1.0)))
            else:
                self.kernel_sources.append(((indices[0], -1, 0.0), (indices[1], -1, 0.0)))
        self.step_kernels = np.zeros((len(self.steps), 2, w, w), dtype=np.float32)
        self.ring = np.empty((2, w, width + 2 * r), dtype=np.float32)
        self.columns = np.empty((w, width + 2 * r), dtype=np.float32)
        self.bias = np.zeros(1, dtype=np.float32)  # read by each strip's first step
        self.pool = _Pool((self.strip + 2 * (r + rk), width + 2 * (r + rk)))
        self.calls: list[_Call] = []
        self.out_args: list[list] = []  # kernel argument lists; item -5 is out
        for top in range(0, height, self.strip):
            self._plan_strip(top, min(self.strip, height - top))

    def _plan_strip(self, top: int, rows: int) -> None:
        """Appends the calls of one strip of output rows [top, top + rows)."""
        fs, r, rk = self.fs, self.fs.radius, self.fs.filter_radius
        hr, wc = rows + 2 * r, self.width + 2 * r  # the strip's energies: window reach
        y0 = top + rk  # first plane row (and column rk) of that region
        calls, pool = self.calls, self.pool
        # Remaining uses of each term (by responses) and each first pass (by terms).
        uses: dict[object, int] = {}
        for _, responses in self.steps:
            for resp in responses:
                for _, term in resp if isinstance(resp, tuple) else ():
                    uses[term] = uses.get(term, 0) + 1
        for term in list(uses):
            name = self.first[term][:2] + (term.plane,)
            uses[name] = uses.get(name, 0) + 1
        values: dict[object, tuple[np.ndarray, np.ndarray]] = {}  # key: (view, buffer)

        def filter2d(src: np.ndarray, kernel: np.ndarray, buf: np.ndarray) -> np.ndarray:
            dst = buf[: src.shape[0], : src.shape[1]]
            calls.append((cv2.filter2D, (src, cv2.CV_32F, kernel), {"dst": dst}))
            return dst

        def release(key: object) -> None:
            uses[key] -= 1
            if uses[key] == 0:
                pool.give(values.pop(key)[1])

        def first_pass(term: _Term) -> tuple[np.ndarray, tuple]:
            """The shared first pass of ``term`` (with the margin its users' second passes
            read) and its name."""
            axis, key, _, vector = self.first[term]
            name = (axis, key, term.plane)
            if name not in values:
                users = [t for t in self.first if self.first[t][:2] == (axis, key)]
                users = [t for t in users if t.plane == term.plane]
                plane = self.planes[term.plane]
                k = len(vector) // 2
                buf = pool.take()
                if axis == "row":
                    m = max(len(t.col) // 2 for t in users)  # rows the column passes read
                    src = plane[y0 - m : y0 + hr + m, rk - k : rk + wc + k]
                    view = filter2d(src, _kernel(vector, "row"), buf)[:, k : k + wc]
                else:
                    m = max(len(t.row) // 2 for t in users)
                    src = plane[y0 - k : y0 + hr + k, rk - m : rk + wc + m]
                    view = filter2d(src, _kernel(vector, "col"), buf)[k : k + hr]
                values[name] = (view, buf)
            return values[name][0], name

        def term_value(term: _Term) -> np.ndarray:
            """The map of ``term`` over the energy region: its second pass."""
            if term not in values:
                axis, _, scale, _ = self.first[term]
                inter, name = first_pass(term)
                buf = pool.take()
                if axis == "row":
                    k = len(term.col) // 2
                    m = (inter.shape[0] - hr) // 2
                    src = inter[m - k : m + hr + k]
                    view = filter2d(src, _kernel(term.col * scale, "col"), buf)[k : k + hr]
                else:
                    k = len(term.row) // 2
                    m = (inter.shape[1] - wc) // 2
                    src = inter[:, m - k : m + wc + k]
                    view = filter2d(src, _kernel(term.row * scale, "row"), buf)[:, k : k + wc]
                values[term] = (view, buf)
                release(name)
            return values[term][0]

        def response(resp: _Response, channel: str) -> tuple[np.ndarray, np.ndarray | None]:
            """(map of the response over the strip's energy region, its buffer if owned)."""
            if not isinstance(resp, tuple):  # one 2-D pass
                kv, kh = resp.shape[0] // 2, resp.shape[1] // 2
                src = self.planes[channel][y0 - kv : y0 + hr + kv, rk - kh : rk + wc + kh]
                buf = pool.take()
                kernel = np.ascontiguousarray(resp, dtype=np.float32)
                return filter2d(src, kernel, buf)[kv : kv + hr, kh : kh + wc], buf
            maps = [term_value(t) for _, t in resp]
            if len(resp) == 1:
                term = resp[0][1]
                if uses[term] == 1:  # last use: take its buffer over
                    uses[term] -= 1
                    return values.pop(term)
                release(term)
                return maps[0], None
            # A signed sum of terms: into the first term whose buffer is free after this.
            into = next((t for _, t in resp if uses[t] == 1), None)
            buf = values[into][1] if into is not None else pool.take()
            dst = buf[:hr, :wc] if into is None else values[into][0]
            if resp[1][0] > 0 and into is resp[0][1]:
                calls.append((cv2.accumulate, (maps[1], dst), {}))  # the fastest in-place add
            else:
                op = cv2.add if resp[1][0] > 0 else cv2.subtract
                calls.append((op, (maps[0], maps[1]), {"dst": dst}))
            for _, t in resp:
                if t is into:
                    uses[t] -= 1
                    values.pop(t)
                else:
                    release(t)
            return dst, buf

        from grasp_sim.vision import _window  # numba: imported on first use (0.3 s)

        kinds = (
            (_window.SQUARE, _window.PAIR_SQUARE)
            if self.energy is Energy.SQUARED
            else (_window.ABS, _window.PAIR_ABS)
        )
        for i, (indices, resps) in enumerate(self.steps):
            channel = fs.bank[indices[0]].channel
            maps = [response(resp, channel) for resp in resps]
            (a, abuf), (b, bbuf) = maps[0], maps[-1]
            args = [
                kinds[len(indices) - 1],
                *_located(a, pool),
                *_located(b, pool),
                self.step_kernels[i],
                self.ring,
                self.columns,
                None,  # out: the caller's map, set on each call
                top,
                rows,
                self.bias,
                i == 0,
            ]
            calls.append((_window.window_step, args, {}))
            self.out_args.append(args)
            for buf in {id(x): x for x in (abuf, bbuf) if x is not None}.values():
                pool.give(buf)
        assert not values and len(pool.free) == len(pool.buffers), "plan leaked a buffer"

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
            # As image.to_unit (same float32 values), in half its time.
            cv2.multiply(self.ext8, 1.0, dst=plane, scale=1.0 / 255.0, dtype=cv2.CV_32F)

    def window_logits(
        self, out: np.ndarray, channels: np.ndarray, kernels: np.ndarray, bias: float
    ) -> None:
        """Writes ``bias + sum_f corr(E_f, Theta_f)`` into ``out`` (H, W), strip by strip.

        Args:
            out: Output, shape (H, W), float32.
            channels: 8-bit channels, shape (H, W, C) (features.channels8).
            kernels: Window weights, shape (F, window, window) (window_kernels).
            bias: Intercept.
        """
        self.extend(channels)
        for step, sources in zip(self.step_kernels, self.kernel_sources, strict=True):
            for dst, (a, b, sign) in zip(step, sources, strict=False):  # singles: 1 of 2
                if b < 0:
                    np.copyto(dst, kernels[a])
                elif sign > 0:
                    np.add(kernels[a], kernels[b], out=dst)
                else:  # 2 (Ta - Tb)
                    np.subtract(kernels[a], kernels[b], out=dst)
                    dst *= 2.0
        self.bias[0] = bias
        for args in self.out_args:
            args[-5] = out
        try:
            for call, args, kwargs in self.calls:
                call(*args, **kwargs)
        finally:
            for args in self.out_args:
                args[-5] = None  # hold no reference to the caller's map


def _located(view: np.ndarray, pool: _Pool) -> tuple[np.ndarray, int, int]:
    """``(buffer, row, column)``: the pool buffer holding ``view`` and where the view starts."""
    buffer = view.base if view.base is not None else view
    assert any(buffer is b for b in pool.buffers), "a response outside the pool"
    offset = (view.__array_interface__["data"][0] - buffer.__array_interface__["data"][0]) // 4
    return buffer, *divmod(offset, buffer.shape[1])


_local = threading.local()  # one workspace cache per thread: buffers are not shareable
_CACHE_SIZE = 8


def _workspace(fs: FeatureSet, height: int, width: int, energy: Energy) -> _Workspace:
    cache = getattr(_local, "cache", None)
    if cache is None:
        cache = _local.cache = {}
    key = (fs, height, width, energy)
    workspace = cache.pop(key, None) or _Workspace(fs, height, width, energy)
    cache[key] = workspace  # most recently used last
    while len(cache) > _CACHE_SIZE:
        cache.pop(next(iter(cache)))
    return workspace

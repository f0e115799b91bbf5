"""The dense map's workspace: buffers and the flat call list for one feature set, image size
and energy (the responses as planned by ``passes``, then one compiled window step a filter
or mirror pair, ``_window``), swept in strips of rows.
"""

from __future__ import annotations

import threading
from collections.abc import Callable

import cv2
import numpy as np

from grasp_sim.vision.buffers import LINE, Pool, aligned_empty, located, padded, pass_taps
from grasp_sim.vision.features import FeatureSet
from grasp_sim.vision.filters import Energy
from grasp_sim.vision.passes import (
    Response,
    Term,
    energy_steps,
    fill_step_kernels,
    first_passes,
    kernel_1d,
    kernel_sources,
    lone_term,
)

# Pixels per strip (the strips are of equal height): its few float32 buffers then fit in a
# core's L2 cache (measured on 640x480: 5 strips of 96 rows beat whole-image passes by
# 5-25% and 3, 4 or 8 strips by 0-5%, noisy; 2 MB L2 per core).
_STRIP_PIXELS = 65_000

_Call = tuple[Callable, tuple, dict]


class Workspace:
    """Buffers and the call list of ``window_logits`` for one feature set, image size and
    energy, reused across calls: reused buffers spare page faults, and the planned calls keep
    Python work out of the strip loop. A squared mirror pair needs no sum and difference maps
    (``passes.kernel_sources``).

    Every row a window step sweeps starts on a 64-byte cache line (buffers aligned, row
    strides padded, pass outputs placed so): a 512-bit load across two lines costs two, and
    with 644-float rows three rows in four straddled. Measured, ``full`` 640x480, alternating
    processes, 16 rounds: minima 8.03 -> 7.38 ms, hyp12 2.37 -> 2.09 ms; maps bit-identical.
    """

    def __init__(self, fs: FeatureSet, height: int, width: int, energy: Energy):
        from grasp_sim.vision import _window  # numba: imported on first use (0.3 s)

        _window.ensure_compiled()
        self.fs, self.width, self.energy = fs, width, energy
        r, rk, pad = fs.radius, fs.filter_radius, fs.pad
        n_strips = -(-height * (width + 2 * r) // _STRIP_PIXELS)  # equal strips, ceil
        self.strip = -(-height // max(1, n_strips))
        n_channels = 3 if fs.uses_color else 1
        # The extended 8-bit channels; the passes that read them fold the scaling to [0, 1]
        # into their taps (no float copy of the image is made).
        self.planes = {
            name: np.empty((height + 2 * pad, width + 2 * pad), dtype=np.uint8)
            for name in ("Y", "Cb", "Cr")[:n_channels]
        }
        self.steps = energy_steps(fs)
        self.first = first_passes(self.steps)
        w = fs.window
        self.kernel_sources = kernel_sources(self.steps, energy)  # refilled on each call
        self.step_kernels = np.zeros((len(self.steps), 2, w, w), dtype=np.float32)
        self.ring = aligned_empty((2, w, padded(width + 2 * r)))
        self.columns = aligned_empty((w, padded(width + 2 * r)))
        self.row = aligned_empty((padded(width + 2 * r),))  # a response row
        self.bias = np.zeros(1, dtype=np.float32)  # read by each strip's first step
        # Room for the placement of correlate's outputs below: up to a cache line's shift.
        self.pool = Pool((self.strip + 2 * (r + rk), padded(width + 2 * (r + rk)) + LINE))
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
        from grasp_sim.vision import _window  # numba: imported on first use (0.3 s)

        def correlate(
            src: np.ndarray, kernel: np.ndarray, buf: np.ndarray, lead: int = 0
        ) -> np.ndarray:
            """``src`` correlated with ``kernel`` into ``buf`` (compiled passes, see
            ``_window.line_pass``), placed so that its column ``lead`` starts a cache line
            (the window steps read the rows from there). Only the valid region is written;
            the margins the callers cut off are left as they are."""
            start = -lead % LINE
            dst = buf[: src.shape[0], start : start + src.shape[1]]
            kv, kh = kernel.shape[0] // 2, kernel.shape[1] // 2
            rows, cols = src.shape[0] - 2 * kv, src.shape[1] - 2 * kh
            where = located(src, [*self.planes.values(), *pool.buffers])
            if where[0].dtype == np.uint8:  # an 8-bit plane: its values / 255
                kernel = (kernel / np.float32(255.0)).astype(np.float32)
            place = (buf, kv, start + kh, rows, cols)
            if min(kernel.shape) > 1:
                calls.append((_window.plane_pass, (*where, kernel, *place), {}))
            else:
                mode = _window.ROWS if kernel.shape[0] == 1 else _window.COLUMNS
                taps = (pass_taps(kernel.ravel()), kernel.size)
                calls.append((_window.line_pass, (*where, mode, *taps, *place), {}))
            return dst

        def release(key: object) -> None:
            uses[key] -= 1
            if uses[key] == 0:
                pool.give(values.pop(key)[1])

        def first_pass(term: Term) -> tuple[np.ndarray, tuple]:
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
                    view = correlate(src, kernel_1d(vector, "row"), buf, k)[:, k : k + wc]
                else:
                    m = max(len(t.row) // 2 for t in users)
                    src = plane[y0 - k : y0 + hr + k, rk - m : rk + wc + m]
                    view = correlate(src, kernel_1d(vector, "col"), buf)[k : k + hr]
                values[name] = (view, buf)
            return values[name][0], name

        def second_pass(term: Term, inter: np.ndarray) -> tuple[np.ndarray, np.ndarray, str]:
            """What the second pass of ``term`` reads of its first pass ``inter`` (the energy
            region and the pass's margin), its 1-D factor and its axis."""
            axis, _, scale, _ = self.first[term]
            if axis == "row":  # the first pass ran along rows: the second runs along columns
                factor = term.col * scale
                m, k = (inter.shape[0] - hr) // 2, len(factor) // 2
                return inter[m - k : m + hr + k], factor, "col"
            factor = term.row * scale
            m, k = (inter.shape[1] - wc) // 2, len(factor) // 2
            return inter[:, m - k : m + wc + k], factor, "row"

        def term_value(term: Term) -> np.ndarray:
            """The map of ``term`` over the energy region: its second pass."""
            if term not in values:
                inter, name = first_pass(term)
                src, factor, axis = second_pass(term, inter)
                k = len(factor) // 2
                buf = pool.take()
                view = correlate(src, kernel_1d(factor, axis), buf, k if axis == "row" else 0)
                view = view[k : k + hr] if axis == "col" else view[:, k : k + wc]
                values[term] = (view, buf)
                release(name)
            return values[term][0]

        def response(resp: Response, channel: str) -> tuple[np.ndarray, np.ndarray | None]:
            """(map of the response over the strip's energy region, its buffer if owned)."""
            if not isinstance(resp, tuple):  # one 2-D pass
                kv, kh = resp.shape[0] // 2, resp.shape[1] // 2
                src = self.planes[channel][y0 - kv : y0 + hr + kv, rk - kh : rk + wc + kh]
                buf = pool.take()
                kernel = np.ascontiguousarray(resp, dtype=np.float32)
                return correlate(src, kernel, buf, kh)[kv : kv + hr, kh : kh + wc], buf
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

        kinds = (
            (_window.SQUARE, _window.PAIR_SQUARE)
            if self.energy is Energy.SQUARED
            else (_window.ABS, _window.PAIR_ABS)
        )
        for i, (indices, resps) in enumerate(self.steps):
            channel = fs.bank[indices[0]].channel
            term = lone_term(resps) if len(indices) == 1 else None
            if term is not None and uses[term] == 1 and term not in values:
                # One separable response used nowhere else: the step does its second pass.
                inter, name = first_pass(term)
                a, factor, axis = second_pass(term, inter)
                taps = pass_taps(factor)
                second = (_window.COLUMNS if axis == "col" else _window.ROWS, taps, len(factor))
                (b, bbuf), abuf = (a, None), None
            else:
                maps = [response(resp, channel) for resp in resps]
                (a, abuf), (b, bbuf) = maps[0], maps[-1]
                second = (_window.READY, pass_taps(np.ones(1)), 1)
            args = [
                kinds[len(indices) - 1],
                *located(a, pool.buffers),
                *second,
                *located(b, pool.buffers),
                self.step_kernels[i],
                self.ring,
                self.columns,
                self.row,
                None,  # out: the caller's map, set on each call
                top,
                rows,
                self.bias,
                i == 0,
            ]
            calls.append((_window.window_step, args, {}))
            self.out_args.append(args)
            if second[0] != _window.READY:
                uses[term] -= 1
                release(name)
            for buf in {id(x): x for x in (abuf, bbuf) if x is not None}.values():
                pool.give(buf)
        assert not values and len(pool.free) == len(pool.buffers), "plan leaked a buffer"

    def extend(self, channels: np.ndarray) -> None:
        """Fills the extended 8-bit planes from the channels (H, W, C)."""
        pad = self.fs.pad
        for index, plane in enumerate(self.planes.values()):
            channel = np.ascontiguousarray(channels[..., index])
            cv2.copyMakeBorder(channel, pad, pad, pad, pad, cv2.BORDER_REFLECT_101, dst=plane)

    def window_logits(
        self, out: np.ndarray, channels: np.ndarray, kernels: np.ndarray, bias: float
    ) -> None:
        """Writes ``bias + sum_f corr(E_f, Theta_f)`` into ``out`` (H, W), strip by strip.

        Args:
            out: Output, shape (H, W), float32.
            channels: 8-bit channels, shape (H, W, C) (energies.channels8).
            kernels: Window weights, shape (F, window, window) (window_kernels).
            bias: Intercept.
        """
        self.extend(channels)
        fill_step_kernels(self.kernel_sources, kernels, self.step_kernels)
        self.bias[0] = bias
        for args in self.out_args:
            args[-5] = out
        try:
            for call, args, kwargs in self.calls:
                call(*args, **kwargs)
        finally:
            for args in self.out_args:
                args[-5] = None  # hold no reference to the caller's map


_local = threading.local()  # one workspace cache per thread: buffers are not shareable
# Building a workspace costs about as much as a map (full 4.5 ms, hyp12 1.6 ms at 640x480),
# and one holds 1.4-2.7 MB there. Figure 4's timing sweep cycles through 27 feature sets; with
# 8 kept, every one of its dense maps paid a rebuild (full 12.4 ms where a warm map takes 7.8).
_CACHE_SIZE = 32


def get_workspace(fs: FeatureSet, height: int, width: int, energy: Energy) -> Workspace:
    """This thread's workspace for a feature set, image size and energy (the last 32 kept)."""
    cache = getattr(_local, "cache", None)
    if cache is None:
        cache = _local.cache = {}
    key = (fs, height, width, energy)
    workspace = cache.pop(key, None) or Workspace(fs, height, width, energy)
    cache[key] = workspace  # most recently used last
    while len(cache) > _CACHE_SIZE:
        cache.pop(next(iter(cache)))
    return workspace

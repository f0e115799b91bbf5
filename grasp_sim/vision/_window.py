"""Compiled kernels of the dense path: one filter's energies and window correlation, fused
(``window_step``), and the lock-guarded warm-up of every kernel (``ensure_compiled``). The
1-D and 2-D passes that make the responses it reads live in ``_line`` and are re-exported
here (``line_pass``, ``plane_pass``).

``window_step(...)`` adds ``sum_o Theta[o] E(p + o)`` of one filter (or of one mirror
pair of filters) into the logit rows of a strip. Each energy row is computed once into a
ring of ``window`` rows; then, per output row, the column sums ``h[j, x] = sum_i
Theta[i, j] E[y + i, x]`` (aligned loads: each energy value feeds ``window`` sums) and
``out[y, x] += sum_j h[j, x + j]``.

Why hand-written (numba) and not OpenCV: the correlations are most of the dense path
(F x window^2 multiply-adds a pixel, as many as the materialized dot product). As OpenCV calls,
each filter costs an energy map, a 2-D pass and an accumulation: three sweeps of the strip
through memory and three Python calls. Fused, the energies never leave L1.
(``grasp-sim bench classify`` gives the times.)
"""

from __future__ import annotations

import os
import tempfile

import numpy as np
from numba import njit

from grasp_sim.vision._jit import _JIT, COLUMNS, READY, ROWS
from grasp_sim.vision._line import _pass_row, line_pass, plane_pass

__all__ = ["COLUMNS", "READY", "ROWS", "ensure_compiled", "line_pass", "plane_pass", "window_step"]

# Energy kinds of one step (see workspace.Workspace): one response R, or the symmetric and
# antisymmetric parts S, A of a mirror pair (whose responses are S + A and S - A).
SQUARE, ABS, PAIR_SQUARE, PAIR_ABS = 0, 1, 2, 3


@njit(inline="always", **_JIT)
def _energy(square, v):
    return v * v if square else abs(v)


@njit(inline="always", **_JIT)
def _single_energy_row(square, a, ar, ac, mode, taps, n, j, e0, tmp, width):
    """Energy row ``j`` of a one-response step into ``e0``; an in-step pass of 3, 5 or 7
    taps is fused with the energy (no response row is stored)."""
    t0, t1, t2, t3, t4, t5, t6 = taps[0], taps[1], taps[2], taps[3], taps[4], taps[5], taps[6]
    if mode == COLUMNS and n == 3:
        r0, r1 = a[ar + j, ac : ac + width], a[ar + j + 1, ac : ac + width]
        r2 = a[ar + j + 2, ac : ac + width]
        for x in range(width):
            e0[x] = _energy(square, t0 * r0[x] + t1 * r1[x] + t2 * r2[x])
    elif mode == COLUMNS and n == 5:
        r0, r1 = a[ar + j, ac : ac + width], a[ar + j + 1, ac : ac + width]
        r2, r3 = a[ar + j + 2, ac : ac + width], a[ar + j + 3, ac : ac + width]
        r4 = a[ar + j + 4, ac : ac + width]
        for x in range(width):
            v = t0 * r0[x] + t1 * r1[x] + t2 * r2[x] + t3 * r3[x] + t4 * r4[x]
            e0[x] = _energy(square, v)
    elif mode == ROWS and n == 3:
        r = a[ar + j, ac : ac + width + 2]
        for x in range(width):
            e0[x] = _energy(square, t0 * r[x] + t1 * r[x + 1] + t2 * r[x + 2])
    elif mode == ROWS and n == 5:
        r = a[ar + j, ac : ac + width + 4]
        for x in range(width):
            v = t0 * r[x] + t1 * r[x + 1] + t2 * r[x + 2] + t3 * r[x + 3] + t4 * r[x + 4]
            e0[x] = _energy(square, v)
    elif mode == ROWS and n == 7:
        r = a[ar + j, ac : ac + width + 6]
        for x in range(width):
            v = (t0 * r[x] + t1 * r[x + 1] + t2 * r[x + 2] + t3 * r[x + 3] + t4 * r[x + 4]
                 + t5 * r[x + 5] + t6 * r[x + 6])  # fmt: skip
            e0[x] = _energy(square, v)
    else:
        r = (
            a[ar + j, ac : ac + width]
            if mode == READY
            else _pass_row(a, ar, ac, mode, taps, n, j, tmp, width)
        )
        for x in range(width):
            e0[x] = _energy(square, r[x])


@njit(inline="always", **_JIT)
def _pair_energy_row(square, ra, rb, ring, slot, width):
    """Energy rows of a mirror pair into ``ring[:, slot]`` from its parts' rows."""
    e0, e1 = ring[0, slot], ring[1, slot]
    if square:  # T_a (S + A)^2 + T_b (S - A)^2 = (T_a + T_b)(S^2 + A^2) + ...
        for x in range(width):
            e0[x] = ra[x] * ra[x] + rb[x] * rb[x]
            e1[x] = ra[x] * rb[x]
    else:
        for x in range(width):
            e0[x] = abs(ra[x] + rb[x])
            e1[x] = abs(ra[x] - rb[x])


@njit(inline="always", **_JIT)
def _columns5(k, e, ring, s0, s1, s2, s3, s4, h, add, width):
    """``h[j, x] (+)= sum_i k[e, i, j] ring[e, s_i, x]``, j = 0..4."""
    for x in range(width):
        v0, v1, v2, v3, v4 = (
            ring[e, s0, x],
            ring[e, s1, x],
            ring[e, s2, x],
            ring[e, s3, x],
            ring[e, s4, x],
        )
        c0 = k[e, 0, 0] * v0 + k[e, 1, 0] * v1 + k[e, 2, 0] * v2 + k[e, 3, 0] * v3 + k[e, 4, 0] * v4
        c1 = k[e, 0, 1] * v0 + k[e, 1, 1] * v1 + k[e, 2, 1] * v2 + k[e, 3, 1] * v3 + k[e, 4, 1] * v4
        c2 = k[e, 0, 2] * v0 + k[e, 1, 2] * v1 + k[e, 2, 2] * v2 + k[e, 3, 2] * v3 + k[e, 4, 2] * v4
        c3 = k[e, 0, 3] * v0 + k[e, 1, 3] * v1 + k[e, 2, 3] * v2 + k[e, 3, 3] * v3 + k[e, 4, 3] * v4
        c4 = k[e, 0, 4] * v0 + k[e, 1, 4] * v1 + k[e, 2, 4] * v2 + k[e, 3, 4] * v3 + k[e, 4, 4] * v4
        if add:
            c0, c1, c2, c3, c4 = (
                c0 + h[0, x],
                c1 + h[1, x],
                c2 + h[2, x],
                c3 + h[3, x],
                c4 + h[4, x],
            )
        h[0, x], h[1, x], h[2, x], h[3, x], h[4, x] = c0, c1, c2, c3, c4


@njit(inline="always", **_JIT)
def _columns3(k, e, ring, s0, s1, s2, h, add, width):
    """``h[j, x] (+)= sum_i k[e, i, j] ring[e, s_i, x]``, j = 0..2."""
    for x in range(width):
        v0, v1, v2 = ring[e, s0, x], ring[e, s1, x], ring[e, s2, x]
        c0 = k[e, 0, 0] * v0 + k[e, 1, 0] * v1 + k[e, 2, 0] * v2
        c1 = k[e, 0, 1] * v0 + k[e, 1, 1] * v1 + k[e, 2, 1] * v2
        c2 = k[e, 0, 2] * v0 + k[e, 1, 2] * v1 + k[e, 2, 2] * v2
        if add:
            c0, c1, c2 = c0 + h[0, x], c1 + h[1, x], c2 + h[2, x]
        h[0, x], h[1, x], h[2, x] = c0, c1, c2


@njit(**_JIT)
def window_step(kind, a, ar, ac, mode, taps, n, b, br, bc, kernels, ring, h, tmp, out, top, rows,
                bias, init):  # fmt: skip
    """Adds one step's window correlations into ``out[top : top + rows]``.

    Windows of 3 and 5 run as column sums (fast); any other odd window as one pass a tap.

    Args:
        kind: SQUARE, ABS (one response ``a``) or PAIR_SQUARE, PAIR_ABS (parts ``a``, ``b``).
        a, b: float32 buffers holding the responses; the response over the strip's energy
            region (rows + w - 1, W + w - 1) starts at ``a[ar, ac]`` (``b[br, bc]``).
        mode, taps, n: READY, or ``a`` holds a first pass and the step does the second
            (COLUMNS or ROWS) with ``taps[:n]``, the region then starting at ``a[ar, ac]``
            before the pass (n - 1 extra rows or columns).
        kernels: Window weights of the step's energies, shape (2, w, w), float32.
        ring: Scratch, shape (2, w, W + w - 1), float32.
        h: Scratch, shape (w, W + w - 1), float32.
        tmp: Scratch, shape (W + w - 1,), float32.
        out: Logit map (H, W), float32.
        top, rows: The strip's output rows.
        bias: ``bias[0]`` is written into the strip's rows first when ``init``.
        init: First step of the strip.
    """
    w = kernels.shape[1]
    width = out.shape[1]
    ewidth = width + w - 1
    square = kind == SQUARE or kind == PAIR_SQUARE
    pair = kind >= PAIR_SQUARE
    if init:
        out[top : top + rows] = bias[0]
    for y in range(-(w - 1), rows):
        j = y + w - 1  # energy row
        if pair:
            ra, rb = a[ar + j, ac : ac + ewidth], b[br + j, bc : bc + ewidth]
            _pair_energy_row(square, ra, rb, ring, j % w, ewidth)
        else:
            _single_energy_row(square, a, ar, ac, mode, taps, n, j, ring[0, j % w], tmp, ewidth)
        if y < 0:
            continue
        yo = top + y
        if w == 5:
            s0, s1, s2, s3, s4 = y % 5, (y + 1) % 5, (y + 2) % 5, (y + 3) % 5, (y + 4) % 5
            _columns5(kernels, 0, ring, s0, s1, s2, s3, s4, h, False, ewidth)
            if pair:
                _columns5(kernels, 1, ring, s0, s1, s2, s3, s4, h, True, ewidth)
            for x in range(width):
                out[yo, x] += h[0, x] + h[1, x + 1] + h[2, x + 2] + h[3, x + 3] + h[4, x + 4]
        elif w == 3:
            s0, s1, s2 = y % 3, (y + 1) % 3, (y + 2) % 3
            _columns3(kernels, 0, ring, s0, s1, s2, h, False, ewidth)
            if pair:
                _columns3(kernels, 1, ring, s0, s1, s2, h, True, ewidth)
            for x in range(width):
                out[yo, x] += h[0, x] + h[1, x + 1] + h[2, x + 2]
        else:
            for e in range(2 if pair else 1):
                for i in range(w):
                    slot = (y + i) % w
                    for t in range(w):
                        c = kernels[e, i, t]
                        for x in range(width):
                            out[yo, x] += c * ring[e, slot, x + t]


_compiled = False


def ensure_compiled() -> None:
    """Compiles, or loads from numba's disk cache, every kernel signature the dense path
    calls, holding an exclusive lock file while doing so (once per process).

    Why the lock: numba's cache is not safe for processes that compile different signatures
    of one function at the same time. Each picks the first free data file from the index it
    read, so two can pick the same one; the index written last then names a file holding the
    other signature's machine code, and a later load runs it on the wrong array types. This
    was seen once, as heap corruption ("free(): corrupted unsorted chunks") in one of two
    experiment workers spawned on a fresh install. With the lock, the first process compiles
    and saves everything, and the others wait and then load it.
    """
    global _compiled
    if _compiled:
        return
    try:
        import fcntl
    except ImportError:  # not POSIX: no lock (the race needs two processes compiling at once)
        fcntl = None
    path = os.path.join(tempfile.gettempdir(), f"grasp_sim-numba-{os.getuid()}.lock")
    with open(path, "a") as lock:
        if fcntl is not None:
            fcntl.flock(lock, fcntl.LOCK_EX)
        try:
            _call_every_signature()
        finally:
            if fcntl is not None:
                fcntl.flock(lock, fcntl.LOCK_UN)
    _compiled = True


def _call_every_signature() -> None:
    """Calls each kernel once with tiny arrays of the types the workspace passes."""
    f32 = np.zeros((12, 24), dtype=np.float32)
    u8 = np.zeros((12, 24), dtype=np.uint8)
    taps = np.zeros(8, dtype=np.float32)
    for src in (f32, u8):
        line_pass(src, 0, 0, ROWS, taps, 3, f32, 0, 1, 4, 4)
    plane_pass(u8, 0, 0, np.zeros((3, 3), dtype=np.float32), f32, 1, 1, 4, 4)
    kernels = np.zeros((2, 5, 5), dtype=np.float32)
    ring, h, tmp = np.zeros((2, 5, 24), np.float32), np.zeros((5, 24), np.float32), taps * 0
    out, bias = np.zeros((4, 4), dtype=np.float32), np.zeros(1, dtype=np.float32)
    window_step(SQUARE, f32, 0, 0, READY, taps, 1, f32, 0, 0, kernels, ring, h, tmp, out, 0, 1,
                bias, True)  # fmt: skip

"""Compiled 1-D and 2-D passes over the valid region (the responses the window steps read)."""

from __future__ import annotations

from numba import njit

from grasp_sim.vision._jit import _JIT, COLUMNS


@njit(**_JIT)  # not inlined: one copy of its loops serves every caller (compile time)
def _pass_row(a, ar, ac, mode, taps, n, j, tmp, width):
    """Row ``j`` of a 1-D pass over ``a`` (float32 or uint8) along columns (mode COLUMNS) or
    rows (ROWS), computed into ``tmp`` (float32): the second pass of a separable response
    over its first-pass map, or a first pass. ``taps`` has at least 7 entries."""
    t0, t1, t2, t3, t4, t5, t6 = taps[0], taps[1], taps[2], taps[3], taps[4], taps[5], taps[6]
    if mode == COLUMNS:
        r0 = a[ar + j, ac : ac + width]
        if n == 3:
            r1, r2 = a[ar + j + 1, ac : ac + width], a[ar + j + 2, ac : ac + width]
            for x in range(width):
                tmp[x] = t0 * r0[x] + t1 * r1[x] + t2 * r2[x]
        elif n == 5:
            r1, r2 = a[ar + j + 1, ac : ac + width], a[ar + j + 2, ac : ac + width]
            r3, r4 = a[ar + j + 3, ac : ac + width], a[ar + j + 4, ac : ac + width]
            for x in range(width):
                tmp[x] = (t0 * r0[x] + t1 * r1[x] + t2 * r2[x] + t3 * r3[x]
                          + t4 * r4[x])  # fmt: skip
        elif n == 7:
            r1, r2 = a[ar + j + 1, ac : ac + width], a[ar + j + 2, ac : ac + width]
            r3, r4 = a[ar + j + 3, ac : ac + width], a[ar + j + 4, ac : ac + width]
            r5, r6 = a[ar + j + 5, ac : ac + width], a[ar + j + 6, ac : ac + width]
            for x in range(width):
                tmp[x] = (t0 * r0[x] + t1 * r1[x] + t2 * r2[x] + t3 * r3[x]
                          + t4 * r4[x] + t5 * r5[x] + t6 * r6[x])  # fmt: skip
        else:
            for x in range(width):
                tmp[x] = t0 * r0[x]
            for i in range(1, n):
                r = a[ar + j + i, ac : ac + width]
                c = taps[i]
                for x in range(width):
                    tmp[x] += c * r[x]
    else:
        r = a[ar + j, ac : ac + width + n - 1]
        if n == 3:
            for x in range(width):
                tmp[x] = t0 * r[x] + t1 * r[x + 1] + t2 * r[x + 2]
        elif n == 5:
            for x in range(width):
                tmp[x] = (t0 * r[x] + t1 * r[x + 1] + t2 * r[x + 2]
                          + t3 * r[x + 3] + t4 * r[x + 4])  # fmt: skip
        elif n == 7:
            for x in range(width):
                tmp[x] = (t0 * r[x] + t1 * r[x + 1] + t2 * r[x + 2]
                          + t3 * r[x + 3] + t4 * r[x + 4] + t5 * r[x + 5]
                          + t6 * r[x + 6])  # fmt: skip
        else:
            for x in range(width):
                tmp[x] = t0 * r[x]
            for t in range(1, n):
                c = taps[t]
                for x in range(width):
                    tmp[x] += c * r[x + t]
    return tmp


@njit(**_JIT)
def line_pass(src, sr, sc, mode, taps, n, dst, dr, dc, rows, cols):
    """A 1-D correlation over the valid region: ``dst[dr + y, dc + x] = sum_t taps[t]
    src[sr + y + t, sc + x]`` (mode COLUMNS) or ``src[sr + y, sc + x + t]`` (ROWS), for
    ``y < rows, x < cols``.

    Why not cv2.filter2D: with a 1-D kernel OpenCV runs its general 2-D filter engine over
    the whole view, borders included. Measured on 104 x 644 floats, warm: 5 taps along rows
    19.4 -> 12.0 us, along columns 17.6 -> 15.3 us; the ``full`` map 6.99 -> 6.65 ms (minima).
    """
    for y in range(rows):
        _pass_row(src, sr, sc, mode, taps, n, y, dst[dr + y, dc : dc + cols], cols)


@njit(inline="always", **_JIT)
def _dot3(r, c, x):
    return c[0] * r[x] + c[1] * r[x + 1] + c[2] * r[x + 2]


@njit(inline="always", **_JIT)
def _dot5(r, c, x):
    return c[0] * r[x] + c[1] * r[x + 1] + c[2] * r[x + 2] + c[3] * r[x + 3] + c[4] * r[x + 4]


@njit(**_JIT)
def plane_pass(src, sr, sc, kernel, dst, dr, dc, rows, cols):
    """A 2-D correlation over the valid region: ``dst[dr + y, dc + x] = sum_(i, t)
    kernel[i, t] src[sr + y + i, sc + x + t]``, ``y < rows, x < cols``.

    Kernels of 3 or 5 rows and columns (the trimmed 2-D responses: Nevatia-Babu parts, the
    Laplacian) sum every tap in registers; others add one row pass a kernel row. Measured on
    100 x 644 outputs, warm: 5 x 3 taps 42 -> 23 us against cv2.filter2D (which also
    filters the view's borders).
    """
    kh, kw = kernel.shape
    if (kh == 3 or kh == 5) and (kw == 3 or kw == 5):
        k0, k1, k2, k3, k4 = kernel[0], kernel[1], kernel[2], kernel[kh - 2], kernel[kh - 1]
        for y in range(rows):
            d = dst[dr + y, dc : dc + cols]
            r0, r1 = src[sr + y, sc : sc + cols + kw - 1], src[sr + y + 1, sc : sc + cols + kw - 1]
            r2 = src[sr + y + 2, sc : sc + cols + kw - 1]
            r3 = src[sr + y + kh - 2, sc : sc + cols + kw - 1]  # rows 3 and 4 of five
            r4 = src[sr + y + kh - 1, sc : sc + cols + kw - 1]
            if kh == 3 and kw == 3:
                for x in range(cols):
                    d[x] = _dot3(r0, k0, x) + _dot3(r1, k1, x) + _dot3(r2, k2, x)
            elif kh == 3:
                for x in range(cols):
                    d[x] = _dot5(r0, k0, x) + _dot5(r1, k1, x) + _dot5(r2, k2, x)
            elif kw == 3:
                for x in range(cols):
                    d[x] = (_dot3(r0, k0, x) + _dot3(r1, k1, x) + _dot3(r2, k2, x)
                            + _dot3(r3, k3, x) + _dot3(r4, k4, x))  # fmt: skip
            else:
                for x in range(cols):
                    d[x] = (_dot5(r0, k0, x) + _dot5(r1, k1, x) + _dot5(r2, k2, x)
                            + _dot5(r3, k3, x) + _dot5(r4, k4, x))  # fmt: skip
        return
    for y in range(rows):
        d = dst[dr + y, dc : dc + cols]
        d[:] = 0.0
        for i in range(kh):
            r = src[sr + y + i, sc : sc + cols + kw - 1]
            c = kernel[i]
            for t in range(kw):
                ct = c[t]
                for x in range(cols):
                    d[x] += ct * r[x + t]

"""Compiling the dense map's kernels, once per process: every kernel signature the
workspace calls (``grasp_sim.compiled`` sets the code generation and holds the lock).

Nothing here runs at import: importing ``grasp_sim.vision`` leaves numba's and LLVM's
process-wide settings as they are until the first compiled dense map (or an explicit
``ensure_compiled()``) needs the kernels.
"""

from __future__ import annotations

from types import ModuleType

import numpy as np

from grasp_sim.compiled import compiled_module


def ensure_compiled() -> None:
    """Compiles, or loads from numba's disk cache, every kernel signature the dense map
    calls (once per process; see :func:`grasp_sim.compiled.compiled_module`)."""
    compiled_kernels()


def compiled_kernels() -> ModuleType:
    """The kernels module (``kernels``), compiled: the way the workspace reaches it."""
    return compiled_module("grasp_sim.vision.dense.kernels", call_every_signature)


def call_every_signature(kernels: ModuleType) -> None:
    """Calls each kernel of ``kernels`` once with tiny arrays of the types the workspace
    passes (float32 and uint8 sources, float32 scratch and output)."""
    f32 = np.zeros((12, 24), dtype=np.float32)
    u8 = np.zeros((12, 24), dtype=np.uint8)
    taps = np.zeros(8, dtype=np.float32)
    for src in (f32, u8):
        kernels.line_pass(src, 0, 0, kernels.ROWS, taps, 3, f32, 0, 1, 4, 4)
    kernels.plane_pass(u8, 0, 0, np.zeros((3, 3), dtype=np.float32), f32, 1, 1, 4, 4)
    ring, h = np.zeros((2, 5, 24), np.float32), np.zeros((5, 24), np.float32)
    step = kernels.WindowStepArgs(
        kind=kernels.SQUARE,
        a=f32,
        ar=0,
        ac=0,
        mode=kernels.READY,
        taps=taps,
        n=1,
        b=f32,
        br=0,
        bc=0,
        kernels=np.zeros((2, 5, 5), dtype=np.float32),
        ring=ring,
        h=h,
        tmp=taps * 0,
        out=np.zeros((4, 4), dtype=np.float32),
        top=0,
        rows=1,
        bias=np.zeros(1, dtype=np.float32),
        init=True,
    )
    kernels.window_step(*step)

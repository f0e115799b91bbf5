"""What the dense path's compiled kernels share: LLVM settings, numba options and the
modes of a 1-D pass (``_window``, ``_line``)."""

from __future__ import annotations

import llvmlite.binding as llvm
import numba

# How a step finds response ``a``: a ready map, or the first pass of a separable response
# whose second pass (along columns or rows) the step does itself; also the axis of a 1-D pass.
READY, COLUMNS, ROWS = 0, 1, 2


def _tune_llvm() -> None:
    """Code generation the column-sum loops need (both settings only widen what LLVM's loop
    vectorizer accepts; they apply to numba code compiled later in this process).

    * A column-sum loop writes ``window`` rows and reads ``window``; numba cannot mark array
      arguments as non-aliasing, so LLVM must check each pair at run time, and above 128
      checks it leaves the loop scalar (5x slower).
    * On CPUs with AVX-512, LLVM prefers 256-bit vectors (a downclocking guard for older
      chips); 512-bit vectors make these load-bound loops about 1.3x faster.
    """
    llvm.set_option("", "-vectorize-memory-check-threshold=256")
    features = llvm.get_host_cpu_features()
    if numba.config.CPU_FEATURES is None and features.get("avx512f", False):
        numba.config.CPU_FEATURES = features.flatten() + ",-prefer-256-bit"


_tune_llvm()

# fastmath: reassociation (vectorized sums) and contraction (FMAs) only, not "no NaN/inf", so
# a non-finite weight still gives a non-finite logit.
_JIT = {
    "cache": True,
    "fastmath": {"reassoc", "contract", "nsz"},
    "boundscheck": False,
    "nogil": True,
}

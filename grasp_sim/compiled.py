"""Compiling grasp_sim's numba kernels, once per process and safely across processes.

Two kernel modules use it: the dense map's (``grasp_sim.vision.dense.kernels``) and the
BarrettHand drive's (``grasp_sim.control.kernels``). Nothing here runs at import: numba's
and LLVM's process-wide settings stay as they are until a kernel module is first needed.
"""

from __future__ import annotations

import importlib
import os
import tempfile
from collections.abc import Callable
from contextlib import contextmanager
from types import ModuleType


def tune_codegen() -> None:
    """Sets the code generation the dense map's column-sum loops need, for numba code compiled
    later in this process (both settings only widen what LLVM's loop vectorizer accepts, so
    every kernel module sets them first: whichever compiles first builds the generator).

    * A column-sum loop writes ``window`` rows and reads ``window``; numba cannot mark array
      arguments as non-aliasing, so LLVM must check each pair at run time, and above 128
      checks it leaves the loop scalar: the threshold goes up to 256.
    * On CPUs with AVX-512, LLVM prefers 256-bit vectors (a downclocking guard for older
      chips); these load-bound loops run faster with 512-bit vectors, so the preference is
      turned off (``numba.config.CPU_FEATURES``, unless the user set it). This takes effect
      only if numba's code generator is built afterwards, which defining the kernels does.
    """
    import llvmlite.binding as llvm
    import numba

    llvm.set_option("", "-vectorize-memory-check-threshold=256")
    features = llvm.get_host_cpu_features()
    if numba.config.CPU_FEATURES is None and features.get("avx512f", False):
        numba.config.CPU_FEATURES = features.flatten() + ",-prefer-256-bit"


_ready: dict[str, ModuleType] = {}  # kernel modules this process has compiled (or loaded)


def compiled_module(name: str, warm_up: Callable[[ModuleType], None]) -> ModuleType:
    """The kernel module ``name``, every signature compiled or loaded from numba's disk
    cache (once per process, after :func:`tune_codegen`): ``warm_up(module)`` calls each
    kernel once with arguments of the types its callers pass.

    Why the lock: numba's cache is not safe for processes that compile different signatures
    of one function at the same time. Each picks the first free data file from the index it
    read, so two can pick the same one; the index written last then names a file holding the
    other signature's machine code, and a later load runs it on the wrong array types. With
    the lock, the first process compiles and saves everything, and the others wait and then
    load it.
    """
    module = _ready.get(name)
    if module is None:
        if not _ready:
            tune_codegen()
        module = importlib.import_module(name)  # after tune_codegen: see there
        with exclusive_lock():
            warm_up(module)
        _ready[name] = module
    return module


@contextmanager
def exclusive_lock():
    """Holds this user's numba lock file (no lock where fcntl is missing: not POSIX)."""
    try:
        import fcntl
    except ImportError:  # the race needs two processes compiling at once; rare off POSIX
        fcntl = None
    path = os.path.join(tempfile.gettempdir(), f"grasp_sim-numba-{os.getuid()}.lock")
    with open(path, "a") as lock:
        if fcntl is not None:
            fcntl.flock(lock, fcntl.LOCK_EX)
        try:
            yield
        finally:
            if fcntl is not None:
                fcntl.flock(lock, fcntl.LOCK_UN)

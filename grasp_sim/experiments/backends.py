"""Where trials run: a local process pool, or Ray (a local instance or a cluster).

Both backends call :func:`execute_trial` in their workers and yield one record per trial
as it finishes, in completion order. A trial that raises, hangs past its time limit or
kills its worker yields an error record (``failure="error"``, ``error`` = the reason) and
the others go on. Records do not depend on the backend: a trial's seed is fixed by the
plan, and each record goes through a JSON round trip in the worker.

This module is the backends' common interface; each lives in a module of its own:

- :mod:`~grasp_sim.experiments.worker`: what the workers run, and error records.
- :mod:`~grasp_sim.experiments.process_backend`: the local process pool (pebble).
- :mod:`~grasp_sim.experiments.ray_backend`: Ray actors.
"""

from __future__ import annotations

import os

from grasp_sim.experiments.process_backend import run_process
from grasp_sim.experiments.ray_backend import TrialWorker, import_ray, run_ray
from grasp_sim.experiments.worker import (
    WORKER_ENV,
    error_record,
    execute_trial,
    resolve_trial_fn,
)

__all__ = [
    "BACKENDS",
    "WORKER_ENV",
    "TrialWorker",
    "default_workers",
    "error_record",
    "execute_trial",
    "import_ray",
    "resolve_trial_fn",
    "run_process",
    "run_ray",
]

BACKENDS = ("process", "ray")


def default_workers() -> int:
    """One worker per core this process may run on."""
    if hasattr(os, "sched_getaffinity"):
        return max(1, len(os.sched_getaffinity(0)))
    return max(1, os.cpu_count() or 1)

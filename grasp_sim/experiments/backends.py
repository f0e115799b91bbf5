"""Where trials run: a local process pool, or Ray (a local instance or a cluster).

Both backends call :func:`execute_trial` in their workers and yield one record per trial
as it finishes, in completion order. A trial that raises, hangs past its time limit or
kills its worker yields an error record (``failure="error"``, ``error`` = the reason) and
the others go on. Records do not depend on the backend: a trial's seed is fixed by the
plan, and each record goes through a JSON round trip in the worker.
"""

from __future__ import annotations

import concurrent.futures
import contextlib
import importlib
import logging
import multiprocessing
import os
import signal
import sys
import time
from collections import deque
from collections.abc import Callable, Iterator, Mapping, Sequence
from typing import Any

from grasp_sim.exceptions import ConfigError
from grasp_sim.experiments.config import Trial
from grasp_sim.experiments.stats import ERROR, STAGES

BACKENDS = ("process", "ray")
# One BLAS/OpenMP thread a worker, and one software-rendering (Mesa llvmpipe) thread: the
# workers already fill the cores.
WORKER_ENV = {
    "OMP_NUM_THREADS": "1",
    "OPENBLAS_NUM_THREADS": "1",
    "MKL_NUM_THREADS": "1",
    "LP_NUM_THREADS": "1",
}
_RAY_POLL_S = 0.2  # how often the Ray loop looks for overdue trials

_trial_fns: dict[str, Callable[[dict], dict]] = {}


def default_workers() -> int:
    """One worker per core this process may run on."""
    if hasattr(os, "sched_getaffinity"):
        return max(1, len(os.sched_getaffinity(0)))
    return max(1, os.cpu_count() or 1)


def resolve_trial_fn(path: str) -> Callable[[dict], dict]:
    """Imports the trial callable ``"module:function"``.

    Raises:
        ConfigError: The module or function cannot be imported.
    """
    if path not in _trial_fns:
        module_name, _, attr = path.partition(":")
        try:
            fn = getattr(importlib.import_module(module_name), attr)
        except (ImportError, AttributeError) as exc:
            raise ConfigError(f"trial function {path!r} cannot be imported: {exc}") from None
        if not callable(fn):
            raise ConfigError(f"trial function {path!r} is not callable")
        _trial_fns[path] = fn
    return _trial_fns[path]


def error_record(trial: Trial, reason: str, elapsed_s: float | None = None) -> dict[str, Any]:
    """The record of a trial that ran to no outcome (DESIGN.md keys, ``failure="error"``)."""
    timings = dict.fromkeys(STAGES)
    timings["total_s"] = elapsed_s
    return {
        "object": trial.object,
        "features": trial.features,
        "seed": trial.seed,
        "trial": trial.index,
        "success": False,
        "failure": ERROR,
        "error": reason,
        "grasp_pixel": None,
        "grasp_point_world": None,
        "grasp_point_error_m": None,
        "lift_m": None,
        "timings": timings,
    }


def execute_trial(trial_fn: str, trial: Trial, settings: Mapping[str, Any]) -> dict[str, Any]:
    """Runs one trial in a worker and returns its record, an error record if it raises.

    The record gets the trial's index (``"trial"``) and is round-tripped through JSON, so
    what the log holds is exactly what every backend returns.
    """
    import json

    start = time.perf_counter()
    try:
        record = dict(resolve_trial_fn(trial_fn)(trial.payload(settings)))
        record["trial"] = trial.index
        record = json.loads(json.dumps(record, allow_nan=False))
    except Exception as exc:  # noqa: BLE001 - any failure of a trial is its record, not ours
        return error_record(trial, _describe(exc), time.perf_counter() - start)
    if (record.get("object"), record.get("features"), record.get("seed")) != (
        trial.object,
        trial.features,
        trial.seed,
    ):
        reason = "the record names another trial than the one run"
        return error_record(trial, reason, time.perf_counter() - start)
    return record


def run_process(
    trials: Sequence[Trial],
    *,
    trial_fn: str,
    settings: Mapping[str, Any],
    workers: int,
    timeout_s: float,
    output: str | os.PathLike | None = None,
) -> Iterator[dict[str, Any]]:
    """Runs trials on a local pool of ``workers`` processes; yields records as they finish.

    Pebble's pool, unlike the standard library's, kills and replaces one worker whose task
    runs past its timeout or dies, without breaking the rest of the pool. Workers are
    spawned, not forked: a forked MuJoCo/EGL context is not safe to use.

    Args:
        trials: The trials to run.
        trial_fn: The trial callable, ``"module:function"``.
        settings: The settings every trial gets.
        workers: Worker processes.
        timeout_s: Time limit of one trial, from when a worker takes it [s].
        output: A file the workers' stdout and stderr (warnings, simulator messages) are
            appended to, keeping the terminal to the progress bar; None keeps them.
    """
    from concurrent.futures.process import BrokenProcessPool

    from pebble import ProcessExpired, ProcessPool

    with _environ(WORKER_ENV):
        pool = ProcessPool(
            max_workers=workers,
            context=multiprocessing.get_context("spawn"),
            initializer=None if output is None else _redirect_output,
            initargs=() if output is None else (os.fspath(output),),
        )
        try:
            futures = {
                pool.schedule(execute_trial, args=(trial_fn, t, settings), timeout=timeout_s): t
                for t in trials
            }
            for future in concurrent.futures.as_completed(futures):
                trial = futures[future]
                try:
                    yield future.result()
                except concurrent.futures.TimeoutError:
                    yield error_record(trial, f"timed out after {timeout_s:g} s", timeout_s)
                except ProcessExpired as exc:
                    yield error_record(trial, f"worker died ({_exit_reason(exc.exitcode)})")
                except BrokenProcessPool as exc:
                    # Workers that die with no trial (at start-up, say): no trial is to blame,
                    # and logging every trial as an error would hide them from --resume.
                    raise RuntimeError(f"the worker pool broke down: {exc}") from exc
                except Exception as exc:  # noqa: BLE001 - e.g. an unpicklable result
                    yield error_record(trial, _describe(exc))
        finally:
            pool.stop()
            pool.join()


def run_ray(
    trials: Sequence[Trial],
    *,
    trial_fn: str,
    settings: Mapping[str, Any],
    workers: int | None,
    timeout_s: float,
    address: str | None = None,
) -> Iterator[dict[str, Any]]:
    """Runs trials on Ray actors, one trial at a time each; yields records as they finish.

    Long-lived actors, like the process pool's workers, pay their start-up and imports
    once, and a trial's time limit counts from when an idle actor takes it. An actor
    whose trial times out or that dies is killed and replaced.

    Args:
        trials, trial_fn, settings, timeout_s: As for :func:`run_process`.
        workers: Actors, hence trials in flight (default: the cluster's CPUs).
        address: A Ray cluster's address; None starts a local Ray with ``workers`` CPUs.
    """
    ray = import_ray()
    started_here = not ray.is_initialized()
    if started_here:
        _init_ray(ray, address, workers)
    actor_class = ray.remote(num_cpus=1, max_restarts=0, max_task_retries=0)(TrialWorker)
    actors: set[Any] = set()
    starting: dict[Any, Any] = {}  # ready() ref -> actor
    running: dict[Any, tuple[Any, Trial, float]] = {}  # run() ref -> (actor, trial, start)
    idle: list[Any] = []

    def spawn() -> None:
        actor = actor_class.remote(trial_fn)
        actors.add(actor)
        starting[actor.ready.remote()] = actor

    def retire(actor: Any) -> None:
        actors.discard(actor)
        ray.kill(actor, no_restart=True)

    try:
        slots = workers or max(1, int(ray.cluster_resources().get("CPU", 1)))
        for _ in range(min(slots, len(trials))):
            spawn()
        queue = deque(trials)
        settings = dict(settings)
        while queue or running:
            while queue and idle:
                actor, trial = idle.pop(), queue.popleft()
                running[actor.run.remote(trial, settings)] = (actor, trial, time.monotonic())
            refs = [*starting, *running]
            ready, _ = ray.wait(refs, num_returns=1, timeout=_RAY_POLL_S)
            if ready:  # take every finished one, so none is mistaken for overdue below
                ready, _ = ray.wait(refs, num_returns=len(refs), timeout=0)
            for ref in ready:
                if ref in starting:
                    actor = starting.pop(ref)
                    try:
                        ray.get(ref)
                    except ray.exceptions.RayError as exc:
                        raise RuntimeError(
                            f"a Ray worker failed to start: {_describe(exc)}"
                        ) from exc
                    idle.append(actor)
                    continue
                actor, trial, _ = running.pop(ref)
                try:
                    record = ray.get(ref)
                    idle.append(actor)
                except ray.exceptions.RayActorError:
                    record = error_record(trial, "worker died")
                    retire(actor)
                    spawn()
                yield record
            now = time.monotonic()
            for ref, (actor, trial, start) in list(running.items()):
                if now - start > timeout_s:
                    del running[ref]
                    retire(actor)
                    spawn()
                    yield error_record(trial, f"timed out after {timeout_s:g} s", timeout_s)
    finally:
        for actor in list(actors):
            retire(actor)
        if started_here:
            ray.shutdown()


class TrialWorker:
    """A Ray actor that runs trials with one trial callable (its imports paid once)."""

    def __init__(self, trial_fn: str):
        self._trial_fn = trial_fn

    def ready(self) -> bool:
        """Imports the trial callable; returns once the actor can take trials."""
        resolve_trial_fn(self._trial_fn)
        return True

    def run(self, trial: Trial, settings: Mapping[str, Any]) -> dict[str, Any]:
        """Runs one trial (see :func:`execute_trial`)."""
        return execute_trial(self._trial_fn, trial, settings)


def _init_ray(ray: Any, address: str | None, workers: int | None) -> None:
    env = dict(WORKER_ENV)
    if address is None:
        # A local Ray's workers must import what this process imports (a test's trial
        # module, say); a cluster's must bring their own.
        env["PYTHONPATH"] = os.pathsep.join(_extra_sys_path())
    try:
        ray.init(
            address=address,
            num_cpus=workers if address is None else None,
            include_dashboard=False,
            log_to_driver=False,
            logging_level=logging.ERROR,
            runtime_env={"env_vars": env},
        )
    except (ConnectionError, ValueError, RuntimeError) as exc:
        where = f"the Ray cluster at {address!r}" if address else "a local Ray"
        raise ConfigError(f"cannot start or reach {where}: {_describe(exc)}") from None


def import_ray() -> Any:
    """Imports Ray, the optional extra of the ``ray`` backend.

    Raises:
        ConfigError: Ray is not installed.
    """
    try:
        import ray
    except ImportError:
        raise ConfigError(
            "the ray backend needs Ray: pip install 'grasp-sim[ray]' (or use --backend process)"
        ) from None
    return ray


def _describe(exc: BaseException) -> str:
    lines = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {lines[-1] if lines else ''}".rstrip(": ")


def _exit_reason(exitcode: int | None) -> str:
    if exitcode is not None and exitcode < 0:
        with contextlib.suppress(ValueError):
            return f"killed by {signal.Signals(-exitcode).name}"
    return f"exit code {exitcode}"


def _extra_sys_path() -> list[str]:
    # The entries a fresh interpreter of this environment would not have on its own.
    prefixes = {sys.prefix, sys.base_prefix, sys.exec_prefix}
    return [
        p
        for p in sys.path
        if p and os.path.isdir(p) and not any(p.startswith(pre) for pre in prefixes)
    ]


def _redirect_output(path: str) -> None:
    # At the file-descriptor level, so C libraries' messages (MuJoCo, EGL) follow too.
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_APPEND, 0o644)
    os.dup2(fd, 1)
    os.dup2(fd, 2)
    os.close(fd)


@contextlib.contextmanager
def _environ(values: Mapping[str, str]) -> Iterator[None]:
    """Sets environment variables (unless set already) for the workers started inside."""
    added = {k: v for k, v in values.items() if k not in os.environ}
    os.environ.update(added)
    try:
        yield
    finally:
        for key in added:
            os.environ.pop(key, None)

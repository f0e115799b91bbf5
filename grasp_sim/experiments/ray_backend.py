"""The ``ray`` backend: trials on long-lived Ray actors, on a local Ray or a cluster."""

from __future__ import annotations

import logging
import os
import sys
import time
from collections import deque
from collections.abc import Iterator, Mapping, Sequence
from typing import Any

from grasp_sim.exceptions import ConfigError
from grasp_sim.experiments.grid import Trial
from grasp_sim.experiments.worker import (
    WORKER_ENV,
    describe_error,
    error_record,
    execute_trial,
    resolve_trial_fn,
)

_RAY_POLL_S = 0.2  # how often the Ray loop looks for overdue trials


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
        init_ray(ray, address, workers)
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
                            f"a Ray worker failed to start: {describe_error(exc)}"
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


def init_ray(ray: Any, address: str | None, workers: int | None) -> None:
    """Starts a local Ray with ``workers`` CPUs (``address`` None) or joins a cluster, its
    workers single-threaded (``WORKER_ENV``) and quiet.

    Raises:
        ConfigError: Ray cannot be started or the cluster cannot be reached.
    """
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
        raise ConfigError(f"cannot start or reach {where}: {describe_error(exc)}") from None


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


def _extra_sys_path() -> list[str]:
    # The entries a fresh interpreter of this environment would not have on its own.
    prefixes = {sys.prefix, sys.base_prefix, sys.exec_prefix}
    return [
        p
        for p in sys.path
        if p and os.path.isdir(p) and not any(p.startswith(pre) for pre in prefixes)
    ]

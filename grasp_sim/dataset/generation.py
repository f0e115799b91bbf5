"""Rendering a dataset into a folder: the resumable run and its parallel workers.

Workers are spawned processes; they import this module and run :func:`render_job`.
"""

from __future__ import annotations

import json
import multiprocessing
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path

import numpy as np

from grasp_sim.dataset.labels import HUMAN, LabelSpec
from grasp_sim.dataset.plan import DatasetSpec, Job, jobs, plan
from grasp_sim.dataset.reader import Dataset, load_dataset
from grasp_sim.dataset.render import render_sample
from grasp_sim.dataset.storage import (
    MANIFEST_FILE,
    check_rows,
    exclusive,
    file_names,
    finished_rows,
    labels_name,
    prepare_folder,
    remove_partial_files,
    write_header,
    write_manifest,
)
from grasp_sim.exceptions import OutputDirError
from grasp_sim.jsonio import dumps_strict
from grasp_sim.media import encode_png, ensure_parent, write_atomic
from grasp_sim.world import layout
from grasp_sim.world.camera_model import DEFAULT_PRESET

ProgressFn = Callable[[int, int], None]


def generate(
    out_dir: str | Path,
    *,
    split: str = "synthetic",
    per_class: int | None = None,
    paper: bool = False,
    seed: int = 0,
    workers: int = 1,
    classes: Sequence[str] | None = None,
    width: int = layout.IMAGE_WIDTH,
    height: int = layout.IMAGE_HEIGHT,
    progress: ProgressFn | None = None,
    perception: str = DEFAULT_PRESET,
    labels: LabelSpec = HUMAN,
    backend: str = "process",
    address: str | None = None,
) -> Dataset:
    """Renders a dataset into ``out_dir``, resuming a previous run of the same arguments.

    Args:
        out_dir: Output folder: new, empty, or holding this same dataset (resumed).
        split, per_class, paper, seed, classes, width, height, perception, labels: See
            :func:`plan`.
        workers: Rendering processes (1 renders in this process), or with the ``ray``
            backend the images in flight on Ray.
        backend: ``process`` (this machine's processes) or ``ray`` (Ray tasks on a local
            Ray with ``workers`` CPUs, or on the cluster at ``address``; a task hands its
            files back and this process writes them, so the cluster needs no shared
            folder). The images are the same either way.
        address: A Ray cluster's address (``ray`` backend); None starts a local Ray.
        progress: Called as ``progress(done, total)`` after each image (and once at start).

    Returns:
        The finished dataset.

    Raises:
        UnknownNameError, GraspSimError: bad arguments (see :func:`plan`).
        OutputDirError: ``out_dir`` is unwritable or holds other files.
        DatasetError: ``out_dir`` holds a different dataset (nothing is overwritten).
    """
    if backend not in ("process", "ray"):
        raise ValueError(f"backend must be 'process' or 'ray', got {backend!r}")
    spec = plan(
        split, per_class=per_class, paper=paper, seed=seed, classes=classes,
        width=width, height=height, perception=perception, labels=labels,
    )  # fmt: skip
    out = Path(out_dir)
    prepare_folder(out, spec)
    with exclusive(out):
        remove_partial_files(out)
        # The manifest is the record of what is finished; the header only a summary.
        rows = finished_rows(out)
        check_rows(out, rows, spec.labels.identity())
        write_manifest(out, rows)  # drops torn lines and rows whose files are gone
        write_header(out, spec, rows)
        todo = [job for job in jobs(spec) if job.index not in rows]
        if progress:
            progress(len(rows), spec.size)
        with open(out / MANIFEST_FILE, "a") as log:
            if backend == "ray":
                rendered = _render_ray(todo, spec, out, workers, address)
            else:
                rendered = _render_all(todo, spec, out, workers)
            for row in rendered:
                rows[row["index"]] = row
                log.write(json.dumps(row, sort_keys=True) + "\n")
                log.flush()
                if progress:
                    progress(len(rows), spec.size)
        write_manifest(out, rows)
        write_header(out, spec, rows)
    return load_dataset(out)


def _render_all(todo: list[Job], spec: DatasetSpec, out: Path, workers: int) -> Iterator[dict]:
    """Renders the jobs, yielding manifest rows as images finish (any order)."""
    if not todo:
        return
    args = [(job, spec, str(out)) for job in todo]
    if workers <= 1:
        for a in args:
            yield render_job(a)
        return
    # spawn: each worker starts clean and makes its own EGL context (a forked GL
    # context is not usable in the child).
    ctx = multiprocessing.get_context("spawn")
    with ctx.Pool(min(workers, len(todo))) as pool:
        yield from pool.imap_unordered(render_job, args, chunksize=1)


def _render_ray(
    todo: list[Job], spec: DatasetSpec, out: Path, workers: int, address: str | None
) -> Iterator[dict]:
    """Renders the jobs as Ray tasks, ``workers`` in flight; writes each image's files
    here as its task finishes and yields its manifest row (any order)."""
    from collections import deque

    if not todo:
        return
    from grasp_sim.experiments.ray_backend import import_ray, init_ray

    ray = import_ray()
    started_here = not ray.is_initialized()
    if started_here:
        init_ray(ray, address, workers)
    task = ray.remote(num_cpus=1, max_retries=0)(render_files)
    queue, running = deque(todo), {}
    try:
        while queue or running:
            while queue and len(running) < max(1, workers):
                job = queue.popleft()
                running[task.remote(job, spec)] = job
            done, _ = ray.wait(list(running), num_returns=1)
            for ref in done:
                del running[ref]
                row, files = ray.get(ref)
                write_files(out, files)
                yield row
    finally:
        if started_here:
            ray.shutdown()


def render_job(args: tuple[Job, DatasetSpec, str]) -> dict:
    """Renders one image, writes its files, returns its manifest row (worker side)."""
    job, spec, out = args
    row, files = render_files(job, spec)
    write_files(Path(out), files)
    return row


def render_files(job: Job, spec: DatasetSpec) -> tuple[dict, dict[str, bytes]]:
    """Renders one image: its manifest row and its files' contents (three PNGs, and the
    physical labels' JSON) by name relative to the dataset folder, so that a worker which
    shares no folder with the run (a Ray cluster's) can hand them back."""
    sample = render_sample(job.cls, np.random.default_rng(job.seed), spec)
    names = file_names(job.index)
    files = {
        names["image"]: encode_png(sample.rgb),
        names["mask"]: encode_png(sample.grasp_mask),
        names["object_mask"]: encode_png(sample.object_mask),
    }
    row = {"index": job.index, "class": job.cls, "seed": job.seed, **names, **sample.meta}
    if sample.labels is not None:
        name, fields = labels_name(job.index), physical_fields(sample.labels)
        files[name] = (dumps_strict(sample.labels) + "\n").encode()
        row.update({"labels": name, **fields})
    return row, files


def write_files(root: Path, files: dict[str, bytes]) -> None:
    """Writes an image's files under ``root`` (each atomically, folders created).

    Raises:
        OutputDirError: A file cannot be written.
    """
    for name, data in files.items():
        path = root / name
        try:
            ensure_parent(path)
            write_atomic(path, data)
        except OSError as exc:
            raise OutputDirError(f"cannot write {path} ({exc.strerror or exc})") from None


def physical_fields(labels: dict) -> dict:
    """The manifest fields of an image's physical labels (what they are of, how many)."""
    return {
        "label_kind": labels["kind"],
        "protocol": labels["protocol"],
        "criterion": labels["criterion"],
        "hand": labels["hand"],
        "candidates": len(labels["success"]),
        "holds": int(sum(labels["success"])),
    }

"""The on-disk format of a dataset folder: file names, header, manifest, locking.

Everything here writes through a temporary name and a rename (``media.write_atomic``), so
a reader (or a resumed run) sees whole files or none.
"""

from __future__ import annotations

import json
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from grasp_sim import folder_lock
from grasp_sim.dataset.plan import DatasetSpec
from grasp_sim.exceptions import DatasetError, OutputDirError
from grasp_sim.media import TMP_SUFFIX, write_atomic

FORMAT = "grasp_sim.dataset"
VERSION = 1
HEADER_FILE = "dataset.json"
MANIFEST_FILE = "manifest.jsonl"
SUBDIRS = {"image": "images", "mask": "masks", "object_mask": "objects"}
LABELS_SUBDIR = "labels"  # labels/NNNNN.json: an image's physical labels (its manifest "labels")
LOCK_FILE = folder_lock.LOCK_FILE


def file_names(index: int) -> dict[str, str]:
    """Relative paths of an image's files: {"image", "mask", "object_mask"}."""
    return {key: f"{sub}/{index:05d}.png" for key, sub in SUBDIRS.items()}


def labels_name(index: int) -> str:
    """Relative path of an image's physical labels."""
    return f"{LABELS_SUBDIR}/{index:05d}.json"


def identity(spec: DatasetSpec) -> dict:
    """The header fields two runs must share to be the same dataset."""
    return {
        "format": FORMAT,
        "version": VERSION,
        "split": spec.split,
        "seed": spec.seed,
        "counts": dict(spec.counts),
        "image_size": [spec.width, spec.height],
        "perception": spec.perception,
        "labels": spec.labels.identity(),
    }


# Identity fields added later, and the value a header without them had.
IDENTITY_DEFAULTS = {"perception": "ideal", "labels": {"kind": "human"}}


def prepare_folder(out: Path, spec: DatasetSpec) -> None:
    """Checks that ``out`` is new, empty or this very dataset, and makes its folders.

    Raises:
        OutputDirError: ``out`` is a file, holds other files, or cannot be written.
        DatasetError: ``out`` holds another dataset, or an unreadable header.
    """
    if out.exists() and not out.is_dir():
        raise OutputDirError(f"{out} exists and is not a folder")
    header_path = out / HEADER_FILE
    if header_path.exists():
        try:
            old = json.loads(header_path.read_text())
        except (OSError, ValueError) as exc:
            raise DatasetError(f"{header_path} is unreadable ({exc}); not overwriting") from exc
        mine = identity(spec)
        theirs = {k: old.get(k, IDENTITY_DEFAULTS.get(k)) for k in mine}
        check_labels(out, theirs["labels"], mine["labels"])
        if theirs != mine:
            diff = ", ".join(f"{k}={theirs[k]!r}" for k in mine if theirs[k] != mine[k])
            raise DatasetError(
                f"{out} holds another dataset ({diff}); use another --out or the same arguments"
            )
    elif out.exists() and any(out.iterdir()):
        raise OutputDirError(f"{out} is not empty and holds no grasp_sim dataset; not writing")
    try:
        out.mkdir(parents=True, exist_ok=True)
        for sub in (*SUBDIRS.values(), *([LABELS_SUBDIR] if spec.labels.physical else [])):
            (out / sub).mkdir(exist_ok=True)
        probe = out / (".write-probe" + TMP_SUFFIX)
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as exc:
        raise OutputDirError(f"cannot write to {out}: {exc.strerror or exc}") from exc


def check_labels(out: Path, theirs: dict, mine: dict) -> None:
    """Refuses a second label kind, protocol or criterion in one dataset.

    Raises:
        DatasetError: ``theirs`` (the folder's) and ``mine`` differ in one of them.
    """
    keys = ("kind", "protocol", "criterion", "hand")
    diff = [k for k in keys if theirs.get(k) != mine.get(k)]
    if diff:
        have = ", ".join(f"{k}={theirs.get(k)!r}" for k in diff)
        want = ", ".join(f"{k}={mine.get(k)!r}" for k in diff)
        raise DatasetError(
            f"{out} holds labels with {have}, not {want}: one dataset holds one label kind"
            " and one protocol; use another --out"
        )


def check_rows(out: Path, rows: dict[int, dict], labels: dict) -> None:
    """Refuses manifest rows labelled with another kind or protocol than the header's.

    Raises:
        DatasetError: A row's ``label_kind``/``protocol``/``criterion`` differ.
    """
    for i, row in rows.items():
        theirs = {
            "kind": row.get("label_kind", "human"),
            "protocol": row.get("protocol"),
            "criterion": row.get("criterion"),
            "hand": row.get("hand"),
        }
        mine = {k: labels.get(k) for k in theirs}
        if theirs != mine:
            raise DatasetError(
                f"{out}: image {i} of the manifest is labelled {theirs}, the dataset {mine}:"
                " one dataset holds one label kind and one protocol"
            )


@contextmanager
def exclusive(out: Path) -> Iterator[None]:
    """Holds an exclusive lock on the folder for one run (:func:`grasp_sim.folder_lock.exclusive`).

    Raises:
        DatasetError: Another run holds the lock.
    """
    with folder_lock.exclusive(out, DatasetError):
        yield


def remove_partial_files(out: Path) -> int:
    """Deletes temporary files an interrupted run left behind; returns how many."""
    count = 0
    for folder in (out, *(out / sub for sub in (*SUBDIRS.values(), LABELS_SUBDIR))):
        for tmp in folder.glob("*" + TMP_SUFFIX):
            tmp.unlink()
            count += 1
    return count


def finished_rows(out: Path) -> dict[int, dict]:
    """Manifest rows whose files are all present, by index (a torn last line is dropped)."""
    path = out / MANIFEST_FILE
    rows: dict[int, dict] = {}
    if not path.exists():
        return rows
    for line in path.read_text().splitlines():
        try:
            row = json.loads(line)
        except ValueError:
            continue  # the line an interrupted append left half-written
        keys = (*SUBDIRS, *(["labels"] if "labels" in row else []))
        if all((out / row[key]).is_file() for key in keys):
            rows[int(row["index"])] = row
    return rows


def write_manifest(out: Path, rows: dict[int, dict]) -> None:
    """Rewrites the manifest with ``rows``, in index order."""
    text = "".join(json.dumps(rows[i], sort_keys=True) + "\n" for i in sorted(rows))
    write_atomic(out / MANIFEST_FILE, text.encode())


def write_header(out: Path, spec: DatasetSpec, rows: dict[int, dict]) -> None:
    """Writes the header: the dataset's identity and how many of its images are done."""
    from grasp_sim import VERSION

    header = {
        **identity(spec),
        "size": spec.size,
        "done": len(rows),
        "complete": len(rows) == spec.size,
        "generator": f"grasp_sim {VERSION}",
    }
    write_atomic(out / HEADER_FILE, (json.dumps(header, indent=2) + "\n").encode())

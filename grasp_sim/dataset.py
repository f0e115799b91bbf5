"""Labelled grasp-point images rendered in the simulator: generate, resume, reload.

A dataset folder holds ``dataset.json`` (the header: what was asked for and how far it
got), ``manifest.jsonl`` (one JSON object per finished image) and three PNGs per image:
``images/NNNNN.png`` (RGB), ``masks/NNNNN.png`` (good grasping points, 0/255) and
``objects/NNNNN.png`` (the object's silhouette, 0/255).

Every image has its own seed drawn from the dataset seed and its index, so an image
does not depend on the number of workers or on which images were already there; the
same arguments give the same images. Files are written to a temporary name and
renamed, so an interrupted run leaves whole images or none, and re-running with the
same arguments renders only what is missing.
"""

from __future__ import annotations

import fcntl
import hashlib
import json
import multiprocessing
import os
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, replace
from functools import cached_property
from pathlib import Path

import cv2
import numpy as np

from grasp_sim.exceptions import DatasetError, GraspSimError, OutputDirError, UnknownNameError
from grasp_sim.world import layout

FORMAT = "grasp_sim.dataset"
VERSION = 1
HEADER_FILE = "dataset.json"
MANIFEST_FILE = "manifest.jsonl"
SUBDIRS = {"image": "images", "mask": "masks", "object_mask": "objects"}
SPLITS = ("synthetic", "novel")
NOVEL_PER_CLASS = 30  # paper V.A: 30 images of each novel object
TMP_SUFFIX = ".tmp"
LOCK_FILE = ".lock"

# Paper V.A: 13,247 images over nine classes, each class between 120 and 2001 images.
# The paper gives only the total and the range; this split of it is our choice.
PAPER_COUNTS = {
    "mug": 2001,
    "cereal_bowl": 1950,
    "tea_cup": 1800,
    "eraser": 1700,
    "stapler": 1650,
    "martini_glass": 1600,
    "pencil": 1500,
    "two_mugs": 926,
    "two_tea_cups": 120,
}
assert sum(PAPER_COUNTS.values()) == 13247

# Synthetic images: the head jittered around its fixed pose (the view changes from image to
# image, the 66 deg lens and 640x480 stay the episode's), the object scaled within a
# plausible spread of real household sizes.
SYNTHETIC_CAMERA_JITTER_M = 0.06  # [m] per axis; the object stays in view
SYNTHETIC_CAMERA_JITTER_DEG = 6.0  # [deg]
SCALE_RANGE = (0.85, 1.15)  # object scale factor, uniform
MIN_GRASP_PIXELS = 20  # [px at 640x480] an image must show this much of the grasp region
MAX_ATTEMPTS = 20  # redraws of a pose whose grasp region is hidden (e.g. a handle behind)


@dataclass(frozen=True)
class DatasetSpec:
    """What a dataset is: everything that decides its images.

    Attributes:
        split: "synthetic" (training classes, jittered camera) or "novel" (novel objects
            from the robot's left camera).
        seed: Dataset seed.
        counts: (class, number of images) pairs, in index order.
        width, height: Image size [px]; the episode's 640x480 unless a test asks smaller.
    """

    split: str
    seed: int
    counts: tuple[tuple[str, int], ...]
    width: int = layout.IMAGE_WIDTH
    height: int = layout.IMAGE_HEIGHT

    @property
    def size(self) -> int:
        """Total number of images."""
        return sum(n for _, n in self.counts)

    def identity(self) -> dict:
        """The header fields two runs must share to be the same dataset."""
        return {
            "format": FORMAT,
            "version": VERSION,
            "split": self.split,
            "seed": self.seed,
            "counts": dict(self.counts),
            "image_size": [self.width, self.height],
        }


@dataclass(frozen=True)
class Job:
    """One image to render: its index, class and own seed."""

    index: int
    cls: str
    seed: int


def plan(
    split: str = "synthetic",
    *,
    per_class: int | None = None,
    paper: bool = False,
    seed: int = 0,
    classes: Sequence[str] | None = None,
    width: int = layout.IMAGE_WIDTH,
    height: int = layout.IMAGE_HEIGHT,
) -> DatasetSpec:
    """Checks the arguments of a dataset and fixes its contents.

    Args:
        split: "synthetic" or "novel".
        per_class: Images per class (default 30, the novel split's size). Excludes ``paper``.
        paper: The paper's synthetic set (13,247 images, PAPER_COUNTS).
        seed: Dataset seed.
        classes: Restrict to these classes (object names); default all of the split's.
        width, height: Image size [px].

    Raises:
        UnknownNameError: an unknown split or class.
        GraspSimError: contradictory or out-of-range sizes.
    """
    from grasp_sim.world.objects import OBJECTS

    if split not in SPLITS:
        raise UnknownNameError("split", split, SPLITS)
    kind = "training" if split == "synthetic" else "novel"
    known = [name for name, spec in OBJECTS.items() if spec.cls == kind]
    chosen = list(classes) if classes else known
    for name in chosen:
        if name not in known:
            raise UnknownNameError(f"{split} class", name, known)
    if paper and per_class is not None:
        raise GraspSimError("give either --per-class or --paper, not both")
    if paper:
        if split != "synthetic":
            raise GraspSimError("--paper is the synthetic set; the novel split has 30 a class")
        counts = tuple((c, PAPER_COUNTS[c]) for c in chosen)
    else:
        n = per_class if per_class is not None else NOVEL_PER_CLASS
        if n < 1:
            raise GraspSimError(f"--per-class must be at least 1, got {n}")
        counts = tuple((c, int(n)) for c in chosen)
    if width < 32 or height < 32:
        raise GraspSimError(f"image size must be at least 32x32, got {width}x{height}")
    return DatasetSpec(split, int(seed), counts, int(width), int(height))


def jobs(spec: DatasetSpec) -> list[Job]:
    """The images of a dataset in index order, each with its own seed."""
    out, index = [], 0
    split_id = SPLITS.index(spec.split)
    for cls, n in spec.counts:
        for _ in range(n):
            seq = np.random.SeedSequence([spec.seed, split_id, index])
            out.append(Job(index, cls, int(seq.generate_state(1)[0])))
            index += 1
    return out


def file_names(index: int) -> dict[str, str]:
    """Relative paths of an image's files: {"image", "mask", "object_mask"}."""
    return {key: f"{sub}/{index:05d}.png" for key, sub in SUBDIRS.items()}


# --- atomic file writes -------------------------------------------------------------


def write_atomic(path: Path, data: bytes) -> None:
    """Writes ``data`` to ``path`` through a temporary file and a rename."""
    tmp = path.with_name(path.name + TMP_SUFFIX)
    with open(tmp, "wb") as fh:
        fh.write(data)
    os.replace(tmp, path)


def write_png(path: Path, image: np.ndarray) -> None:
    """Writes an RGB (H, W, 3) or grey/bool (H, W) image as PNG, atomically."""
    if image.dtype == bool:
        image = image.astype(np.uint8) * 255
    elif image.ndim == 3:
        image = cv2.cvtColor(image, cv2.COLOR_RGB2BGR)
    ok, buf = cv2.imencode(".png", image)
    if not ok:
        raise RuntimeError(f"PNG encoding failed for {path}")
    write_atomic(path, buf.tobytes())


def _write_json(path: Path, obj: dict) -> None:
    write_atomic(path, (json.dumps(obj, indent=2) + "\n").encode())


# --- the output folder ----------------------------------------------------------------


def _prepare(out: Path, spec: DatasetSpec) -> None:
    """Checks that ``out`` is new, empty or this very dataset, and makes its folders."""
    if out.exists() and not out.is_dir():
        raise OutputDirError(f"{out} exists and is not a folder")
    header_path = out / HEADER_FILE
    if header_path.exists():
        try:
            old = json.loads(header_path.read_text())
        except (OSError, ValueError) as exc:
            raise DatasetError(f"{header_path} is unreadable ({exc}); not overwriting") from exc
        mine = spec.identity()
        theirs = {k: old.get(k) for k in mine}
        if theirs != mine:
            diff = ", ".join(f"{k}={theirs[k]!r}" for k in mine if theirs[k] != mine[k])
            raise DatasetError(
                f"{out} holds another dataset ({diff}); use another --out or the same arguments"
            )
    elif out.exists() and any(out.iterdir()):
        raise OutputDirError(f"{out} is not empty and holds no grasp_sim dataset; not writing")
    try:
        out.mkdir(parents=True, exist_ok=True)
        for sub in SUBDIRS.values():
            (out / sub).mkdir(exist_ok=True)
        probe = out / (".write-probe" + TMP_SUFFIX)
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as exc:
        raise OutputDirError(f"cannot write to {out}: {exc.strerror or exc}") from exc


@contextmanager
def _exclusive(out: Path) -> Iterator[None]:
    """Holds an exclusive lock on the folder for one run (released even by a killed process:
    flock locks die with their file descriptor)."""
    fh = open(out / LOCK_FILE, "w")
    try:
        fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        fh.close()
        raise DatasetError(
            f"another run is writing to {out}; wait for it to finish or use another --out"
        ) from None
    try:
        yield
    finally:
        fh.close()


def _remove_partial_files(out: Path) -> int:
    """Deletes temporary files an interrupted run left behind; returns how many."""
    count = 0
    for folder in (out, *(out / sub for sub in SUBDIRS.values())):
        for tmp in folder.glob("*" + TMP_SUFFIX):
            tmp.unlink()
            count += 1
    return count


def _finished_rows(out: Path) -> dict[int, dict]:
    """Manifest rows whose files are all present (a torn last line is dropped)."""
    path = out / MANIFEST_FILE
    rows: dict[int, dict] = {}
    if not path.exists():
        return rows
    for line in path.read_text().splitlines():
        try:
            row = json.loads(line)
        except ValueError:
            continue  # the line an interrupted append left half-written
        if all((out / row[key]).is_file() for key in SUBDIRS):
            rows[int(row["index"])] = row
    return rows


def _write_manifest(out: Path, rows: dict[int, dict]) -> None:
    text = "".join(json.dumps(rows[i], sort_keys=True) + "\n" for i in sorted(rows))
    write_atomic(out / MANIFEST_FILE, text.encode())


# --- generation -----------------------------------------------------------------------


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
) -> Dataset:
    """Renders a dataset into ``out_dir``, resuming a previous run of the same arguments.

    Args:
        out_dir: Output folder: new, empty, or holding this same dataset (resumed).
        split, per_class, paper, seed, classes, width, height: See :func:`plan`.
        workers: Rendering processes (1 renders in this process).
        progress: Called as ``progress(done, total)`` after each image (and once at start).

    Returns:
        The finished dataset.

    Raises:
        UnknownNameError, GraspSimError: bad arguments (see :func:`plan`).
        OutputDirError: ``out_dir`` is unwritable or holds other files.
        DatasetError: ``out_dir`` holds a different dataset (nothing is overwritten).
    """
    spec = plan(
        split, per_class=per_class, paper=paper, seed=seed, classes=classes,
        width=width, height=height,
    )  # fmt: skip
    out = Path(out_dir)
    _prepare(out, spec)
    with _exclusive(out):
        _remove_partial_files(out)
        # The manifest is the record of what is finished; the header only a summary.
        rows = _finished_rows(out)
        _write_manifest(out, rows)  # drops torn lines and rows whose files are gone
        _write_json(out / HEADER_FILE, _header(spec, rows))
        todo = [job for job in jobs(spec) if job.index not in rows]
        if progress:
            progress(len(rows), spec.size)
        with open(out / MANIFEST_FILE, "a") as log:
            for row in _render_all(todo, spec, out, workers):
                rows[row["index"]] = row
                log.write(json.dumps(row, sort_keys=True) + "\n")
                log.flush()
                if progress:
                    progress(len(rows), spec.size)
        _write_manifest(out, rows)
        _write_json(out / HEADER_FILE, _header(spec, rows))
    return load_dataset(out)


def _header(spec: DatasetSpec, rows: dict[int, dict]) -> dict:
    from grasp_sim import __version__

    return {
        **spec.identity(),
        "size": spec.size,
        "done": len(rows),
        "complete": len(rows) == spec.size,
        "generator": f"grasp_sim {__version__}",
    }


def _render_all(todo: list[Job], spec: DatasetSpec, out: Path, workers: int) -> Iterator[dict]:
    """Renders the jobs, yielding manifest rows as images finish (any order)."""
    if not todo:
        return
    args = [(job, spec, str(out)) for job in todo]
    if workers <= 1:
        for a in args:
            yield _render_job(a)
        return
    # spawn: each worker starts clean and makes its own EGL context (a forked GL
    # context is not usable in the child).
    ctx = multiprocessing.get_context("spawn")
    with ctx.Pool(min(workers, len(todo))) as pool:
        yield from pool.imap_unordered(_render_job, args, chunksize=1)


def _render_job(args: tuple[Job, DatasetSpec, str]) -> dict:
    """Renders one image, writes its three PNGs, returns its manifest row (worker side)."""
    job, spec, out = args
    sample = render_sample(job.cls, np.random.default_rng(job.seed), spec)
    names = file_names(job.index)
    root = Path(out)
    write_png(root / names["image"], sample.rgb)
    write_png(root / names["mask"], sample.grasp_mask)
    write_png(root / names["object_mask"], sample.object_mask)
    return {"index": job.index, "class": job.cls, "seed": job.seed, **names, **sample.meta}


@dataclass(frozen=True)
class Sample:
    """One rendered training image.

    Attributes:
        rgb: Left image (H, W, 3) uint8.
        grasp_mask: Good grasping points (H, W) bool.
        object_mask: The object's silhouette (H, W) bool.
        meta: JSON-ready description (object, scale, camera, lighting, object pose).
    """

    rgb: np.ndarray
    grasp_mask: np.ndarray
    object_mask: np.ndarray
    meta: dict


def scene_settings(spec: DatasetSpec):
    """The world's SceneSettings for a split: jittered head (synthetic) or the robot's own
    left camera with the arm in the scene (novel)."""
    from grasp_sim.world.scene import SceneSettings

    if spec.split == "synthetic":
        return SceneSettings(
            width=spec.width,
            height=spec.height,
            camera_jitter_m=SYNTHETIC_CAMERA_JITTER_M,
            camera_jitter_deg=SYNTHETIC_CAMERA_JITTER_DEG,
        )
    return SceneSettings(with_robot=True, width=spec.width, height=spec.height)


def render_sample(cls: str, rng: np.random.Generator, spec: DatasetSpec) -> Sample:
    """Renders one image of ``cls`` with everything drawn from ``rng``.

    Draws, in order: the scale (synthetic only), then the scene (build_scene: pose, camera
    jitter, lighting, colours); a scene whose grasp region is hidden or tiny is redrawn
    from the same generator, so the result still depends on the seed alone.
    """
    from grasp_sim.world.objects import get_object
    from grasp_sim.world.scene import build_scene

    base = get_object(cls)
    settings = scene_settings(spec)
    min_pixels = max(3, round(MIN_GRASP_PIXELS * spec.width * spec.height / (640 * 480)))
    for attempt in range(1, MAX_ATTEMPTS + 1):
        scale = float(rng.uniform(*SCALE_RANGE)) if spec.split == "synthetic" else 1.0
        obj = scaled_object(base, scale) if scale != 1.0 else base
        scene = build_scene(obj, rng, settings)
        try:
            grasp, whole = scene.render_masks("left")
            if grasp.sum() < min_pixels:
                continue
            rgb = scene.render_rgb("left")
            meta = _describe(scene, scale, attempt, grasp, whole)
        finally:
            scene.close()
        return Sample(rgb, grasp, whole, meta)
    raise RuntimeError(f"{cls}: grasp region hidden in {MAX_ATTEMPTS} drawn scenes")


def scaled_object(obj, factor: float):
    """``obj`` (an ObjectSpec) scaled about its frame origin by ``factor``, mass by factor^3.

    Hand-written here because the object library has no scaling; the grasp height bands
    scale with the object.
    """

    def band(rule):
        return rule if isinstance(rule, str) else (rule[0] * factor, rule[1] * factor)

    parts = tuple(
        replace(
            p,
            visual=p.visual.copy().apply_scale(factor),
            hulls=tuple(h.copy().apply_scale(factor) for h in p.hulls),
            grasp=band(p.grasp),
        )
        for p in obj.parts
    )
    return replace(obj, parts=parts, mass_kg=obj.mass_kg * factor**3)


def _describe(scene, scale: float, attempt: int, grasp: np.ndarray, whole: np.ndarray) -> dict:
    """Manifest fields of a rendered scene (rounded to keep the manifest small)."""
    m, d = scene.model, scene.data

    def r(a) -> list:
        return np.round(np.asarray(a, dtype=float), 6).tolist()

    body = scene.object_body_id
    return {
        "object": scene.object_name,
        "scale": round(scale, 6),
        "attempts": attempt,
        "grasp_pixels": int(grasp.sum()),
        "object_pixels": int(whole.sum()),
        "camera": {"K": r(scene.rig.K), "T_world_camera": r(scene.rig.T_world_left)},
        "lighting": {
            "headlight_ambient": r(m.vis.headlight.ambient),
            "headlight_diffuse": r(m.vis.headlight.diffuse),
            "lights": [
                {"pos": r(m.light_pos[i]), "dir": r(m.light_dir[i]), "diffuse": r(diff)}
                for i, diff in enumerate(m.light_diffuse)
            ],
        },
        "object_pose": {"pos": r(d.xpos[body]), "quat": r(d.xquat[body])},
    }


# --- reading --------------------------------------------------------------------------


class Dataset:
    """A dataset folder: its header, manifest rows and images.

    Attributes:
        root: The folder.
        header: ``dataset.json`` (seed, split, counts, size, done, complete, ...).
        entries: Manifest rows in index order; each has "index", "image", "mask",
            "object_mask", "class", "seed", "camera", "lighting", "object_pose".
    """

    def __init__(self, root: Path, header: dict, entries: list[dict]):
        self.root, self.header, self.entries = root, header, entries

    def __len__(self) -> int:
        return len(self.entries)

    def image(self, i: int) -> np.ndarray:
        """RGB image (H, W, 3) uint8 of entry ``i``."""
        bgr = self._read(i, "image", cv2.IMREAD_COLOR)
        return cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)

    def mask(self, i: int) -> np.ndarray:
        """Good-grasping-point mask (H, W) bool of entry ``i``."""
        return self._read(i, "mask", cv2.IMREAD_GRAYSCALE) > 127

    def object_mask(self, i: int) -> np.ndarray:
        """Object silhouette (H, W) bool of entry ``i``."""
        return self._read(i, "object_mask", cv2.IMREAD_GRAYSCALE) > 127

    def _read(self, i: int, key: str, flags: int) -> np.ndarray:
        path = self.root / self.entries[i][key]
        image = cv2.imread(str(path), flags)
        if image is None:
            raise DatasetError(f"cannot read {path}")
        return image

    @property
    def classes(self) -> list[str]:
        """Class names in header order."""
        return list(self.header["counts"])

    @cached_property
    def fingerprint(self) -> str:
        """SHA-256 (hex, 16 digits) of the header identity, the manifest and every file's
        bytes: two folders share it only if they hold the same images (a changed world or
        renderer shows up here even when seeds and poses are equal)."""
        h = hashlib.sha256(json.dumps(self.header_identity(), sort_keys=True).encode())
        for row in self.entries:
            h.update(json.dumps(row, sort_keys=True).encode())
            for key in SUBDIRS:
                h.update((self.root / row[key]).read_bytes())
        return h.hexdigest()[:16]

    def header_identity(self) -> dict:
        """The fields that define the dataset (see DatasetSpec.identity)."""
        keys = ("format", "version", "split", "seed", "counts", "image_size")
        return {k: self.header.get(k) for k in keys}


def load_dataset(root: str | Path) -> Dataset:
    """Opens a dataset folder.

    Raises:
        DatasetError: no header, a foreign or unreadable header, or a corrupt manifest.
    """
    root = Path(root)
    header_path = root / HEADER_FILE
    try:
        header = json.loads(header_path.read_text())
    except FileNotFoundError as exc:
        raise DatasetError(f"{root} is not a grasp_sim dataset (no {HEADER_FILE})") from exc
    except (OSError, ValueError) as exc:
        raise DatasetError(f"cannot read {header_path}: {exc}") from exc
    if header.get("format") != FORMAT or header.get("version") != VERSION:
        raise DatasetError(f"{header_path} is not a {FORMAT} v{VERSION} header")
    entries = []
    manifest = root / MANIFEST_FILE
    try:
        lines = manifest.read_text().splitlines() if manifest.exists() else []
        entries = [json.loads(line) for line in lines if line.strip()]
    except (OSError, ValueError) as exc:
        raise DatasetError(f"corrupt manifest {manifest}: {exc}") from exc
    entries.sort(key=lambda row: row["index"])
    return Dataset(root, header, entries)


__all__ = [
    "PAPER_COUNTS",
    "Dataset",
    "DatasetSpec",
    "Job",
    "file_names",
    "generate",
    "jobs",
    "load_dataset",
    "plan",
]

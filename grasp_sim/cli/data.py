"""``grasp-sim dataset``, ``grasp-sim train``, ``grasp-sim bench dataset`` and ``bench train``."""

from __future__ import annotations

import argparse
import sys
import time

from grasp_sim.cli import arguments
from grasp_sim.jsonio import dumps_strict
from grasp_sim.paths import MODELS_DIR

FEATURE_SET_NAMES = ("saxena", "full", "hyp1", "hyp2", "hyp12")
GEOMETRY = "geometry"  # --features name of the stereo-geometry model (vision.geometry)


def register(commands, bench) -> None:
    """Adds the dataset and training commands and their benchmarks."""
    p = commands.add_parser("dataset", help="render labelled grasp-point images")
    p.add_argument("--out", required=True, help="output folder (new, empty, or to resume)")
    size = p.add_mutually_exclusive_group()
    size.add_argument("--per-class", type=int, help="images per class (novel default: 30)")
    size.add_argument("--paper", action="store_true", help="the paper's 13,247 synthetic images")
    p.add_argument("--split", choices=("synthetic", "novel"), default="synthetic")
    p.add_argument("--seed", type=arguments.seed, default=0, help="scene seed (>= 0)")
    p.add_argument(
        "--workers",
        type=arguments.positive_int,
        default=1,
        help="rendering processes, or images in flight on Ray (>= 1)",
    )
    p.add_argument(
        "--backend",
        choices=("process", "ray"),
        default="process",
        help="process (this machine) or ray (a local Ray, or the cluster at --address)",
    )
    p.add_argument("--address", metavar="ADDR", help="Ray cluster address (with --backend ray)")
    p.add_argument("--classes", help="comma-separated subset of the split's classes")
    p.add_argument("--size", default="640x480", help="image size WxH (default 640x480)")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.add_argument(
        "--perception",
        default="bumblebee2",
        help="camera model preset: bumblebee2 (default) or ideal",
    )
    _add_label_arguments(p)
    p.set_defaults(func=_run_dataset)

    p = commands.add_parser("train", help="fit the grasp-point classifiers on a dataset")
    p.add_argument("--data", required=True, help="dataset folder (grasp-sim dataset)")
    p.add_argument(
        "--features",
        default="all",
        help="a feature set name, 'all' (the five) or geometry (where the pixel lies on the"
        " object in 3-D, seen by stereo: --labels physical only)",
    )
    p.add_argument("--fraction", type=float, default=0.2, help="images trained on (paper: 0.2)")
    p.add_argument("--out", default=str(MODELS_DIR), help="folder for <features>.npz")
    p.add_argument(
        "--seed", type=arguments.seed, default=0, help="image split and pixel sampling seed"
    )
    p.add_argument("--pixels-per-image", type=int, default=None, help="labelled pixels an image")
    p.add_argument(
        "--labels",
        default="grasp",
        help="good pixels: grasp (the grasp region; also 'human', the default), object (the"
        " whole object, objectness control), physical (candidates whose simulated grasp held)"
        " or both",
    )
    p.add_argument(
        "--scales",
        default="1",
        help="comma-separated image scale factors trained on (e.g. 1,0.5: the pixels are also"
        " taken from the image resized by 0.5); held-out scores stay at scale 1",
    )
    p.add_argument(
        "--pick-threshold",
        type=float,
        help="the good-point threshold the model file carries, used by episodes instead of"
        " their threshold (default: 0.5 for --labels physical, none for the others)",
    )
    p.add_argument("--name", help="model file stem (default: the feature set; one set only)")
    p.add_argument("--json", action="store_true", help="print the metrics as JSON")
    p.add_argument(
        "--allow-incomplete",
        action="store_true",
        help="train on a dataset whose run was interrupted (its header says complete: false)",
    )
    p.set_defaults(func=_run_train)

    p = commands.add_parser(
        "outcomes",
        help="AUC of classifiers against simulated grasp outcomes; arms paired against controls",
    )
    p.add_argument("--models", required=True, help="comma-separated name=model.npz")
    p.add_argument("--data", help="a physically labelled synthetic dataset (its held-out part)")
    p.add_argument("--fraction", type=float, default=0.2, help="the training run's --fraction")
    p.add_argument("--seed", type=arguments.seed, default=0, help="the training run's --seed")
    p.add_argument("--novel", help="a physically labelled novel dataset (all of it)")
    p.add_argument("--experiment", help="an experiment folder whose arms are paired")
    p.add_argument("--arms", help="comma-separated arms to pair (default: the model names)")
    p.add_argument("--controls", default="objectness,silhouette", help="comma-separated arms")
    p.add_argument(
        "--picks",
        action="store_true",
        help="also grasp each model's episode pick on every scored image (true depth)",
    )
    p.add_argument("--workers", type=arguments.positive_int, default=1, help="for --picks")
    p.add_argument("--out", help="write the report (markdown) and <out>.json here")
    p.set_defaults(func=_run_outcomes)

    p = bench.add_parser("dataset", help="dataset rendering throughput (images/s)")
    p.add_argument("--images", type=int, default=None, help="images per measurement")
    p.add_argument("--workers", default="1,2", help="comma-separated worker counts")
    p.add_argument("--json", action="store_true")
    from grasp_sim.dataset.bench import PROJECTED_CANDIDATES

    # Physical labels: by default as many candidates an image as the projected set has.
    _add_label_arguments(p, candidates=PROJECTED_CANDIDATES)
    p.set_defaults(func=_run_bench_dataset)

    p = bench.add_parser("train", help="training time per feature set")
    p.add_argument("--data", required=True, help="dataset folder")
    p.add_argument("--features", default="all")
    p.add_argument("--fraction", type=float, default=0.2)
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=_run_bench_train)


def _add_label_arguments(p: argparse.ArgumentParser, candidates: int | None = None) -> None:
    """--labels and the physical labels' options (checked by ``dataset.label_spec``);
    ``candidates``: the default of --candidates (None: the dataset's)."""
    from grasp_sim.dataset.labels import (
        DEFAULT_BACKGROUND_SHARE,
        DEFAULT_CANDIDATES,
        DEFAULT_OFF_OBJECT_SHARE,
    )

    candidates = DEFAULT_CANDIDATES if candidates is None else candidates

    p.add_argument(
        "--labels",
        default="human",
        help="human (grasp-region masks, default), physical (simulated grasps from sampled"
        " pixels) or both",
    )
    p.add_argument(
        "--candidates",
        type=int,
        default=candidates,
        help=f"physical labels: candidate pixels an image (default {candidates})",
    )
    p.add_argument(
        "--off-object-share",
        type=float,
        default=DEFAULT_OFF_OBJECT_SHARE,
        help="physical labels: share of candidates just off the object"
        f" (default {DEFAULT_OFF_OBJECT_SHARE})",
    )
    p.add_argument(
        "--background-share",
        type=float,
        default=DEFAULT_BACKGROUND_SHARE,
        help="physical labels: share of candidates from the rest of the workspace, away from"
        f" the object (default {DEFAULT_BACKGROUND_SHARE})",
    )
    p.add_argument("--protocol", default="paper", help="physical labels: grasp protocol")
    p.add_argument("--criterion", default="held", help="physical labels: success criterion")


def _label_spec(args: argparse.Namespace):
    from grasp_sim.dataset.labels import label_spec

    return label_spec(
        args.labels, candidates=args.candidates, off_object_share=args.off_object_share,
        background_share=args.background_share, protocol=args.protocol, criterion=args.criterion,
    )  # fmt: skip


def _parse_scales(text: str) -> tuple[float, ...]:
    from grasp_sim.exceptions import GraspSimError

    try:
        scales = tuple(float(t) for t in text.split(",") if t.strip())
    except ValueError as exc:
        raise GraspSimError(f"--scales takes factors like 1,0.5, got {text!r}") from exc
    if not scales or any(not 0.1 <= s <= 1.0 for s in scales):
        raise GraspSimError(f"--scales factors must lie in [0.1, 1], got {text!r}")
    return scales


def _parse_size(text: str) -> tuple[int, int]:
    from grasp_sim.exceptions import GraspSimError

    try:
        w, h = (int(x) for x in text.lower().split("x"))
    except ValueError as exc:
        raise GraspSimError(f"--size must look like 640x480, got {text!r}") from exc
    return w, h


def _feature_names(text: str) -> list[str]:
    """The feature sets of ``--features`` (``all``: the five), and ``geometry`` (the
    stereo-geometry model, fitted to physical labels)."""
    if text == "all":
        return list(FEATURE_SET_NAMES)
    from grasp_sim.exceptions import UnknownNameError
    from grasp_sim.vision import FEATURE_SETS

    names = [t.strip() for t in text.split(",") if t.strip()]
    for name in names:
        if name not in FEATURE_SETS and name != GEOMETRY:
            raise UnknownNameError("feature set", name, [*FEATURE_SETS, GEOMETRY])
    return names


class _Bar:
    """A tqdm bar fed by generate's progress(done, total) callback."""

    def __init__(self, desc: str):
        self.desc, self.bar = desc, None

    def __call__(self, done: int, total: int) -> None:
        from tqdm import tqdm

        if self.bar is None:
            self.bar = tqdm(total=total, initial=done, desc=self.desc, unit="img", file=sys.stderr)
        else:
            self.bar.update(done - self.bar.n)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def _run_dataset(args: argparse.Namespace) -> int:
    from grasp_sim.dataset import generate

    width, height = _parse_size(args.size)
    labels = _label_spec(args)
    classes = [c.strip() for c in args.classes.split(",")] if args.classes else None
    if args.address is not None and args.backend != "ray":
        from grasp_sim.exceptions import GraspSimError

        raise GraspSimError("--address needs --backend ray")
    if args.backend == "ray":  # Ray missing or a dead address: one line before any file
        from grasp_sim.experiments.guards import check_ray_address
        from grasp_sim.experiments.ray_backend import import_ray

        import_ray()
        if args.address is not None:
            check_ray_address(args.address)
    bar = _Bar(f"dataset {args.split}")
    t0 = time.perf_counter()
    try:
        ds = generate(
            args.out, split=args.split, per_class=args.per_class, paper=args.paper,
            seed=args.seed, workers=args.workers, classes=classes, width=width,
            height=height, progress=bar, perception=args.perception, labels=labels,
            backend=args.backend, address=args.address,
        )  # fmt: skip
    finally:
        bar.close()
    summary = {
        "out": str(ds.root),
        "split": ds.header["split"],
        "seed": ds.header["seed"],
        "size": len(ds),
        "counts": ds.header["counts"],
        "perception": ds.perception,
        "fingerprint": ds.fingerprint,
        "wall_s": round(time.perf_counter() - t0, 2),
        "labels": ds.labels_spec,
    }
    if labels.physical:
        summary["candidates"] = sum(int(row.get("candidates", 0)) for row in ds.entries)
        summary["holds"] = sum(int(row.get("holds", 0)) for row in ds.entries)
    if args.json:
        print(dumps_strict(summary))
    else:
        print(
            f"{summary['size']} images ({summary['split']}, seed {summary['seed']}) in "
            f"{summary['out']}; fingerprint {summary['fingerprint']}; {summary['wall_s']} s"
            + (
                f"; {summary['holds']} of {summary['candidates']} candidate grasps held"
                if labels.physical
                else ""
            )
        )
    return 0


def _run_train(args: argparse.Namespace) -> int:
    from dataclasses import replace
    from functools import partial
    from pathlib import Path

    import numpy as np

    from grasp_sim.dataset import load_dataset
    from grasp_sim.exceptions import DatasetError, GraspSimError, OutputDirError
    from grasp_sim.training import TrainSettings, train_feature_set, train_geometry

    if not 0 < args.fraction < 1:
        raise GraspSimError(f"--fraction must be in (0, 1), got {args.fraction}")
    if args.pick_threshold is not None and not 0.0 < args.pick_threshold < 1.0:
        raise GraspSimError(f"--pick-threshold must be in (0, 1), got {args.pick_threshold}")
    names = _feature_names(args.features)
    ds = load_dataset(args.data)
    if ds.header.get("complete") is False and not args.allow_incomplete:
        raise DatasetError(
            f"{args.data} is incomplete ({len(ds)} of {ds.header.get('size')} images: its run"
            " was interrupted); finish it with the same grasp-sim dataset command, or pass"
            " --allow-incomplete"
        )
    out = Path(args.out)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputDirError(f"cannot write to {out}: {exc.strerror or exc}") from exc
    if args.name and len(names) != 1:
        raise GraspSimError(f"--name needs one feature set, not {len(names)}")
    settings = TrainSettings(
        fraction=args.fraction,
        labels=args.labels,
        scales=_parse_scales(args.scales),
        pick_threshold=args.pick_threshold,
    )
    if args.pixels_per_image:
        settings = replace(settings, pixels_per_image=args.pixels_per_image)
    provenance = {"train_seed": args.seed, "command": "grasp-sim " + " ".join(sys.argv[1:])}
    results = []
    for name in names:
        # A fresh generator per set: every set trains on the same images and pixels.
        trainer = train_geometry if name == GEOMETRY else partial(train_feature_set, fs_name=name)
        clf, metrics = trainer(
            ds, settings=settings, rng=np.random.default_rng(args.seed), metadata=provenance
        )
        path = out / f"{args.name or name}.npz"
        clf.save(path)
        results.append({**metrics.to_dict(), "model": str(path)})
        if not args.json:
            print(
                f"{name:7s} dim {metrics.dim:3d}  held-out accuracy {metrics.accuracy:.3f}  "
                f"ROC-AUC {metrics.roc_auc:.3f}  ({metrics.n_train_images} train / "
                f"{metrics.n_heldout_images} held-out images, fit {metrics.fit_s:.1f} s) -> {path}"
            )
    if args.json:
        print(dumps_strict(results))
    return 0


def _run_bench_dataset(args: argparse.Namespace) -> int:
    import tempfile

    labels = _label_spec(args)
    if labels.physical:
        from grasp_sim.dataset.bench import bench_physical, format_row

        workers = [int(w) for w in args.workers.split(",")]
        rows = [bench_physical(labels, w, args.images or 2 * w) for w in workers]
        print(dumps_strict(rows) if args.json else "\n".join(format_row(r) for r in rows))
        return 0
    args.images = args.images or 45

    from grasp_sim.dataset import PAPER_COUNTS, generate

    paper_images = sum(PAPER_COUNTS.values())

    rows = []
    for workers in [int(w) for w in args.workers.split(",")]:
        stamps: list[float] = []

        def stamp(done: int, total: int, stamps: list[float] = stamps) -> None:
            stamps.append(time.perf_counter())

        with tempfile.TemporaryDirectory(prefix="grasp-sim-bench-") as tmp:
            t0 = time.perf_counter()
            per_class = -(-max(args.images, 2) // 9)
            ds = generate(
                tmp, per_class=per_class, seed=100 + workers, workers=workers, progress=stamp
            )
            wall = time.perf_counter() - t0
        # stamps[0] is the start call; the steady rate excludes worker start-up.
        steady = (len(stamps) - 2) / (stamps[-1] - stamps[1]) if len(stamps) > 2 else float("nan")
        row = {
            "workers": workers,
            "images": len(ds),
            "wall_s": round(wall, 2),
            "images_per_s": round(len(ds) / wall, 2),
            "steady_images_per_s": round(steady, 2),
            "paper_estimate_min": round(paper_images / steady / 60, 1),
        }
        rows.append(row)
        if not args.json:
            print(
                f"workers {workers}: {row['images']} images (640x480) in {row['wall_s']} s = "
                f"{row['images_per_s']} images/s ({row['steady_images_per_s']} after start-up); "
                f"--paper ({paper_images:,} images) ~ {row['paper_estimate_min']} min"
            )
    if args.json:
        print(dumps_strict(rows))
    return 0


def _run_bench_train(args: argparse.Namespace) -> int:
    import numpy as np

    from grasp_sim.dataset import load_dataset
    from grasp_sim.training import TrainSettings, train_feature_set

    ds = load_dataset(args.data)
    rows = []
    for name in _feature_names(args.features):
        t0 = time.perf_counter()
        _, m = train_feature_set(
            ds, name, settings=TrainSettings(fraction=args.fraction), rng=np.random.default_rng(0)
        )
        total = time.perf_counter() - t0
        rows.append({**m.to_dict(), "total_s": round(total, 2)})
        if not args.json:
            print(
                f"{name:7s} dim {m.dim:3d}: features {m.features_s:.1f} s, fit {m.fit_s:.1f} s, "
                f"evaluation {m.eval_s:.1f} s, total {total:.1f} s on {m.n_train_images} images"
            )
    if args.json:
        print(dumps_strict(rows))
    return 0


def _run_outcomes(args: argparse.Namespace) -> int:
    from pathlib import Path

    from grasp_sim.analysis.outcome_report import outcome_report
    from grasp_sim.exceptions import GraspSimError

    models = {}
    for item in (t.strip() for t in args.models.split(",") if t.strip()):
        name, sep, path = item.partition("=")
        if not sep:
            raise GraspSimError(f"--models takes name=path items, got {item!r}")
        models[name] = path
    arms = [a.strip() for a in args.arms.split(",")] if args.arms else list(models)
    controls = [c.strip() for c in args.controls.split(",") if c.strip()]
    text, data = outcome_report(
        models, synthetic=args.data, fraction=args.fraction, seed=args.seed,
        novel=args.novel, experiment=args.experiment, arms=arms, controls=controls,
        picks=args.picks, workers=args.workers,
    )  # fmt: skip
    print(text)
    if args.out:
        out = Path(args.out)
        out.write_text(text + "\n")
        out.with_suffix(".json").write_text(dumps_strict(data, indent=2) + "\n")
    return 0

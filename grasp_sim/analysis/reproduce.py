"""The whole reproduction behind ``grasp-sim reproduce``: data, models, analyses, artefacts.

Steps (each stage draws from its own child of the seed, so changing one stage's size
does not reshuffle another's):

1. Data: the synthetic and novel splits (``dataset.generate`` unless given).
2. Training: 20% of each class's synthetic images (``training.split_images``);
   class-balanced labelled pixels from each (``training.sample_labelled_pixels``,
   half the bad ones on the object); the ``full`` and ``saxena`` vectors materialized
   once, ``hyp1``/``hyp2``/``hyp12`` sliced out of ``full`` by feature name (they are
   its subsets); one maximum-likelihood fit per set (``vision.fit``).
3. PCA (Figures 1, 2) and LDA on the ``full`` training features; LDA is scored on
   pixels sampled the same way from held-out images, beside the trained ``full``
   logistic regression on the very same pixels.
4. Tables I and II: the paper's accuracy measure of each hypothesis against ``full``
   on every held-out synthetic image and every novel image; beside them the
   ground-truth measures (top-15 precision, ROC-AUC over the image and over the
   object) for all five sets.
5. Figure 4: classification time against feature count.
6. PNG figures, Markdown + CSV tables, ``per_image.csv``, ``results.json``, ``REPORT.md``.
"""

from __future__ import annotations

import csv
import json
import platform
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from grasp_sim.analysis import figures, paper
from grasp_sim.analysis.accuracy import (
    IMAGE_MEASURES,
    PAPER_ACCURACY,
    AccuracySettings,
    ImageScore,
    class_counts,
    per_class,
    score_maps,
    top_pixels,
)
from grasp_sim.analysis.lda import Confusion, LinearComparison, compare_linear
from grasp_sim.analysis.pca import LoadingSummary, Spectrum, eigen_spectrum, loading_summary
from grasp_sim.analysis.report import report_markdown
from grasp_sim.analysis.timing import (
    QUICK_TIMING,
    TimingPoint,
    TimingSettings,
    path_fits,
    timing_sweep,
)
from grasp_sim.exceptions import DatasetError, OutputDirError

SETS = ("full", "hyp1", "hyp2", "hyp12", "saxena")
HYPS = paper.HYPOTHESES
MEASURES = IMAGE_MEASURES
Progress = Callable[[str], None]
EXAMPLES_DPI = 75


@dataclass(frozen=True)
class ReproduceSettings:
    """Sizes of one reproduction.

    Attributes:
        per_class: Synthetic images per class when generating.
        novel_per_class: Novel images per class when generating (paper: 30).
        width: Image width when generating [px].
        height: Image height when generating [px].
        train_fraction: Share of each class's synthetic images trained on (paper: 0.2).
        pixels_per_image: Labelled training pixels drawn from each training image.
        hard_negative_share: Share of the bad training pixels drawn on the object.
        heldout_pixels_per_image: Labelled pixels per held-out image for LDA's test set.
        max_eval_images: Held-out synthetic images scored at most (random), None = all.
        pca_max_samples: Feature vectors used by PCA at most (a random subset).
        accuracy: The paper's accuracy measure.
        timing: Figure 4's settings.
        seed: Seed of everything.
        workers: Rendering processes when generating.
    """

    per_class: int = 60
    novel_per_class: int = paper.NOVEL_IMAGES_PER_CLASS
    width: int = 640
    height: int = 480
    train_fraction: float = paper.TRAIN_FRACTION
    pixels_per_image: int = 400
    hard_negative_share: float = 0.5
    heldout_pixels_per_image: int = 100
    max_eval_images: int | None = None
    pca_max_samples: int = 200_000
    accuracy: AccuracySettings = PAPER_ACCURACY
    timing: TimingSettings = field(default_factory=TimingSettings)
    seed: int = 0
    workers: int = 1


FULL = ReproduceSettings()
# CI: two images a class (one trained on, one held out), one novel image a class.
QUICK = ReproduceSettings(per_class=2, novel_per_class=1, pixels_per_image=200, timing=QUICK_TIMING)


@dataclass(frozen=True)
class Analyses:
    """Everything a reproduction measured (the input of its artefacts).

    Attributes:
        spectrum: PCA of the raw ``full`` training features.
        scaled: PCA of the same features standardised.
        loadings: Loading summary of ``spectrum``.
        scaled_loadings: Loading summary of ``scaled``.
        texture: PCA of the raw features without the brightness filters (``dc_filters``).
        texture_loadings: Loading summary of ``texture`` (over the remaining filters).
        dc_filters: Filters left out of ``texture``: those whose kernel sums to non-zero,
            so that their energy measures brightness rather than texture.
        texture_filter_index: Filter (into the kept filters) of each ``texture`` feature.
        filter_index: Filter of each ``full`` feature, shape (500,).
        linear: LDA and logistic confusion matrices.
        synthetic: Scores of the held-out synthetic images.
        novel: Scores of the novel images.
        timing: Figure 4's points.
        fits: Linear fit (slope, intercept, r²) of time on features, per path.
        context: Sizes, sources and stage times of the run (JSON-ready).
    """

    spectrum: Spectrum
    scaled: Spectrum
    loadings: LoadingSummary
    scaled_loadings: LoadingSummary
    texture: Spectrum
    texture_loadings: LoadingSummary
    dc_filters: tuple[str, ...]
    texture_filter_index: np.ndarray
    filter_index: np.ndarray
    linear: LinearComparison
    synthetic: list[ImageScore]
    novel: list[ImageScore]
    timing: list[TimingPoint]
    fits: dict[str, tuple[float, float, float]]
    context: dict


@dataclass(frozen=True)
class Reproduction:
    """What a reproduction wrote and measured.

    Attributes:
        out_dir: The output folder.
        artefacts: Every file written, relative to ``out_dir``.
        numbers: The headline numbers (also in results.json).
    """

    out_dir: Path
    artefacts: tuple[str, ...]
    numbers: dict


# --- data and models ------------------------------------------------------------------


def _datasets(out: Path, data: Path | None, novel: Path | None, s: ReproduceSettings, say):
    """The synthetic and novel datasets: loaded where given, generated otherwise."""
    from grasp_sim.dataset import generate, load_dataset

    def make(split: str, n: int, folder: Path):
        say(f"generating {split} data ({n} a class) in {folder}")
        return generate(
            folder, split=split, per_class=n, seed=s.seed, workers=s.workers,
            width=s.width, height=s.height,
        )  # fmt: skip

    synthetic = (
        load_dataset(data) if data else make("synthetic", s.per_class, out / "data/synthetic")
    )
    if novel is None and data is not None and (data.parent / "novel/dataset.json").is_file():
        novel = data.parent / "novel"
    novel_ds = (
        load_dataset(novel) if novel else make("novel", s.novel_per_class, out / "data/novel")
    )
    return synthetic, novel_ds


def column_index(sub: str, of: str = "full") -> np.ndarray:
    """Columns of ``of``'s feature vector that make up ``sub``'s (same filter and offset).

    Raises:
        KeyError: ``sub`` has a feature ``of`` lacks.
    """
    from grasp_sim.vision import feature_names, get_feature_set

    position = {name: i for i, name in enumerate(feature_names(get_feature_set(of)))}
    return np.array([position[name] for name in feature_names(get_feature_set(sub))])


def labelled_features(
    dataset, indices, n_pixels: int, hard_share: float, rng, *, saxena: bool = True
):
    """``full`` (and ``saxena``) features and labels of labelled pixels of some images.

    Returns:
        (x_full (N, 500) float32, x_saxena (N, 459) float32 or None, y (N,) int64).
    """
    from grasp_sim.training import sample_labelled_pixels
    from grasp_sim.vision import materialize

    full, sax, labels = [], [], []
    for i in map(int, indices):
        grasp, obj = dataset.mask(i), dataset.object_mask(i)
        pixels, y = sample_labelled_pixels(grasp, obj, n_pixels, rng, hard_share)
        image = dataset.image(i)
        full.append(materialize(image, "full", pixels))
        if saxena:
            sax.append(materialize(image, "saxena", pixels))
        labels.append(y)
    x_sax = np.concatenate(sax) if saxena else None
    return np.concatenate(full), x_sax, np.concatenate(labels).astype(np.int64)


def train_models(x_full, x_sax, y, rng: np.random.Generator, metadata: dict) -> dict:
    """One classifier per feature set from the shared training pixels.

    Args:
        x_full: ``full`` features, shape (N, 500).
        x_sax: ``saxena`` features, shape (N, 459).
        y: Labels, shape (N,).
        rng: Solver seeds.
        metadata: Provenance stored in each model.

    Returns:
        ``vision.GraspClassifier`` per set name, in ``SETS`` order.
    """
    from grasp_sim.vision import fit

    models = {}
    for name in SETS:
        x = x_sax if name == "saxena" else x_full[:, column_index(name)]
        models[name] = fit(x, y, name, rng=rng, metadata=metadata)
    return models


def evaluate(models, dataset, indices, split: str, acc, rng, say) -> list[ImageScore]:
    """Scores every listed image of a dataset with every model."""
    scores = []
    for n, i in enumerate(map(int, indices)):
        image = dataset.image(i)
        logits = {name: clf.logit_map(image) for name, clf in models.items()}
        cls = dataset.entries[i]["class"]
        scores.append(
            score_maps(
                logits, dataset.mask(i), dataset.object_mask(i), rng,
                settings=acc, split=split, index=i, cls=cls,
            )
        )  # fmt: skip
        if (n + 1) % 50 == 0:
            say(f"  {split}: {n + 1}/{len(indices)} images scored")
    return scores


# --- the run --------------------------------------------------------------------------


def analyse(synthetic, novel, settings: ReproduceSettings, say: Progress):
    """Trains the five models and runs every analysis.

    Returns:
        (Analyses, models): the measurements and the trained classifiers.
    """
    from grasp_sim.training import split_images
    from grasp_sim.vision import FILTERS, feature_filter_index, feature_offsets, get_feature_set

    rngs = [np.random.default_rng(s) for s in np.random.SeedSequence(settings.seed).spawn(7)]
    rng_split, rng_pixels, rng_fit, rng_held, rng_pca, rng_time, rng_auc = rngs
    seconds: dict[str, float] = {}
    t = time.perf_counter()
    train_idx, held_idx = split_images(synthetic, settings.train_fraction, rng_split)
    if not len(held_idx) or not len(novel):
        raise DatasetError(
            f"{synthetic.root} leaves no held-out image (it needs two or more images a class)"
            if not len(held_idx) else f"{novel.root} holds no image"
        )  # fmt: skip
    if settings.max_eval_images and len(held_idx) > settings.max_eval_images:
        held_idx = np.sort(rng_split.choice(held_idx, settings.max_eval_images, replace=False))
    say(f"training on {len(train_idx)} images; scoring {len(held_idx)} + {len(novel)} novel")
    hard = settings.hard_negative_share
    x_full, x_sax, y = labelled_features(
        synthetic, train_idx, settings.pixels_per_image, hard, rng_pixels
    )
    meta = {
        "reproduce": {"seed": settings.seed, "train_images": int(len(train_idx))},
        "dataset": {"fingerprint": synthetic.fingerprint, "size": len(synthetic)},
    }
    models = train_models(x_full, x_sax, y, rng_fit, meta)
    seconds["train_s"] = time.perf_counter() - t

    t = time.perf_counter()
    pca_x = x_full
    if len(pca_x) > settings.pca_max_samples:
        pca_x = pca_x[rng_pca.choice(len(pca_x), settings.pca_max_samples, replace=False)]
    say(f"PCA of {len(pca_x):,} full feature vectors")
    spectrum = eigen_spectrum(pca_x, energy=paper.PCA_ENERGY)
    scaled = eigen_spectrum(pca_x, energy=paper.PCA_ENERGY, standardize=True)
    fs = get_feature_set("full")
    filter_index = feature_filter_index(fs)
    layout = (filter_index, feature_offsets(fs), fs.filters, [FILTERS[f].group for f in fs.filters])
    loadings, scaled_loadings = loading_summary(spectrum, *layout), loading_summary(scaled, *layout)
    texture, texture_loadings, dc, texture_index = _texture_pca(pca_x, fs)
    seconds["pca_s"] = time.perf_counter() - t

    t = time.perf_counter()
    say("LDA beside logistic regression on held-out features")
    xh, _, yh = labelled_features(
        synthetic, held_idx, settings.heldout_pixels_per_image, hard, rng_held, saxena=False
    )
    full = models["full"]
    linear = compare_linear(x_full, y, xh, yh, logistic_logit=xh @ full.theta + full.bias)
    seconds["lda_s"] = time.perf_counter() - t

    t = time.perf_counter()
    say("Tables I and II")
    acc = settings.accuracy
    syn_scores = evaluate(models, synthetic, held_idx, "synthetic", acc, rng_auc, say)
    nov_scores = evaluate(models, novel, range(len(novel)), "novel", acc, rng_auc, say)
    seconds["tables_s"] = time.perf_counter() - t

    t = time.perf_counter()
    say("Figure 4: timing")
    points = timing_sweep(models, settings.timing, rng_time)
    seconds["timing_s"] = time.perf_counter() - t

    context = {
        "settings": asdict(settings),
        "synthetic": _describe(synthetic),
        "novel": _describe(novel),
        "train_images": int(len(train_idx)),
        "heldout_images": int(len(held_idx)),
        "train_pixels": int(len(y)),
        "heldout_pixels": int(len(yh)),
        "seconds": seconds,
        "machine": f"{platform.machine()} {platform.system()}, python {platform.python_version()}",
    }
    analyses = Analyses(
        spectrum, scaled, loadings, scaled_loadings, texture, texture_loadings, dc,
        texture_index, filter_index, linear,
        syn_scores, nov_scores, points, path_fits(points), context,
    )  # fmt: skip
    return analyses, models


def _texture_pca(x: np.ndarray, fs):
    """PCA of the features without the filters whose kernel sum is non-zero (brightness).

    Returns:
        (spectrum, loading summary, left-out filter names, filter index of kept features).
    """
    from grasp_sim.vision import FILTERS, feature_filter_index, feature_offsets

    def dc_gain(f: str) -> float:  # kernel sum relative to its size (float32 zero sums ~1e-8)
        k = FILTERS[f].kernel.astype(np.float64)
        return abs(k.sum()) / np.abs(k).sum()

    dc = tuple(f for f in fs.filters if dc_gain(f) > 1e-4)
    kept = [f for f in fs.filters if f not in dc]
    index = feature_filter_index(fs)
    keep = np.isin(index, [fs.filters.index(f) for f in kept])
    remap = np.array([kept.index(f) if f in kept else -1 for f in fs.filters])[index[keep]]
    spectrum = eigen_spectrum(x[:, keep], energy=paper.PCA_ENERGY)
    groups = [FILTERS[f].group for f in kept]
    summary = loading_summary(spectrum, remap, feature_offsets(fs)[keep], kept, groups)
    return spectrum, summary, dc, remap


def _describe(ds) -> dict:
    keys = ("split", "seed", "image_size", "counts")
    return {"root": str(ds.root), "size": len(ds), **{k: ds.header.get(k) for k in keys}}


def reproduce(
    out_dir: str | Path,
    *,
    data_dir: str | Path | None = None,
    novel_dir: str | Path | None = None,
    settings: ReproduceSettings = FULL,
    progress: Progress | None = None,
) -> Reproduction:
    """Runs the reproduction and writes every artefact into ``out_dir``.

    Args:
        out_dir: Output folder (created; existing artefacts are overwritten).
        data_dir: Existing synthetic dataset, or None to generate one (in out_dir/data).
        novel_dir: Existing novel dataset; default ``data_dir/../novel`` when that is a
            dataset, else one is generated (in out_dir/data).
        settings: Sizes.
        progress: Called with one-line progress messages.

    Returns:
        What was written and the headline numbers.
    """
    say = progress or (lambda _: None)
    start = time.perf_counter()
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise OutputDirError(f"{out} exists and is not a folder")
    out.mkdir(parents=True, exist_ok=True)
    data = Path(data_dir) if data_dir else None
    synthetic, novel = _datasets(out, data, Path(novel_dir) if novel_dir else None, settings, say)
    analyses, models = analyse(synthetic, novel, settings, say)

    say("writing figures, tables and REPORT.md")
    written = write_tables(out, analyses, settings.accuracy)
    tables = {p.stem: t for p, t in written.items() if isinstance(t, figures.Table)}
    paths = list(written) + write_figures(out, analyses, models, novel, settings.accuracy)
    for name, clf in models.items():
        paths.append(clf.save(out / "models" / f"{name}.npz"))
    analyses.context["seconds"]["total_s"] = time.perf_counter() - start
    numbers = headline_numbers(analyses)
    results = out / "results.json"
    results.write_text(
        json.dumps({"numbers": numbers, "context": analyses.context}, indent=2, default=_json)
        + "\n"
    )
    report = out / "REPORT.md"
    artefacts = tuple(sorted(p.relative_to(out).as_posix() for p in [*paths, results, report]))
    report.write_text(report_markdown(numbers, analyses.context, tables, artefacts))
    return Reproduction(out, artefacts, numbers)


def _json(obj):
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, Path):
        return str(obj)
    raise TypeError(f"not JSON serialisable: {type(obj)}")


# --- tables ---------------------------------------------------------------------------


def accuracy_table(scores, table_paper, name: str, title: str, note: str) -> figures.Table:
    """Table I / II: paper's measure per class for each hypothesis, the paper's beside it."""
    counts = class_counts(scores)
    values = {h: per_class(scores, "accuracy", h) for h in HYPS}
    columns = ["class", "images"]
    for h in HYPS:
        columns += [paper.HYPOTHESIS_LABELS[h], f"{paper.HYPOTHESIS_LABELS[h]} (paper)"]
    rows = tuple(
        (cls, n, *(v for h in HYPS
                   for v in (values[h][cls], paper.paper_value(table_paper, cls, h))))
        for cls, n in counts.items()
    )  # fmt: skip
    fmts = ("", "") + ("{:.2%}",) * (2 * len(HYPS))
    return figures.Table(name, title, tuple(columns), rows, fmts, note)


def ground_truth_table(scores, name: str, title: str, k: int) -> figures.Table:
    """Per class: top-k precision and object ROC-AUC of every set."""
    counts = class_counts(scores)
    prec = {s: per_class(scores, "precision", s) for s in SETS}
    auc = {s: per_class(scores, "auc_object", s) for s in SETS}
    columns = ("class", "images", *(f"P@{k} {s}" for s in SETS), *(f"AUC-obj {s}" for s in SETS))
    rows = tuple(
        (cls, n, *(prec[s][cls] for s in SETS), *(auc[s][cls] for s in SETS))
        for cls, n in counts.items()
    )
    fmts = ("", "") + ("{:.1%}",) * len(SETS) + ("{:.3f}",) * len(SETS)
    note = (
        f"P@{k}: share of the set's {k} most probable pixels on the ground-truth grasp "
        "region. AUC-obj: pixel ROC-AUC of the map against the grasp mask over the object's "
        "own pixels (which part of the object, the hard question)."
    )
    return figures.Table(name, title, columns, rows, fmts, note)


def summary_table(syn, nov, k: int) -> figures.Table:
    """Beyond the paper, "All" rows: every set on both splits, every measure."""
    from grasp_sim.vision import get_feature_set

    measures = ("precision", "on_object", "at_border", "auc", "auc_object")
    columns = ("split", "set", "dim", "vs full", f"P@{k}", "on object", "at border",
               "AUC image", "AUC object")  # fmt: skip
    rows = []
    for split, scores in (("synthetic", syn), ("novel", nov)):
        for s in SETS:
            acc = per_class(scores, "accuracy", s)["All"] if s != "full" else 1.0
            gt = [per_class(scores, m, s)["All"] for m in measures]
            rows.append((split, s, get_feature_set(s).dim, acc, *gt))
    fmts = ("", "", "", "{:.2%}", "{:.1%}", "{:.1%}", "{:.1%}", "{:.3f}", "{:.3f}")
    note = (
        "vs full: the paper's measure against `full` (100% for `full` by definition; "
        "`saxena` shown for scale). The other columns compare each map with the "
        f"ground-truth grasp mask; on object / at border: share of the top {k} on the object "
        "at all / within 2 px of the image edge. AUC image: all grasp pixels against 20,000 "
        "random others per image."
    )
    title = "Beyond the paper: every set, all images"
    return figures.Table("beyond_summary", title, columns, tuple(rows), fmts, note)


def lda_table(cmp: LinearComparison) -> figures.Table:
    """LDA and logistic confusion matrices beside the paper's."""
    rows = []
    for conf in (Confusion(paper.LDA_CONFUSION, "paper: LDA"), cmp.lda, cmp.logistic):
        label = conf.method if conf.method.startswith("paper") else f"grasp_sim: {conf.method}"
        (tn, fp), (fn, tp) = conf.matrix.tolist()
        rows.append((label, tn, fp, fn, tp, conf.total, conf.false_positive_rate, conf.accuracy))
    note = (
        "Rows: true class; TN/FP = bad points called bad/good, FN/TP = good points called "
        f"bad/good. grasp_sim: fitted on {cmp.n_train:,} training features ({cmp.n_features}-d, "
        "class-balanced), scored on features of held-out images; logistic regression = the "
        "trained `full` classifier. FP rate = FP / (TN + FP), the paper's 'about 13%'."
    )
    return figures.Table(
        "lda", "LDA confusion matrix (paper section IV)",
        ("method", "TN", "FP", "FN", "TP", "n", "FP rate", "accuracy"), tuple(rows),
        ("", "{:,}", "{:,}", "{:,}", "{:,}", "{:,}", "{:.1%}", "{:.1%}"), note,
    )  # fmt: skip


def _top_filters(summary: LoadingSummary, n: int = 6) -> list[str]:
    return [summary.filter_names[i] for i in np.argsort(-summary.filter_loading)[:n]]


def _edges_among(summary: LoadingSummary, names: list[str]) -> int:
    return sum(summary.filter_groups[summary.filter_names.index(f)] == "edge" for f in names)


def pca_table(a: Analyses) -> figures.Table:
    """Figure 1 and 2's numbers beside the paper's (raw and standardised features)."""
    rows = []
    variants = (
        ("raw", a.spectrum, a.loadings),
        ("std", a.scaled, a.scaled_loadings),
        ("texture", a.texture, a.texture_loadings),
    )
    for label, sp, ld in variants:
        top = _top_filters(ld)
        ref = label == "raw"
        rows += [
            (f"eigenvectors for 99% energy ({label})", sp.n_energy, 9 if ref else None),
            (f"energy in the first eigenvector ({label})", float(sp.cumulative_energy[0]), None),
            (f"R² of abs(e1) on filter, period pattern ({label})", ld.first_filter_r2, None),
            (f"heaviest six filters ({label})", ", ".join(top),
             "six edge filters" if ref else None),
            (f"edge filters among them ({label})", _edges_among(ld, top), 6 if ref else None),
            (f"edge filters' share of the loading ({label})", ld.group_loading().get("edge", 0.0),
             None),
            (f"window ring / 3x3 centre, per pixel ({label})", ld.edge_to_centre,
             "< 1" if ref else None),
        ]  # fmt: skip
    rows.append(("feature vectors analysed", a.spectrum.n_samples, None))
    note = (
        "raw: mean-subtracted, unscaled features, as in the paper; std: each feature scaled "
        "to unit variance; texture: raw without the filters whose kernel sums to non-zero "
        f"({', '.join(a.dc_filters)}: its energy is the squared local brightness). Loadings "
        f"over the top {a.loadings.n_eigenvectors} / {a.scaled_loadings.n_eigenvectors} / "
        f"{a.texture_loadings.n_eigenvectors} eigenvectors (those for 99%, at most 30), "
        "eigenvalue-weighted. Blank: the paper gives no number."
    )
    return figures.Table(
        "pca", "PCA of the 500-d features (paper section IV, Figures 1 and 2)",
        ("quantity", "grasp_sim", "paper"), tuple(rows), ("", "", ""), note,
    )  # fmt: skip


def loadings_table(a: Analyses) -> figures.Table:
    """Per-filter loadings, raw and standardised."""
    raw, std = a.loadings, a.scaled_loadings
    rows = tuple(
        (f, g, float(r), f in raw.dominant, float(s))
        for f, g, r, s in zip(raw.filter_names, raw.filter_groups, raw.filter_loading,
                              std.filter_loading, strict=True)
    )  # fmt: skip
    return figures.Table(
        "filter_loadings", "Per-filter loading of the top eigenvectors",
        ("filter", "group", "loading (raw)", f"in raw {raw.coverage:.0%} set", "loading (std)"),
        rows, ("", "", "{:.3%}", "", "{:.3%}"),
        "Loading: share of the retained energy (eigenvalue-weighted squared components).",
    )  # fmt: skip


def timing_table(points) -> figures.Table:
    """Figure 4's points."""
    rows = tuple(
        (p.label, p.kind, p.path, p.n_features, p.seconds, p.scaled, p.pixels_timed,
         p.whole_image_s)
        for p in points
    )  # fmt: skip
    note = (
        "dense: whole-image probability map + good points (P >= 0.98). materialized: feature "
        "vectors of every pixel times theta, timed on a 1-row and a many-row band and "
        "extrapolated linearly to 307,200 pixels (the last column times the whole image "
        "directly, for the named sets). Best of several runs, OpenCV on one thread, on a "
        "shared machine (noisy). Paper (C++, 3 GHz): about 8 s at 500 features, < 1 s at 54."
    )
    return figures.Table(
        "timing", "Seconds to classify a 640x480 image (Figure 4)",
        ("label", "kind", "path", "features", "seconds", "extrapolated", "pixels timed",
         "whole image (check) s"),
        rows, ("", "", "", "", "{:.4f}", "", "{:,}", "{:.4f}"), note,
    )  # fmt: skip


def write_tables(out: Path, a: Analyses, acc: AccuracySettings) -> dict[Path, object]:
    """Writes every table (md + csv) and per_image.csv.

    Returns:
        Written path -> its Table (the .md and .csv of a table both map to it).
    """
    k = acc.top_k
    tol = (
        f"{acc.tolerance:.0%} of H_i (relative)" if acc.relative
        else f"{acc.tolerance:.2f} of H_i in probability (absolute: two percentage points)"
    )  # fmt: skip
    measure = (
        f"Paper's measure: the top {k} pixels of H (ranked by logit); one is accurate when "
        f"some pixel of G (`full`) in the {acc.window}x{acc.window} window is within {tol}. "
        "Mean over images; All = all images pooled."
    )
    tables = [
        accuracy_table(a.synthetic, paper.TABLE_I, "table1",
                       "Table I: accuracy on held-out synthetic images", measure),
        accuracy_table(a.novel, paper.TABLE_II, "table2",
                       "Table II: accuracy on the novel split (paper: real camera images)",
                       measure + " grasp_sim's novel objects are rendered, not photographed."),
        ground_truth_table(a.synthetic, "beyond_synthetic",
                           "Beyond the paper: held-out synthetic images", k),
        ground_truth_table(a.novel, "beyond_novel", "Beyond the paper: novel split", k),
        summary_table(a.synthetic, a.novel, k),
        lda_table(a.linear),
        pca_table(a),
        loadings_table(a),
        timing_table(a.timing),
    ]  # fmt: skip
    written: dict[Path, object] = {}
    for table in tables:
        for path in table.write(out):
            written[path] = table
    per_image = out / "per_image.csv"
    with per_image.open("w", newline="") as fh:
        writer = csv.writer(fh)
        others = [s for s in SETS if s != "full"]
        writer.writerow(
            ["split", "index", "class", *(f"accuracy_{s}" for s in others),
             *(f"{m}_{s}" for m in MEASURES for s in SETS)]
        )  # fmt: skip
        for sc in a.synthetic + a.novel:
            values = [sc.accuracy[s] for s in others]
            values += [getattr(sc, m)[s] for m in MEASURES for s in SETS]
            writer.writerow([sc.split, sc.index, sc.cls, *(f"{v:.6g}" for v in values)])
    written[per_image] = None
    return written


# --- figures --------------------------------------------------------------------------


def write_figures(out: Path, a: Analyses, models, novel, acc: AccuracySettings) -> list[Path]:
    """Writes every PNG; returns their paths."""
    paths = [
        figures.plot_spectrum(
            a.spectrum, out / "fig1_spectrum.png", scaled=a.scaled, texture=a.texture
        ),
        figures.plot_eigenvector(a.spectrum, a.loadings, a.filter_index,
                                 out / "fig2_eigenvector.png"),
        figures.plot_eigenvector(a.texture, a.texture_loadings, a.texture_filter_index,
                                 out / "fig2b_eigenvector_texture.png",
                                 variant="without " + ", ".join(a.dc_filters)),
        figures.plot_confusions(a.linear, out / "lda_confusion.png"),
    ]  # fmt: skip
    for scores, table_paper, name, title in (
        (a.synthetic, paper.TABLE_I, "table1", "Table I: held-out synthetic images"),
        (a.novel, paper.TABLE_II, "table2", "Table II: novel split (paper: real images)"),
    ):
        classes = list(class_counts(scores))
        ours = {h: [per_class(scores, "accuracy", h)[c] for c in classes] for h in HYPS}
        theirs = {h: [paper.paper_value(table_paper, c, h) for c in classes] for h in HYPS}
        paths.append(figures.plot_accuracy_table(classes, ours, theirs, out / f"{name}.png",
                                                 title=title))  # fmt: skip
    for measure, label, fname, chance in (
        ("precision", f"top-{acc.top_k} precision on the grasp mask", "beyond_precision.png", None),
        ("auc_object", "ROC-AUC over the object's pixels", "beyond_auc_object.png", 0.5),
    ):
        classes = list(class_counts(a.synthetic))
        values = {
            s: [per_class(a.synthetic, measure, s)[c] for c in classes]
            + [per_class(a.novel, measure, s)["All"]]
            for s in SETS
        }
        paths.append(figures.plot_ground_truth(
            [*classes[:-1], "synthetic: All", "novel: All"], values, out / fname,
            title=f"Beyond the paper: {label}", ylabel=label, chance=chance,
        ))  # fmt: skip
    paths.append(plot_examples(models, novel, out / "fig3_examples.png"))
    paths.append(
        figures.plot_timing([p.to_dict() for p in a.timing], a.fits, out / "fig4_timing.png")
    )
    return paths


def plot_examples(models, novel, path: Path, wanted=("bottle", "hammer")) -> Path:
    """Figure 3 analogue: full's points with P >= 0.98 and each hypothesis' best point.

    The whole image is shown (not a crop around the object) so that a best point off the
    object is seen where it is.
    """
    import matplotlib.pyplot as plt

    picks = [
        next((i for i, r in enumerate(novel.entries) if r["class"] == w), None) for w in wanted
    ]
    picks = [i for i in picks if i is not None] or [0]
    fig, axes = plt.subplots(len(picks), 4, figsize=(16, 3.2 * len(picks)), squeeze=False)
    for row, i in zip(axes, picks, strict=True):
        image = novel.image(i)
        good = np.argwhere(models["full"].probability_map(image) >= 0.98)
        row[0].imshow(image)
        row[0].plot(good[:, 1], good[:, 0], "k.", ms=1)
        row[0].set_title(
            f"{novel.entries[i]['class']}: full, P ≥ 0.98 (black, {len(good)} px)", fontsize=9
        )
        for ax, h in zip(row[1:], HYPS, strict=True):
            v, u = top_pixels(models[h].logit_map(image), 1)[0]
            on = bool(novel.mask(i)[v, u])
            ax.imshow(image)
            ax.plot(good[:, 1], good[:, 0], ".", color="0.5", ms=0.5)
            ax.plot(u, v, "o", ms=14, mfc="none", mec="r", mew=2)
            ax.set_title(
                f"{paper.HYPOTHESIS_LABELS[h]}: best point (red) at ({u}, {v}), "
                f"{'on' if on else 'off'} the grasp region",
                fontsize=9,
            )
        for ax in row:
            ax.set_axis_off()
    fig.tight_layout()
    # Rendered photos compress poorly as PNG: a lower resolution keeps the file small.
    fig.savefig(path, dpi=EXAMPLES_DPI, bbox_inches="tight")
    plt.close(fig)
    return path


# --- headline numbers -----------------------------------------------------------------


def headline_numbers(a: Analyses) -> dict:
    """The numbers REPORT.md and the summary quote (JSON-ready)."""

    def ratio(path: str) -> float | None:
        t = {p.label: p.seconds for p in a.timing if p.kind == "set" and p.path == path}
        return t["full"] / t["hyp12"] if t.get("hyp12") and "full" in t else None

    def pca(sp: Spectrum, ld: LoadingSummary) -> dict:
        top = _top_filters(ld)
        return {
            "eigenvectors_99": sp.n_energy,
            "first_energy": float(sp.cumulative_energy[0]),
            "top6": top,
            "edge_in_top6": _edges_among(ld, top),
            "dominant": list(ld.dominant),
            "group_loading": ld.group_loading(),
            "ring_to_centre": ld.edge_to_centre,
            "first_filter_r2": ld.first_filter_r2,
            "n_eigenvectors_summarised": ld.n_eigenvectors,
        }

    splits = (("synthetic", a.synthetic), ("novel", a.novel))
    return {
        "pca": pca(a.spectrum, a.loadings),
        "pca_standardized": pca(a.scaled, a.scaled_loadings),
        "pca_texture": {**pca(a.texture, a.texture_loadings), "without": list(a.dc_filters)},
        "lda": {
            "lda": a.linear.lda.matrix.tolist(),
            "logistic": a.linear.logistic.matrix.tolist(),
            "lda_fp_rate": a.linear.lda.false_positive_rate,
            "logistic_fp_rate": a.linear.logistic.false_positive_rate,
            "lda_accuracy": a.linear.lda.accuracy,
            "logistic_accuracy": a.linear.logistic.accuracy,
        },
        "table1_all": {h: per_class(a.synthetic, "accuracy", h)["All"] for h in SETS[1:]},
        "table2_all": {h: per_class(a.novel, "accuracy", h)["All"] for h in SETS[1:]},
        "ground_truth": {
            split: {m: {s: per_class(sc, m, s)["All"] for s in SETS} for m in MEASURES}
            for split, sc in splits
        },
        "timing": {
            "seconds": {f"{p.label}/{p.path}": p.seconds for p in a.timing if p.kind == "set"},
            "whole_image_s": {
                p.label: p.whole_image_s for p in a.timing if p.whole_image_s is not None
            },
            "full_over_hyp12_dense": ratio("dense"),
            "full_over_hyp12_materialized": ratio("materialized"),
            "fits": {
                k: {"slope_s_per_feature": v[0], "intercept_s": v[1], "r2": v[2]}
                for k, v in a.fits.items()
            },
        },
    }

"""The measuring part of a reproduction: training the five models and every analysis.

``analyse`` splits the images, samples labelled pixels, fits one classifier per feature
set, runs PCA, LDA, Tables I/II's scoring and Figure 4's timing, and returns the
measurements as ``Analyses`` (the input of every table, figure and number written).
"""

from __future__ import annotations

import platform
import time
from dataclasses import asdict, dataclass

import numpy as np

from grasp_sim.analysis import paper
from grasp_sim.analysis.accuracy import ImageScore, score_maps
from grasp_sim.analysis.lda import LinearComparison, compare_linear
from grasp_sim.analysis.pca import LoadingSummary, Spectrum, eigen_spectrum, loading_summary
from grasp_sim.analysis.settings import SETS, Progress, ReproduceSettings
from grasp_sim.analysis.timing import TimingPoint, path_fits, timing_sweep
from grasp_sim.exceptions import DatasetError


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


# --- data and models ------------------------------------------------------------------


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

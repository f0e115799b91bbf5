"""Training the grasp-point classifiers on a rendered dataset (paper V.A: 20% of the images).

Images are split per class into a training fraction and the held-out rest. From each
training image a class-balanced sample of labelled pixels is drawn (half good grasping
points, half from anywhere else, as Saxena's labels: every other pixel is a bad one).
Optionally a share of the bad ones comes from the object itself outside its grasp region
("hard negatives"); it is off by default because it did not raise the on-object ROC-AUC
(40 images a class: 0.67-0.72 with, 0.72-0.74 without). The same generator state gives
every feature set the same images and pixels, so their scores compare like for like.

Held-out scores: accuracy at P = 0.5 and ROC-AUC on pixels sampled the same way from the
held-out images, plus ``roc_auc_object``: good versus other pixels of the object only.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass
from dataclasses import replace as dataclasses_replace
from typing import Any

import numpy as np

from grasp_sim.dataset import Dataset
from grasp_sim.exceptions import ConfigError
from grasp_sim.vision import GraspClassifier, fit, get_feature_set, materialize, sample_pixels

LABEL_GRASP = "grasp"  # good pixels: the grasp region
LABEL_OBJECT = "object"  # good pixels: the whole object
LABEL_HUMAN = "human"  # the grasp region (another name for "grasp")
LABEL_PHYSICAL = "physical"  # the sampled candidates, good where the simulated grasp held
# A map of grasp outcomes is thresholded at 0.5, not at the paper's 0.98: the fit weights
# held and failed candidates equally, so P >= 0.5 says the pixel looks more like the grasps
# that held than like those that failed. Its P hardly ever reaches 0.98 (a few thousand
# candidates, outcomes a 5x5 window predicts weakly): at 0.98 such an arm finds no grasp
# point in nearly every episode, which says nothing of where its map puts the good ones.
PHYSICAL_PICK_THRESHOLD = 0.5
LABEL_BOTH = "both"  # the candidates and as many grasp-region-sampled pixels
LABELS = (LABEL_GRASP, LABEL_OBJECT, LABEL_HUMAN, LABEL_PHYSICAL, LABEL_BOTH)
# What each training label kind needs of the dataset (its header's labels kind).
NEEDS = {
    LABEL_GRASP: ("human", "both"),
    LABEL_HUMAN: ("human", "both"),
    LABEL_OBJECT: ("human", "physical", "both"),
    LABEL_PHYSICAL: ("physical", "both"),
    LABEL_BOTH: ("both",),
}


@dataclass(frozen=True)
class TrainSettings:
    """How pixels are sampled for training and evaluation.

    Attributes:
        fraction: Share of each class's images trained on (paper: 0.2).
        pixels_per_image: Labelled pixels drawn from each training image.
        hard_negative_share: Share of the bad pixels drawn from the object outside its
            grasp region (the rest from anywhere else in the image).
        eval_pixels_per_image: Pixels drawn from each held-out image.
        max_eval_images: Held-out images scored at most (a stratified subset), for speed.
        labels: What a good pixel is: ``"grasp"`` (or ``"human"``), the grasp region (the
            shipped models); ``"object"``, the whole object (the ``objectness`` control: a
            classifier that knows where objects are but nothing of where to grasp them);
            ``"physical"``, a candidate pixel whose simulated grasp held (every candidate of
            an image, not ``pixels_per_image``; the fit weights the classes); ``"both"``,
            the candidates plus as many pixels sampled from the grasp region as above.
        scales: Image scale factors trained on (the paper's "scale the images and treat
            them as new images"): each training image's labelled pixels are also taken from
            the image resized by every factor other than 1; held-out scores stay at scale 1.
        pick_threshold: The good-point threshold the model file carries
            (:attr:`GraspClassifier.pick_threshold`, used by episodes instead of their
            ``threshold``). None: :data:`PHYSICAL_PICK_THRESHOLD` for ``physical`` labels,
            none for the others (the episode's, the paper's 0.98).
    """

    fraction: float = 0.2
    pixels_per_image: int = 400
    hard_negative_share: float = 0.0
    eval_pixels_per_image: int = 400
    max_eval_images: int = 300
    labels: str = "grasp"
    scales: tuple[float, ...] = (1.0,)
    pick_threshold: float | None = None

    def model_threshold(self) -> float | None:
        """The pick threshold the trained model carries (see ``pick_threshold``).

        Raises:
            ConfigError: ``pick_threshold`` is not in (0, 1) (a model file would be refused).
        """
        if self.pick_threshold is not None:
            if not 0.0 < float(self.pick_threshold) < 1.0:
                raise ConfigError(f"pick_threshold must be in (0, 1), got {self.pick_threshold}")
            return float(self.pick_threshold)
        return PHYSICAL_PICK_THRESHOLD if self.labels == LABEL_PHYSICAL else None


@dataclass(frozen=True)
class TrainMetrics:
    """Sizes, times [s] and held-out scores of one training run."""

    feature_set: str
    dim: int
    n_train_images: int
    n_heldout_images: int
    n_train_pixels: int
    n_eval_pixels: int
    accuracy: float
    roc_auc: float
    roc_auc_object: float
    features_s: float
    fit_s: float
    eval_s: float

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict."""
        return asdict(self)


def split_images(
    dataset: Dataset, fraction: float, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray]:
    """Splits image indices per class: (train, held-out), each sorted.

    Every class keeps at least one image on each side when it has two or more.
    """
    if not 0.0 < fraction < 1.0:
        raise ValueError(f"fraction must be in (0, 1), got {fraction}")
    classes = np.array([row["class"] for row in dataset.entries])
    train, held = [], []
    for cls in dict.fromkeys(classes):
        idx = rng.permutation(np.flatnonzero(classes == cls))
        k = int(round(fraction * len(idx)))
        k = min(max(k, 1), max(len(idx) - 1, 1))
        train.extend(idx[:k])
        held.extend(idx[k:])
    return np.sort(np.array(train, int)), np.sort(np.array(held, int))


def sample_labelled_pixels(
    grasp: np.ndarray,
    obj: np.ndarray,
    n: int,
    rng: np.random.Generator,
    hard_negative_share: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Class-balanced labelled pixels of one image.

    Args:
        grasp: Good grasping points (H, W) bool.
        obj: The object's silhouette (H, W) bool.
        n: Pixels to draw.
        rng: Random generator.
        hard_negative_share: Share of the bad pixels taken from ``obj & ~grasp``.

    Returns:
        pixels (n, 2) int (v, u), labels (n,) int8.
    """
    pixels, labels = sample_pixels(grasp, n, rng)
    negatives = np.flatnonzero(labels == 0)
    n_hard = int(round(hard_negative_share * len(negatives)))
    hard = obj & ~grasp
    if n_hard and hard.any():
        # sample_pixels puts the mask's own pixels first: the first n_hard lie on ``hard``.
        hard_pixels, _ = sample_pixels(hard, 2 * n_hard, rng)
        pixels[negatives[:n_hard]] = hard_pixels[:n_hard]
    return pixels, labels


def check_labels(dataset: Dataset, labels: str) -> None:
    """Refuses training labels the dataset does not hold.

    Raises:
        UnknownNameError: An unknown label kind.
        DatasetError: The dataset's labels are of another kind.
    """
    from grasp_sim.exceptions import DatasetError, UnknownNameError

    if labels not in NEEDS:
        raise UnknownNameError("label kind", labels, LABELS)
    if dataset.label_kind not in NEEDS[labels]:
        raise DatasetError(
            f"{dataset.root} holds {dataset.label_kind} labels; --labels {labels} needs a"
            f" dataset made with --labels {' or '.join(NEEDS[labels])}"
        )


def candidate_pixels(dataset: Dataset, i: int) -> tuple[np.ndarray, np.ndarray]:
    """An image's physical candidates: pixels (N, 2) int (v, u) and outcomes (N,) int8."""
    labels = dataset.physical_labels(i)
    uv = np.asarray(labels["pixels"], dtype=np.int64).reshape(-1, 2)
    return uv[:, ::-1].copy(), np.asarray(labels["success"], dtype=np.int8)


def labelled_pixels(
    dataset: Dataset, i: int, n: int, rng: np.random.Generator, settings: TrainSettings
) -> tuple[np.ndarray, np.ndarray]:
    """The labelled pixels (N, 2) int (v, u) and labels (N,) of image ``i`` for ``settings``."""
    if settings.labels == LABEL_PHYSICAL:
        return candidate_pixels(dataset, i)
    obj = dataset.object_mask(i)
    grasp = obj if settings.labels == LABEL_OBJECT else dataset.mask(i)
    if settings.labels != LABEL_BOTH:
        return sample_labelled_pixels(grasp, obj, n, rng, settings.hard_negative_share)
    pixels, labels = candidate_pixels(dataset, i)
    more, more_labels = sample_labelled_pixels(
        grasp, obj, len(labels), rng, settings.hard_negative_share
    )
    return np.concatenate([pixels, more]), np.concatenate([labels, more_labels])


def _features(
    dataset: Dataset,
    indices: np.ndarray,
    fs_name: str,
    n: int,
    rng: np.random.Generator,
    settings: TrainSettings,
    scales: tuple[float, ...] = (1.0,),
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Features (N, D), labels (N,) and on-object flags (N,) of pixels from the images, at
    every scale factor in ``scales`` (the same pixels, their coordinates scaled)."""
    xs, ys, on_obj = [], [], []
    for i in indices:
        obj = dataset.object_mask(int(i))
        pixels, labels = labelled_pixels(dataset, int(i), n, rng, settings)
        image = dataset.image(int(i))
        for factor in scales:
            scaled, at = scaled_pixels(image, pixels, factor)
            xs.append(materialize(scaled, fs_name, at))
            ys.append(labels)
            on_obj.append(obj[pixels[:, 0], pixels[:, 1]])
    return np.concatenate(xs), np.concatenate(ys), np.concatenate(on_obj)


def scaled_pixels(
    image: np.ndarray, pixels: np.ndarray, factor: float
) -> tuple[np.ndarray, np.ndarray]:
    """The image resized by ``factor`` (area interpolation) and the pixels (N, 2) (v, u) on
    it (rounded, kept inside)."""
    if factor == 1.0:
        return image, pixels
    import cv2

    small = cv2.resize(image, None, fx=factor, fy=factor, interpolation=cv2.INTER_AREA)
    h, w = small.shape[:2]
    at = np.rint(pixels * factor).astype(np.int64)
    at[:, 0], at[:, 1] = np.clip(at[:, 0], 0, h - 1), np.clip(at[:, 1], 0, w - 1)
    return small, at


def score(
    clf: GraspClassifier, x: np.ndarray, y: np.ndarray, on_object: np.ndarray
) -> dict[str, float]:
    """Accuracy at P = 0.5, ROC-AUC, and ROC-AUC among on-object pixels only."""
    from sklearn.metrics import roc_auc_score

    logit = x.astype(np.float64) @ clf.theta + clf.bias
    auc_obj = float("nan")
    if len(np.unique(y[on_object])) == 2:
        auc_obj = float(roc_auc_score(y[on_object], logit[on_object]))
    return {
        "accuracy": float(np.mean((logit >= 0) == (y == 1))),
        "roc_auc": float(roc_auc_score(y, logit)),
        "roc_auc_object": auc_obj,
    }


def train_feature_set(
    dataset: Dataset,
    fs_name: str,
    *,
    rng: np.random.Generator,
    settings: TrainSettings = TrainSettings(),
    metadata: dict[str, Any] | None = None,
) -> tuple[GraspClassifier, TrainMetrics]:
    """Fits one feature set's classifier and scores it on held-out images.

    Args:
        dataset: A (synthetic) dataset with at least two images a class.
        fs_name: Feature set name.
        rng: Draws the image split, the pixels and the solver seed, in that order.
        settings: Sampling settings.
        metadata: Extra provenance stored in the model (e.g. the command's seed).

    Returns:
        The classifier (its metadata names the dataset's seed, size and fingerprint) and
        the metrics.
    """
    fs = get_feature_set(fs_name)
    check_labels(dataset, settings.labels)
    train, held = split_images(dataset, settings.fraction, rng)
    if len(held) == 0:
        raise ConfigError(
            f"no image is left to score the model on: {len(dataset)} image(s), one a class;"
            " training needs a class with at least two images (one trained on, one held out)"
        )
    if len(held) > settings.max_eval_images:
        held = np.sort(rng.choice(held, settings.max_eval_images, replace=False))
    t0 = time.perf_counter()
    x, y, _ = _features(
        dataset, train, fs.name, settings.pixels_per_image, rng, settings, settings.scales
    )
    t1 = time.perf_counter()
    meta = _provenance(dataset, settings, len(train), len(y), metadata)
    clf = fit(x, y, fs, rng=rng, metadata=meta)
    t2 = time.perf_counter()
    xe, ye, oe = _features(dataset, held, fs.name, settings.eval_pixels_per_image, rng, settings)
    scores = score(clf, xe, ye, oe)
    t3 = time.perf_counter()
    metrics = TrainMetrics(
        feature_set=fs.name,
        dim=fs.dim,
        n_train_images=len(train),
        n_heldout_images=len(held),
        n_train_pixels=len(y),
        n_eval_pixels=len(ye),
        accuracy=scores["accuracy"],
        roc_auc=scores["roc_auc"],
        roc_auc_object=scores["roc_auc_object"],
        features_s=round(t1 - t0, 3),
        fit_s=round(t2 - t1, 3),
        eval_s=round(t3 - t2, 3),
    )
    meta["heldout"] = heldout_summary(scores, len(held))
    clf = GraspClassifier(
        clf.feature_set, clf.theta, clf.bias, clf.energy, clf.fingerprint, clf.metrics, meta
    )
    return clf, metrics


def heldout_summary(scores: dict[str, float], n_images: int) -> dict[str, Any]:
    """The held-out scores a model file carries (so a shipped file says how good it is),
    rounded, with the images they are of; None, not nan, where a score is undefined (object
    labels: every object pixel is good)."""
    out: dict[str, Any] = {k: round(v, 4) if np.isfinite(v) else None for k, v in scores.items()}
    out["n_images"] = n_images
    return out


def outcome_aucs(
    score: np.ndarray, y: np.ndarray, on: np.ndarray, near: np.ndarray
) -> dict[str, float]:
    """ROC-AUC of candidates' scores against their outcomes: ``roc_auc`` (all),
    ``roc_auc_near`` (on the object or within the off-object band), ``roc_auc_object`` (on
    it); nan where one outcome is missing."""
    from sklearn.metrics import roc_auc_score

    def auc(keep: np.ndarray) -> float:
        return float(roc_auc_score(y[keep], score[keep])) if len(set(y[keep])) == 2 else np.nan

    return {
        "roc_auc": auc(np.ones(len(y), bool)),
        "roc_auc_near": auc(near),
        "roc_auc_object": auc(on),
    }


def _provenance(
    dataset: Dataset, settings: TrainSettings, n_images: int, n_pixels: int, extra: dict | None
) -> dict[str, Any]:
    """A trained model's metadata: the dataset, the training settings and sizes, ``extra``
    and the pick threshold (:meth:`TrainSettings.model_threshold`) where it has one."""
    meta = {
        "dataset": {
            "seed": dataset.header["seed"],
            "split": dataset.header["split"],
            "size": len(dataset),
            "fingerprint": dataset.fingerprint,
            "counts": dataset.header["counts"],
            "image_size": dataset.header["image_size"],
            "perception": dataset.perception,
            "labels": dataset.labels_spec,
        },
        "training": {**asdict(settings), "n_train_images": n_images, "n_pixels": n_pixels},
        **(extra or {}),
    }
    pick_threshold = settings.model_threshold()
    if pick_threshold is not None:
        meta["pick_threshold"] = pick_threshold
    return meta


def train_geometry(
    dataset: Dataset,
    *,
    rng: np.random.Generator,
    settings: TrainSettings = TrainSettings(labels=LABEL_PHYSICAL),
    metadata: dict[str, Any] | None = None,
) -> tuple[Any, TrainMetrics]:
    """Fits the stereo-geometry classifier (:mod:`grasp_sim.vision.geometry`) to the grasp
    outcomes of a physically labelled dataset and scores it on the held-out images.

    The facts of a candidate come from its true 3-D point, the object's middle from the
    image's candidates on the object (``dataset.geometry.candidate_geometry``, ``"seen"``);
    an episode measures them by stereo. The image split is :func:`split_images` of ``rng``,
    the one :func:`train_feature_set` draws first from the same seed.

    Raises:
        DatasetError: The dataset has no physical labels, or ``settings.labels`` is not
            ``physical`` (the model is fitted to outcomes only).
        ConfigError: No image is left to score on.
    """
    from grasp_sim.dataset.geometry import candidate_facts, candidate_geometry
    from grasp_sim.exceptions import DatasetError
    from grasp_sim.vision.geometry import MODEL_KIND, GeometryClassifier
    from grasp_sim.world.layout import TABLE_TOP_Z

    if settings.labels != LABEL_PHYSICAL:
        raise DatasetError(f"the {MODEL_KIND} model is fitted to physical labels only")
    check_labels(dataset, settings.labels)
    train, held = split_images(dataset, settings.fraction, rng)
    if len(held) == 0:
        raise ConfigError("no image is left to score the model on (a class needs two images)")
    t0 = time.perf_counter()
    x, y = candidate_geometry(dataset, train, middle="seen")
    if len(set(y.tolist())) < 2:
        raise ConfigError(
            f"the {len(y)} training candidates all have one outcome; a model of where grasps"
            " hold needs some that held and some that failed (more images or candidates)"
        )
    meta = _provenance(dataset, settings, len(train), len(y), metadata)
    t1 = time.perf_counter()
    clf = GeometryClassifier.fit(x, y, table_z=TABLE_TOP_Z, metadata=meta)
    t2 = time.perf_counter()
    xe, ye, on, near = candidate_facts(dataset, held, middle="seen")
    pe = clf.probability(xe)
    aucs = outcome_aucs(pe, ye, on, near)
    scores = {k: aucs[k] for k in ("roc_auc", "roc_auc_near")}
    accuracy = float(np.mean((pe >= 0.5) == ye)) if len(ye) else float("nan")
    t3 = time.perf_counter()
    metrics = TrainMetrics(
        feature_set=MODEL_KIND,
        dim=len(clf.powers),
        n_train_images=len(train),
        n_heldout_images=len(held),
        n_train_pixels=len(y),
        n_eval_pixels=len(ye),
        accuracy=accuracy,
        roc_auc=scores["roc_auc"],
        roc_auc_object=float("nan"),  # not scored; the near-object AUC is in the metadata
        features_s=round(t1 - t0, 3),
        fit_s=round(t2 - t1, 3),
        eval_s=round(t3 - t2, 3),
    )
    meta = {**clf.metadata, "heldout": heldout_summary(scores, len(held))}
    stored = {k: None if isinstance(v, float) and not np.isfinite(v) else v
              for k, v in metrics.to_dict().items()}  # fmt: skip
    clf = dataclasses_replace(clf, fingerprint=dataset.fingerprint, metrics=stored, metadata=meta)
    return clf, metrics


def evaluate(
    clf: GraspClassifier,
    dataset: Dataset,
    *,
    rng: np.random.Generator,
    settings: TrainSettings = TrainSettings(),
) -> dict[str, float]:
    """Scores a classifier on every image of another dataset (e.g. the novel split)."""
    check_labels(dataset, settings.labels)
    idx = np.arange(len(dataset))
    if len(idx) > settings.max_eval_images:
        idx = np.sort(rng.choice(idx, settings.max_eval_images, replace=False))
    x, y, on_obj = _features(
        dataset, idx, clf.feature_set.name, settings.eval_pixels_per_image, rng, settings
    )
    return score(clf, x, y, on_obj)

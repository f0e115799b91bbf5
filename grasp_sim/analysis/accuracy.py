"""The paper's accuracy measure (section V.A) and ground-truth measures beside it.

The paper's measure compares a hypothesis' probability map H with the full model's
map G on the same image: take the ``top_k`` (15) pixels of highest H; a pixel i is
*accurate* when some pixel of G in the ``window`` x ``window`` (5x5) window centred
on i is "within 2% of H_i".

Reading of "within 2%": grasp_sim takes it as **absolute**, |G_j - H_i| <= 0.02 in
probability (two percentage points). The paper's own justification ("a 2%
threshold for the inherent variability in determining good grasping points from
percentages") speaks of probabilities expressed as percentages, so two points of
percentage is the natural reading; a relative tolerance (|G_j - H_i| <= 0.02 H_i)
is available through ``AccuracySettings(relative=True)``. The edge is inclusive
(exactly 2% is accurate) up to ``EDGE_SLACK`` to absorb float32 rounding of maps.

"Highest H" is ranked on ``h_rank`` when given: pass the logit map, which orders
pixels exactly as the probability does but does not saturate (a float32 sigmoid is
exactly 1.0 for logits above ~17, which would turn the top 15 into a tie broken by
image position). Remaining ties are broken by row-major order, and the window is
clipped at the image border.

The paper's measure only says whether a hypothesis agrees with the full model, not
whether either is right; ``top_k_precision`` and ``roc_auc`` measure a map against
the ground-truth grasp mask instead.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from sklearn.metrics import roc_auc_score

from grasp_sim.vision import top_k

# Slack on the inclusive 2% edge: float32 maps put 0.52 - 0.50 at 0.0200000 +- 3e-8.
EDGE_SLACK = 1e-6


@dataclass(frozen=True)
class AccuracySettings:
    """Settings of the paper's accuracy measure.

    Attributes:
        top_k: Number of highest-H pixels checked (paper: 15).
        window: Side of the square window of G searched around each pixel [px] (paper: 5).
        tolerance: Allowed difference, in probability if absolute (paper: 2% -> 0.02).
        relative: If True, the tolerance is a fraction of H_i instead of absolute.
    """

    top_k: int = 15
    window: int = 5
    tolerance: float = 0.02
    relative: bool = False

    def __post_init__(self) -> None:
        if self.top_k < 1:
            raise ValueError(f"top_k must be >= 1, got {self.top_k}")
        if self.window < 1 or self.window % 2 == 0:
            raise ValueError(f"window must be odd and >= 1, got {self.window}")
        if self.tolerance < 0:
            raise ValueError(f"tolerance must be >= 0, got {self.tolerance}")


PAPER_ACCURACY = AccuracySettings()


def top_pixels(prob: np.ndarray, k: int) -> np.ndarray:
    """The k pixels of highest value, ties broken by row-major order.

    Args:
        prob: Map, shape (H, W).
        k: Number of pixels (clipped to the map's size).

    Returns:
        Pixel rows and columns, shape (k, 2) int, rows of (v, u), highest first.
    """
    # vision.top_k is the classifier's own ranking (same tie rule), so the measure
    # checks exactly the pixels a grasp would be chosen from.
    ranked = top_k(np.asarray(prob), k)
    return np.array([(v, u) for u, v, _ in ranked], dtype=np.int64).reshape(-1, 2)


def accurate_pixels(
    h_map: np.ndarray,
    g_map: np.ndarray,
    settings: AccuracySettings = PAPER_ACCURACY,
    *,
    h_rank: np.ndarray | None = None,
) -> np.ndarray:
    """Which of the hypothesis' top pixels are accurate against the full model.

    Args:
        h_map: Hypothesis' probability map H, shape (H, W), in [0, 1].
        g_map: Full model's probability map G, same shape.
        settings: The measure's settings (paper's by default).
        h_rank: Map that ranks H's pixels (e.g. its logit), default ``h_map``.

    Returns:
        Boolean array, shape (top_k,), in the order of ``top_pixels(h_rank, top_k)``.
    """
    h_map = np.asarray(h_map, dtype=np.float64)
    g_map = np.asarray(g_map, dtype=np.float64)
    if h_map.shape != g_map.shape or h_map.ndim != 2:
        raise ValueError(f"maps must be 2-D and of one shape, got {h_map.shape}, {g_map.shape}")
    r = settings.window // 2
    rows, cols = h_map.shape
    result = np.zeros(min(settings.top_k, h_map.size), dtype=bool)
    rank = h_map if h_rank is None else h_rank
    for i, (v, u) in enumerate(top_pixels(rank, settings.top_k)):
        h = h_map[v, u]
        window = g_map[max(v - r, 0) : min(v + r + 1, rows), max(u - r, 0) : min(u + r + 1, cols)]
        tol = settings.tolerance * abs(h) if settings.relative else settings.tolerance
        result[i] = bool(np.any(np.abs(window - h) <= tol + EDGE_SLACK))
    return result


def paper_accuracy(
    h_map: np.ndarray,
    g_map: np.ndarray,
    settings: AccuracySettings = PAPER_ACCURACY,
    *,
    h_rank: np.ndarray | None = None,
) -> float:
    """The paper's accuracy of one image: the accurate fraction of H's top pixels.

    Args:
        h_map: Hypothesis' probability map H, shape (H, W), in [0, 1].
        g_map: Full model's probability map G, same shape.
        settings: The measure's settings (paper's by default).
        h_rank: Map that ranks H's pixels (e.g. its logit), default ``h_map``.

    Returns:
        Fraction in [0, 1].
    """
    return float(np.mean(accurate_pixels(h_map, g_map, settings, h_rank=h_rank)))


def top_k_precision(prob: np.ndarray, mask: np.ndarray, k: int = 15) -> float:
    """Fraction of the map's k highest pixels that lie on the ground-truth grasp region.

    Args:
        prob: Probability map (or its logit, which ranks without saturating), shape (H, W).
        mask: Ground-truth grasp region, shape (H, W) bool.
        k: Number of top pixels (paper's measure uses 15).

    Returns:
        Fraction in [0, 1].
    """
    mask = np.asarray(mask, dtype=bool)
    if mask.shape != np.shape(prob):
        raise ValueError(f"mask shape {mask.shape} differs from map shape {np.shape(prob)}")
    pix = top_pixels(prob, k)
    return float(np.mean(mask[pix[:, 0], pix[:, 1]]))


def roc_auc(
    score: np.ndarray,
    mask: np.ndarray,
    *,
    max_negatives: int | None = None,
    rng: np.random.Generator | None = None,
) -> float:
    """ROC-AUC of a score map (probability or logit) against the grasp mask, pixel-wise.

    Args:
        score: Score map, any shape; higher = more likely a good grasping point.
        mask: Ground-truth grasp region, same shape, bool.
        max_negatives: Score all positives but at most this many random negatives
            (an unbiased estimate; sklearn's exact AUC costs ~0.2 s on 307,200 pixels).
        rng: Draws the negatives (required with ``max_negatives``).

    Returns:
        Area under the ROC curve in [0, 1], or NaN when the mask is all one class.
    """
    mask = np.asarray(mask, dtype=bool).ravel()
    score = np.asarray(score).ravel()
    if mask.all() or not mask.any():
        return float("nan")
    negatives = np.flatnonzero(~mask)
    if max_negatives is not None and len(negatives) > max_negatives:
        if rng is None:
            raise ValueError("roc_auc needs an rng to subsample negatives")
        keep = np.concatenate([np.flatnonzero(mask), rng.choice(negatives, max_negatives, False)])
        mask, score = mask[keep], score[keep]
    return float(roc_auc_score(mask, score.astype(np.float64)))


# Negatives scored per image by the whole-image ROC-AUC (all positives are kept).
AUC_NEGATIVES = 20_000
# Top pixels this close to the image edge [px] count as "at the border" (a diagnostic:
# the filters' reflected border makes strong edges there).
BORDER_PX = 2
IMAGE_MEASURES = ("top_h", "precision", "auc", "auc_object", "on_object", "at_border")


@dataclass(frozen=True)
class ImageScore:
    """Every measure of one evaluated image, per feature set.

    Attributes:
        split: "synthetic" or "novel".
        index: Entry index in its dataset.
        cls: Class name.
        accuracy: Paper's accuracy against the reference set, per other set.
        top_h: Mean probability of each set's top pixels.
        precision: Top-k precision on the grasp mask, per set.
        auc: Pixel ROC-AUC over the image (negatives subsampled), per set.
        auc_object: Pixel ROC-AUC over the object's pixels, per set.
        on_object: Share of the top pixels on the object's silhouette, per set.
        at_border: Share of the top pixels within ``BORDER_PX`` of the image edge, per set.
    """

    split: str
    index: int
    cls: str
    accuracy: dict[str, float]
    top_h: dict[str, float]
    precision: dict[str, float]
    auc: dict[str, float]
    auc_object: dict[str, float]
    on_object: dict[str, float]
    at_border: dict[str, float]


def score_maps(
    logits: dict[str, np.ndarray],
    grasp: np.ndarray,
    obj: np.ndarray,
    rng: np.random.Generator,
    *,
    reference: str = "full",
    settings: AccuracySettings = PAPER_ACCURACY,
    split: str = "",
    index: int = -1,
    cls: str = "",
) -> ImageScore:
    """All measures of one image from each set's logit map.

    Pixels are ranked on the logit (the probability's order, without float32
    saturation); probabilities are its float64 sigmoid.

    Args:
        logits: Logit map per set name, each shape (H, W); must include ``reference``.
        grasp: Ground-truth grasp region, shape (H, W) bool.
        obj: The object's silhouette, shape (H, W) bool.
        rng: Draws the whole-image AUC's negatives (one subsample shared by all sets).
        reference: The set the paper's measure compares against (G).
        settings: The paper's measure.
        split, index, cls: Identify the image in the result.

    Returns:
        The image's scores.
    """
    z = {name: np.asarray(m, dtype=np.float64) for name, m in logits.items()}
    probs = {name: 1.0 / (1.0 + np.exp(-np.clip(m, -700.0, 700.0))) for name, m in z.items()}
    g = probs[reference]
    seed = int(rng.integers(2**63))
    out: dict[str, dict[str, float]] = {k: {} for k in ("accuracy", *IMAGE_MEASURES)}
    rows, cols = grasp.shape
    for name, logit in z.items():
        h = probs[name]
        if name != reference:
            out["accuracy"][name] = paper_accuracy(h, g, settings, h_rank=logit)
        pix = top_pixels(logit, settings.top_k)
        out["top_h"][name] = float(h[pix[:, 0], pix[:, 1]].mean())
        out["precision"][name] = top_k_precision(logit, grasp, settings.top_k)
        out["auc"][name] = roc_auc(
            logit, grasp, max_negatives=AUC_NEGATIVES, rng=np.random.default_rng(seed)
        )
        out["auc_object"][name] = roc_auc(logit[obj], grasp[obj]) if obj.any() else float("nan")
        out["on_object"][name] = float(np.mean(obj[pix[:, 0], pix[:, 1]]))
        edge = np.minimum.reduce([pix[:, 0], pix[:, 1], rows - 1 - pix[:, 0], cols - 1 - pix[:, 1]])
        out["at_border"][name] = float(np.mean(edge < BORDER_PX))
    return ImageScore(split, index, cls, **out)


def per_class(scores: Sequence[ImageScore], measure: str, name: str) -> dict[str, float]:
    """Mean of one measure of one set per class (first-seen order) and over all ("All").

    Args:
        scores: Image scores.
        measure: An ImageScore field (``accuracy``, ``precision``, ...).
        name: Feature-set name.

    Returns:
        Class -> mean over its images (NaN values skipped); "All" pools every image.
    """
    groups: dict[str, list[float]] = {}
    for sc in scores:
        groups.setdefault(sc.cls, []).append(getattr(sc, measure)[name])
    result = {cls: _nanmean(v) for cls, v in groups.items()}
    result["All"] = _nanmean([getattr(sc, measure)[name] for sc in scores])
    return result


def class_counts(scores: Sequence[ImageScore]) -> dict[str, int]:
    """Images per class (first-seen order) and in all ("All")."""
    counts: dict[str, int] = {}
    for sc in scores:
        counts[sc.cls] = counts.get(sc.cls, 0) + 1
    counts["All"] = len(scores)
    return counts


def _nanmean(values) -> float:
    """Mean of the finite values; NaN (without a warning) when there are none."""
    a = np.asarray(values, dtype=float)
    a = a[np.isfinite(a)]
    return float(a.mean()) if a.size else float("nan")

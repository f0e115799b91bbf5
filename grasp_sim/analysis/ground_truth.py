"""Ground-truth measures of a map: top-k precision and ROC-AUC against the grasp mask.

They say whether a map is right, where the paper's measure (``paper_measure``) only
says whether a hypothesis agrees with the full model.
"""

from __future__ import annotations

import numpy as np
from sklearn.metrics import roc_auc_score

from grasp_sim.analysis.paper_measure import top_pixels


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

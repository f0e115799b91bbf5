"""Reading a probability map: the best pixels and the good grasping points."""

from __future__ import annotations

import numpy as np


def top_k(prob: np.ndarray, k: int) -> list[tuple[int, int, float]]:
    """The k most probable pixels, best first (ties: lower row, then lower column).

    Args:
        prob: Probability map, shape (H, W).
        k: How many (at most H * W are returned).

    Returns:
        List of (u, v, p): column, row, probability.
    """
    prob = np.asarray(prob)
    flat = prob.ravel()
    k = max(0, min(int(k), flat.size))
    if k == 0:
        return []
    # The k-th largest value; ties at it go to the lowest raster indices, so the result
    # depends on the map alone.
    kth = np.partition(flat, flat.size - k)[flat.size - k]
    above = np.flatnonzero(flat > kth)
    tied = np.flatnonzero(flat == kth)[: k - len(above)]
    chosen = np.concatenate([above, tied])
    chosen = chosen[np.lexsort((chosen, -flat[chosen]))]
    rows, cols = np.unravel_index(chosen, prob.shape)
    return [(int(u), int(v), float(flat[i])) for u, v, i in zip(cols, rows, chosen, strict=True)]


def good_points(prob: np.ndarray, threshold: float) -> np.ndarray:
    """Pixels whose probability reaches ``threshold``, shape (N, 2) int of (v, u), raster order."""
    return np.argwhere(np.asarray(prob) >= threshold).astype(np.int64)

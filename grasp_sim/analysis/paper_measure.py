"""The paper's accuracy measure (section V.A): top pixels of H against G in a window.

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
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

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

"""Speed against feature count (the paper's section V.B, Figure 4).

The paper times a C++/OpenCV implementation from the acquisition of a 640x480 image
to all its good grasping points: about 8 s with ~500 features, under 1 s with 54,
falling linearly with the feature count. grasp_sim times its two classification
paths on one 640x480 image:

* ``dense``: the probability map by correlating each filter's energy map with that
  filter's window of weights (``GraspClassifier.probability_map``), then the good
  points above a threshold — the whole image, timed directly.
* ``materialized``: building every pixel's feature vector (``vision.materialize``)
  and multiplying by theta, the textbook way the paper describes. It is timed on two
  bands of whole image rows, a single row (n1 = 640 pixels: about the per-image
  filtering alone) and ``subset_rows[1]`` rows (n2), and extrapolated linearly,
  t(N) = a + b N, to the image's N = 307,200 pixels (a: the per-image filtering,
  b: per-pixel gather and product); rows of the result say so. Row bands keep the
  memory access of a whole-image run (``vision.materialized_logit_map`` works in row
  chunks); for the named sets the whole image is also timed directly
  (``whole_image_s``) to check the extrapolation.

Each is timed for every named feature set and for a sweep of random filter subsets
at windows 5 and 3, with OpenCV limited to ``threads`` threads (1 by default, like
the paper's single process) and the best of ``repeats`` rounds kept (rounds interleave
all points, so a burst of load from other processes spoils one round, not one point).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass

import numpy as np

from grasp_sim.analysis.paper import TIMING_IMAGE_SHAPE

# Threshold of "good grasping points" for the timed pipeline (the paper's Figure 3 uses 98%).
GOOD_THRESHOLD = 0.98


@dataclass(frozen=True)
class TimingSettings:
    """How Figure 4 is measured.

    Attributes:
        repeats: Runs per materialized point; the fastest is kept.
        dense_repeats: Runs per dense point (tens of ms each, so more runs are cheap).
        subset_rows: (r1, r2) image rows in the materialized path's two timed bands.
        check_whole: Also time the materialized path on the whole image for named sets.
        sweep_filters: Filter counts of the subset sweep (each at windows 5 and 3).
        sweep_windows: Windows of the sweep [px].
        threads: OpenCV threads while timing (restored afterwards).
    """

    repeats: int = 5
    dense_repeats: int = 9
    subset_rows: tuple[int, int] = (1, 48)
    check_whole: bool = True
    sweep_filters: tuple[int, ...] = (1, 2, 4, 6, 8, 10, 12, 14, 16, 18, 20)
    sweep_windows: tuple[int, ...] = (5, 3)
    threads: int = 1


QUICK_TIMING = TimingSettings(
    repeats=1, dense_repeats=3, subset_rows=(1, 8), check_whole=False, sweep_filters=(2, 10, 20)
)


@dataclass(frozen=True)
class TimingPoint:
    """Seconds to classify one 640x480 image.

    Attributes:
        label: Feature-set name or sweep label (``5x5/12f``).
        kind: ``"set"`` (a named feature set) or ``"sweep"`` (a filter subset).
        path: ``"dense"`` or ``"materialized"``.
        n_features: Feature dimension.
        seconds: Seconds per image (extrapolated when ``scaled``).
        pixels_timed: Pixels actually classified in the largest timed run.
        scaled: Whether ``seconds`` is extrapolated from pixel subsets.
        whole_image_s: Directly timed whole-image seconds (materialized check), or None.
    """

    label: str
    kind: str
    path: str
    n_features: int
    seconds: float
    pixels_timed: int
    scaled: bool
    whole_image_s: float | None = None

    def to_dict(self) -> dict:
        """Plain dict (for tables and figures)."""
        return asdict(self)


def best_time(fn: Callable[[], object], repeats: int) -> float:
    """Fastest wall-clock time of ``repeats`` calls of ``fn`` [s]."""
    best = float("inf")
    for _ in range(max(1, repeats)):
        start = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - start)
    return best


def linear_fit(x: Sequence[float], y: Sequence[float]) -> tuple[float, float, float]:
    """Least-squares line y = intercept + slope x.

    Returns:
        (slope, intercept, r²); r² is 1 for fewer than three points on a line.
    """
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    slope, intercept = np.polyfit(x, y, 1)
    resid = y - (intercept + slope * x)
    total = np.sum((y - y.mean()) ** 2)
    r2 = 1.0 - float(np.sum(resid**2) / total) if total > 0 else 1.0
    return float(slope), float(intercept), r2


def timing_image(rng: np.random.Generator) -> np.ndarray:
    """A 640x480 test image: smooth shapes on noise (the timing does not depend on content)."""
    rows, cols = TIMING_IMAGE_SHAPE
    image = rng.integers(0, 256, (rows, cols, 3), dtype=np.uint8)
    image[rows // 4 : rows // 2, cols // 4 : cols // 2] = (200, 120, 40)
    return image


def sweep_feature_sets(settings: TimingSettings, rng: np.random.Generator) -> list:
    """Random subsets of the paper's 20 filters at each sweep window.

    Returns:
        ``vision.FeatureSet`` objects named ``<w>x<w>/<k>f``.
    """
    from grasp_sim.vision import PAPER_FILTERS, FeatureSet

    sets = []
    for window in settings.sweep_windows:
        for k in settings.sweep_filters:
            chosen = rng.choice(len(PAPER_FILTERS), size=min(k, len(PAPER_FILTERS)), replace=False)
            filters = tuple(PAPER_FILTERS[i] for i in sorted(chosen))
            sets.append(FeatureSet(f"{window}x{window}/{k}f", filters, window))
    return sets


@dataclass(frozen=True)
class _Job:
    """The timed calls of one classifier (dense, the two row bands, the whole-image check)."""

    label: str
    kind: str
    dim: int
    calls: dict[str, Callable[[], object]]
    band_pixels: tuple[int, int]


def _job(classifier, image: np.ndarray, settings: TimingSettings, rng, label: str, kind: str):
    from grasp_sim.vision import good_points, materialize, materialized_logit_map

    fs, energy, bias = classifier.feature_set, classifier.energy, classifier.bias
    theta = classifier.theta.astype(np.float32)
    height, width = image.shape[:2]

    def dense() -> None:
        good_points(classifier.probability_map(image), GOOD_THRESHOLD)

    def band(pixels: np.ndarray) -> Callable[[], None]:
        def run() -> None:
            logit = materialize(image, fs, pixels, energy=energy) @ theta
            prob = 1.0 / (1.0 + np.exp(-np.clip(logit + bias, -80, 80)))
            _ = pixels[prob >= GOOD_THRESHOLD]

        return run

    calls: dict[str, Callable[[], object]] = {"dense": dense}
    counts = []
    for n, rows in enumerate(settings.subset_rows):
        rows = min(rows, height)
        first = int(rng.integers(0, height - rows + 1))
        v = np.repeat(np.arange(first, first + rows), width)
        pixels = np.stack([v, np.tile(np.arange(width), rows)], axis=1).astype(np.int64)
        counts.append(len(pixels))
        calls[f"band{n}"] = band(pixels)
    if settings.check_whole and kind == "set":
        calls["whole"] = lambda: materialized_logit_map(
            image, fs, classifier.theta, bias, energy=energy
        )
    return _Job(label, kind, fs.dim, calls, (counts[0], counts[1]))


def _points(job: _Job, best: dict[str, float], n_image: int) -> list[TimingPoint]:
    """Dense point and extrapolated materialized point from a job's best times."""
    (n1, n2), t1, t2 = job.band_pixels, best["band0"], best["band1"]
    per_pixel = max((t2 - t1) / max(n2 - n1, 1), 0.0)
    fixed = max(t1 - per_pixel * n1, 0.0)
    return [
        TimingPoint(job.label, job.kind, "dense", job.dim, best["dense"], n_image, False),
        TimingPoint(
            job.label, job.kind, "materialized", job.dim, fixed + per_pixel * n_image, n2,
            True, best.get("whole"),
        ),
    ]  # fmt: skip


def timing_sweep(
    classifiers: dict,
    settings: TimingSettings,
    rng: np.random.Generator,
) -> list[TimingPoint]:
    """Figure 4's points: every named classifier and every sweep subset, both paths.

    Every call is timed once per round and the rounds are repeated, keeping each call's
    fastest time: a burst of load from other processes then spoils one round of many
    points rather than every run of one point.

    Args:
        classifiers: Named ``vision.GraspClassifier`` objects (e.g. the trained five).
        settings: Timing settings.
        rng: Random generator (test image, row bands, sweep subsets and weights).

    Returns:
        Timing points (dense, then materialized, per classifier), named sets first.
    """
    import cv2

    from grasp_sim.vision import GraspClassifier

    image = timing_image(rng)
    jobs = [_job(clf, image, settings, rng, name, "set") for name, clf in classifiers.items()]
    for fs in sweep_feature_sets(settings, rng):
        # Weights do not change the work done; small random ones keep logits finite.
        clf = GraspClassifier(fs, rng.normal(scale=1e-3, size=fs.dim), 0.0)
        jobs.append(_job(clf, image, settings, rng, fs.name, "sweep"))
    best = [dict.fromkeys(job.calls, float("inf")) for job in jobs]
    previous = cv2.getNumThreads()
    cv2.setNumThreads(settings.threads)
    try:
        for round_ in range(max(settings.repeats, settings.dense_repeats)):
            for job, times in zip(jobs, best, strict=True):
                for key, call in job.calls.items():
                    if round_ < (settings.dense_repeats if key == "dense" else settings.repeats):
                        times[key] = min(times[key], best_time(call, 1))
    finally:
        cv2.setNumThreads(previous)
    n_image = image.shape[0] * image.shape[1]
    return [p for job, times in zip(jobs, best, strict=True) for p in _points(job, times, n_image)]


def path_fits(points: Sequence[TimingPoint]) -> dict[str, tuple[float, float, float]]:
    """Linear fit of seconds on feature count per path, over the sweep and the sets."""
    fits = {}
    for path in sorted({p.path for p in points}):
        rows = [p for p in points if p.path == path]
        if len({p.n_features for p in rows}) >= 2:
            fits[path] = linear_fit([p.n_features for p in rows], [p.seconds for p in rows])
    return fits

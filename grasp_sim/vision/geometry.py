"""A grasp-point classifier that sees where a pixel lies on the object's 3-D shape.

The filter bank's 5x5 window at a pixel sees texture and edges, not where the pixel's point
lies on the object; under physical labels (where this hand's grasp holds) that is what
decides the outcome. This classifier gives the same maximum-likelihood logistic regression
four facts of the pixel's 3-D point, all of which a stereo head can measure:

    ``height``: above the table [m];
    ``towards_hand``: how far the point lies towards the approaching hand from the middle
        of the object (-y in the world: the hand comes from -y) [m];
    ``across_approach``: its offset across the approach (+x) from that middle [m];
    ``off_axis``: its horizontal distance from the object's vertical axis through the
        middle [m];

with their squares and products (a grasp is lost both too low and too high). The middle
of the object is the mean (x, y) of the points seen on it: in training the true points of
the image's candidates on the object (a uniform sample of its visible surface), in an
episode the stereo points of the largest region standing ``min_height_m`` above the table
plane the stereo points show (:func:`table_plane`, :func:`object_region`).

Model file: one ``.npz`` (read with ``allow_pickle=False``) holding ``format_version``,
``model_kind`` (``"stereo_geometry"``), ``powers`` (terms, 4), ``mean`` and ``scale``
(terms,) of the standardisation, ``theta`` (terms,), ``bias``, ``fingerprint`` and the JSON
strings ``metrics`` and ``metadata`` (``pick_threshold``, ``table_z``, ``min_height_m``).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from grasp_sim.exceptions import ModelFileError
from grasp_sim.vision.classifier import (
    GEOMETRY_MODEL_KIND,
    check_pick_threshold,
    is_geometry_model,
    load_model,
    metadata_json,
    read_model_arrays,
    write_model_arrays,
)

GEOMETRY_FEATURES = ("height", "towards_hand", "across_approach", "off_axis")
MODEL_KIND = GEOMETRY_MODEL_KIND  # ``model_kind`` of its files, ``features`` of its records
GEOMETRY_FORMAT_VERSION = 1
MIN_HEIGHT_M = 0.015  # stereo points this far above the table are taken as the object's
MAX_HEIGHT_M = 0.5  # ... and no further (the arm above the table, a mismatch's far point)
MAX_DEGREE = 2  # the polynomial's degree (a model file may not hold a higher one)
BAND_PX = 12  # the map covers the object and this band around it (the labels' off-object band)
_KEYS = (
    "format_version",
    "model_kind",
    "powers",
    "mean",
    "scale",
    "theta",
    "bias",
    "fingerprint",
    "metrics",
    "metadata",
)


def point_features(points: np.ndarray, middle_xy: np.ndarray, floor) -> np.ndarray:
    """The four facts of :data:`GEOMETRY_FEATURES` of world points (N, 3) [m], (N, 4) [m];
    ``floor`` is the table's height under them [m]: one number, or (N,) (a fitted plane)."""
    p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    across = p[:, 0] - middle_xy[0]
    towards = middle_xy[1] - p[:, 1]
    return np.column_stack([p[:, 2] - floor, towards, across, np.hypot(across, towards)])


TABLE_FIT_POINTS = 4000  # stereo points the table plane is fitted to
TABLE_FIT_TOL_M = 0.004  # a point within this of the plane is the table's


def table_plane(points: np.ndarray, table_z: float) -> np.ndarray:
    """The table as the points see it: (a, b, c) of z = a x + b y + c [m], fitted to a
    (H, W, 3) map by RANSAC (scikit-learn's ``RANSACRegressor``, fixed seeds; the table fills
    most of the view); the level plane at ``table_z`` where fewer than 100 points have a
    depth or no plane gathers a consensus.

    A stereo head's believed pose is off by its hand-eye error (a few mm and a fraction of a
    degree here): the table it sees lies up to ~1.5 cm below the true one and tilted, so a
    height above the nominal table would lose flat objects and find the table's far side.
    """
    from sklearn.linear_model import LinearRegression, RANSACRegressor

    level = np.array([0.0, 0.0, float(table_z)])
    flat = points.reshape(-1, 3)
    valid = np.flatnonzero(np.isfinite(flat).all(axis=1))
    if len(valid) < 100:
        return level
    pick = np.random.default_rng(0).choice(valid, min(TABLE_FIT_POINTS, len(valid)), replace=False)
    ransac = RANSACRegressor(LinearRegression(), residual_threshold=TABLE_FIT_TOL_M, random_state=0)
    try:
        fit = ransac.fit(flat[pick, :2], flat[pick, 2]).estimator_
    except ValueError:  # no consensus (scikit-learn raises): no table in view
        return level
    return np.array([*fit.coef_, fit.intercept_], dtype=np.float64)


def plane_height(plane: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Height [m] of the plane (a, b, c) of :func:`table_plane` under points (..., 3),
    (...,): the table's floor under each (NaN where a point has none)."""
    return plane[0] * points[..., 0] + plane[1] * points[..., 1] + plane[2]


def fill_object_points(points: np.ndarray, region: np.ndarray) -> np.ndarray:
    """Points with the holes of the object filled: a pixel of the object's closed region
    (a 9x9 closing, holes filled) without a point takes the nearest point of the region.

    Block matching finds no disparity on a blank face (a calculator's top, a mug's plain
    side): without the fill those pixels would have no facts and a map of 0. Chosen on the
    held-out synthetic images (99 of the 1,000-image set): the stereo map's ROC-AUC near the
    object 0.670 without, 0.716 with; picks that held 68/99 either way.
    """
    import cv2
    from scipy import ndimage

    closed = cv2.morphologyEx(region.astype(np.uint8), cv2.MORPH_CLOSE, np.ones((9, 9), np.uint8))
    closed = ndimage.binary_fill_holes(closed.astype(bool))
    have = region & np.isfinite(points).all(axis=2)
    _, (iv, iu) = ndimage.distance_transform_edt(~have, return_indices=True)
    out = points.copy()
    hole = closed & ~np.isfinite(points).all(axis=2)
    out[hole] = points[iv[hole], iu[hole]]
    return out


def object_region(heights: np.ndarray, min_height_m: float) -> np.ndarray | None:
    """The object in a (H, W) map of heights above the table [m] (NaN: no point): the largest
    8-connected region of pixels between ``min_height_m`` and :data:`MAX_HEIGHT_M` up, after
    a 3x3 opening, (H, W) bool; None when there is none.

    Block matching on a textured table finds false matches that float above it in small
    patches; the object is one large region (thousands of pixels at 640x480).
    """
    import cv2

    with np.errstate(invalid="ignore"):
        above = np.isfinite(heights) & (heights > min_height_m) & (heights < MAX_HEIGHT_M)
    above = cv2.morphologyEx(above.astype(np.uint8), cv2.MORPH_OPEN, np.ones((3, 3), np.uint8))
    n, labels, stats, _ = cv2.connectedComponentsWithStats(above, connectivity=8)
    if n <= 1:
        return None
    return labels == 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))


@dataclass(frozen=True, eq=False)
class GeometryClassifier:
    """Logistic regression on the polynomial terms of a pixel's 3-D facts.

    Attributes:
        powers: (terms, 4) exponents of each term (scikit-learn's ``PolynomialFeatures``).
        mean, scale: (terms,) standardisation of the terms.
        theta: (terms,) weights on the standardised terms.
        bias: Intercept.
        fingerprint: Hex digest of the training data.
        metrics: Training metrics.
        metadata: Provenance; ``pick_threshold``, ``table_z`` [m] and ``min_height_m``.
    """

    powers: np.ndarray = field(repr=False)
    mean: np.ndarray = field(repr=False)
    scale: np.ndarray = field(repr=False)
    theta: np.ndarray = field(repr=False)
    bias: float
    fingerprint: str = ""
    metrics: dict[str, Any] = field(default_factory=dict)
    metadata: dict[str, Any] = field(default_factory=dict)

    @property
    def pick_threshold(self) -> float | None:
        """The model's own good-point threshold (P(the grasp holds)), or None."""
        value = self.metadata.get("pick_threshold")
        return None if value is None else float(value)

    @property
    def table_z(self) -> float:
        """Height of the table the facts are measured from [m]."""
        return float(self.metadata["table_z"])

    @property
    def min_height_m(self) -> float:
        """Stereo points this far above the table are the object's [m]."""
        return float(self.metadata.get("min_height_m", MIN_HEIGHT_M))

    @classmethod
    def fit(
        cls, X: np.ndarray, y: np.ndarray, *, table_z: float, metadata: dict | None = None
    ) -> GeometryClassifier:
        """Fits the model to facts X (N, 4) and outcomes y (N,) by maximum likelihood
        (scikit-learn's ``LogisticRegression``, its default mild L2 penalty on the
        standardised terms)."""
        from sklearn.linear_model import LogisticRegression
        from sklearn.preprocessing import PolynomialFeatures, StandardScaler

        poly = PolynomialFeatures(MAX_DEGREE, include_bias=False).fit(X)
        terms = poly.transform(X)
        scaler = StandardScaler().fit(terms)
        lr = LogisticRegression(max_iter=3000).fit(scaler.transform(terms), y)
        meta = {"table_z": float(table_z), "min_height_m": MIN_HEIGHT_M, **(metadata or {})}
        return cls(
            poly.powers_.astype(np.int64),
            scaler.mean_,
            scaler.scale_,
            lr.coef_[0].astype(np.float64),
            float(lr.intercept_[0]),
            metadata=meta,
        )

    def probability(self, X: np.ndarray) -> np.ndarray:
        """P(the grasp holds) of facts X (N, 4), (N,) float64."""
        X = np.asarray(X, dtype=np.float64).reshape(-1, len(GEOMETRY_FEATURES))
        terms = np.ones((len(X), len(self.powers)))
        for j, column in enumerate(X.T):
            for k in range(1, int(self.powers[:, j].max(initial=0)) + 1):
                terms[:, self.powers[:, j] >= k] *= column[:, None]
        z = ((terms - self.mean) / self.scale) @ self.theta + self.bias
        return 1.0 / (1.0 + np.exp(-np.clip(z, -80.0, 80.0)))

    def map_facts(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
        """The facts an episode measures: (pixels (H, W) bool within :data:`BAND_PX` of the
        object, their facts (N, 4) [m], NaN where a pixel has no point), or None when no
        object stands on the table. Heights are above the table the points show
        (:func:`table_plane`); the object is :func:`object_region`, its holes filled
        (:func:`fill_object_points`), its middle the mean (x, y) of its points."""
        import cv2

        plane = table_plane(points, self.table_z)
        region = object_region(points[..., 2] - plane_height(plane, points), self.min_height_m)
        if region is None:
            return None
        points = fill_object_points(points, region)
        middle = points[region][:, :2].mean(axis=0)
        side = 2 * BAND_PX + 1
        near = cv2.dilate(region.astype(np.uint8), np.ones((side, side), np.uint8)).astype(bool)
        # The floor under the filled points too: a hole's point is its neighbour's.
        return near, point_features(points[near], middle, plane_height(plane, points[near]))

    def probability_map(self, points: np.ndarray) -> np.ndarray:
        """P(the grasp holds) at every pixel of a (H, W, 3) map of world points [m] (NaN: no
        point), (H, W) float32, from :meth:`map_facts`: 0 further than :data:`BAND_PX` from
        the object (what training's candidates cover: the object and a band around it), where
        a pixel has no point, and everywhere when no object stands on the table."""
        out = np.zeros(points.shape[:2], dtype=np.float32)
        facts = self.map_facts(points)
        if facts is None:
            return out
        near, X = facts
        ok = np.isfinite(X).all(axis=1)
        values = np.zeros(len(X), dtype=np.float32)
        values[ok] = self.probability(X[ok])
        out[near] = values
        return out

    def stereo_map(self, left: np.ndarray, right: np.ndarray, rig) -> np.ndarray:
        """:meth:`probability_map` of a stereo pair (uint8 (H, W, 3) each) matched densely
        through its calibrated ``rig`` (``perception.stereo.triangulate_image``): the map an
        episode makes."""
        from grasp_sim.perception.stereo import triangulate_image

        return self.probability_map(triangulate_image(left, right, rig))

    def save(self, path: str | Path) -> Path:
        """Writes the model file (``.npz``) and returns its path."""
        arrays = {
            "format_version": np.int64(GEOMETRY_FORMAT_VERSION),
            "model_kind": np.str_(MODEL_KIND),
            "powers": self.powers,
            "mean": self.mean,
            "scale": self.scale,
            "theta": self.theta,
            "bias": np.float64(self.bias),
            "fingerprint": np.str_(self.fingerprint),
            "metrics": np.str_(metadata_json(self.metrics)),
            "metadata": np.str_(metadata_json(self.metadata)),
        }
        return write_model_arrays(path, arrays)

    @classmethod
    def load(cls, path: str | Path) -> GeometryClassifier:
        """Reads and validates a model file.

        Raises:
            ModelFileError: Missing, truncated or corrupt, of another kind or version, or
                with arrays of the wrong shapes, exponents that are not integers of degree
                <= 2, non-finite numbers, a non-positive scale, no finite ``table_z``, a
                ``min_height_m`` that is not a positive number, or a bad pick threshold.
        """
        path = Path(path)
        if not path.is_file():
            raise ModelFileError(f"no model file at {path}")
        raw = read_model_arrays(path, _KEYS)
        try:
            version, kind = int(raw["format_version"]), str(raw["model_kind"])
            metrics, metadata = json.loads(str(raw["metrics"])), json.loads(str(raw["metadata"]))
            powers = np.asarray(raw["powers"], dtype=np.int64)
            arrays = [np.asarray(raw[k], dtype=np.float64) for k in ("mean", "scale", "theta")]
            bias = float(raw["bias"])
        except (TypeError, ValueError) as exc:
            raise ModelFileError(f"model file {path} has malformed fields ({exc})") from None
        if kind != MODEL_KIND or version != GEOMETRY_FORMAT_VERSION:
            raise ModelFileError(
                f"model file {path} is a {kind!r} model of version {version}; this grasp_sim "
                f"reads {MODEL_KIND!r} version {GEOMETRY_FORMAT_VERSION}"
            )
        raw_powers = np.asarray(raw["powers"])
        if (
            raw_powers.dtype.kind not in "iu"
            or powers.ndim != 2
            or powers.shape[1] != len(GEOMETRY_FEATURES)
            or len(powers) == 0
            or (powers < 0).any()
            or powers.sum(axis=1).max() > MAX_DEGREE
        ):
            raise ModelFileError(
                f"model file {path}: powers must be (terms, 4) integer exponents of degree at"
                f" most {MAX_DEGREE}"
            )
        n = len(powers)
        if any(a.shape != (n,) for a in arrays):
            raise ModelFileError(f"model file {path}: mean, scale and theta must be ({n},)")
        if not all(np.isfinite(a).all() for a in arrays) or not np.isfinite(bias):
            raise ModelFileError(f"model file {path} holds non-finite numbers")
        if (arrays[1] <= 0).any():
            raise ModelFileError(f"model file {path}: scale must be positive")
        if not isinstance(metadata, dict) or not isinstance(metrics, dict):
            raise ModelFileError(f"model file {path}: metrics and metadata must be JSON objects")
        for key, default in (("table_z", None), ("min_height_m", MIN_HEIGHT_M)):
            value = metadata.get(key, default)
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ModelFileError(f"model file {path}: metadata must give {key} in metres")
            if not np.isfinite(value) or (key == "min_height_m" and value <= 0):
                raise ModelFileError(f"model file {path}: {key} must be finite (and positive)")
        check_pick_threshold(metadata.get("pick_threshold"), f"model file {path}")
        return cls(powers, *arrays, bias, str(raw["fingerprint"]), metrics, metadata)


def load_classifier(path: str | Path, expect: str | None = None):
    """A model file's classifier: a stereo-geometry model (:class:`GeometryClassifier`), or
    a feature set's (:func:`grasp_sim.vision.load_model`, of feature set ``expect`` if
    given: no geometry model is of a feature set).

    Raises:
        ModelFileError: As the two loaders; a geometry model where ``expect`` names a set.
    """
    if is_geometry_model(path):
        if expect is not None:
            raise ModelFileError(f"model file {path} is a {MODEL_KIND} model, not {expect!r}")
        return GeometryClassifier.load(path)
    return load_model(path, expect=expect)  # a feature set's name, or its file

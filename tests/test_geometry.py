"""The stereo-geometry classifier: its facts, fit, model file, map, arm and episode."""

from __future__ import annotations

import zipfile
from pathlib import Path

import numpy as np
import pytest

from grasp_sim import dataset as gd
from grasp_sim.cli import main as cli_main
from grasp_sim.dataset.labels import label_spec
from grasp_sim.episode import EpisodeSettings, models_in_dir, resolve_arm, run_episode
from grasp_sim.episode.sources import GeometrySource
from grasp_sim.exceptions import ModelFileError, UnknownNameError
from grasp_sim.paths import MODELS_DIR
from grasp_sim.vision.geometry import (
    MODEL_KIND,
    GeometryClassifier,
    fill_object_points,
    is_geometry_model,
    load_classifier,
    object_region,
    plane_height,
    point_features,
    table_plane,
)
from grasp_sim.world.layout import TABLE_TOP_Z

SHIPPED = MODELS_DIR / "physical" / "geometry.npz"


def _band_data(rng: np.random.Generator, n: int = 600) -> tuple[np.ndarray, np.ndarray]:
    """Facts of points around an object's middle; a grasp holds between 3 and 8 cm up and
    on the hand's side only (a band and a side no linear score of one fact ranks)."""
    pts = np.column_stack(
        [rng.uniform(-0.05, 0.05, n), rng.uniform(-0.05, 0.05, n), rng.uniform(0, 0.12, n)]
    )
    X = point_features(pts + [0.5, -0.1, TABLE_TOP_Z], np.array([0.5, -0.1]), TABLE_TOP_Z)
    y = ((X[:, 0] > 0.03) & (X[:, 0] < 0.08) & (X[:, 1] > 0)).astype(int)
    return X, y


@pytest.fixture(scope="module")
def fitted() -> GeometryClassifier:
    X, y = _band_data(np.random.default_rng(0))
    return GeometryClassifier.fit(X, y, table_z=TABLE_TOP_Z, metadata={"pick_threshold": 0.5})


def test_facts_are_the_point_relative_to_the_middle() -> None:
    """Height above the table, -y towards the hand, +x across, distance off the axis."""
    X = point_features(np.array([[0.53, -0.14, 0.80]]), np.array([0.5, -0.1]), 0.75)
    assert X[0] == pytest.approx([0.05, 0.04, 0.03, 0.05])


def test_fit_learns_a_band_and_not_noise(fitted: GeometryClassifier) -> None:
    """Held-out AUC > 0.9 on the band; coin-flip outcomes stay at chance; the terms are
    scikit-learn's degree-2 polynomial features."""
    from sklearn.metrics import roc_auc_score
    from sklearn.preprocessing import PolynomialFeatures

    X, y = _band_data(np.random.default_rng(1))
    assert roc_auc_score(y, fitted.probability(X)) > 0.9
    poly = PolynomialFeatures(2, include_bias=False).fit(X)
    assert np.array_equal(fitted.powers, poly.powers_)
    rng = np.random.default_rng(2)
    coin = GeometryClassifier.fit(X, rng.random(len(X)) < 0.5, table_z=TABLE_TOP_Z)
    Xt, _ = _band_data(np.random.default_rng(3))
    assert 0.4 < roc_auc_score(rng.random(len(Xt)) < 0.5, coin.probability(Xt)) < 0.6


def test_model_file_round_trip_and_corruption(fitted: GeometryClassifier, tmp_path: Path) -> None:
    """Saved and loaded, the same probabilities; every broken field is a ModelFileError."""
    path = fitted.save(tmp_path / "geometry.npz")
    assert is_geometry_model(path) and not is_geometry_model(MODELS_DIR / "full.npz")
    X, _ = _band_data(np.random.default_rng(4), 50)
    again = GeometryClassifier.load(path)
    assert np.array_equal(again.probability(X), fitted.probability(X))
    assert again.pick_threshold == 0.5 and again.table_z == TABLE_TOP_Z

    def broken(**fields) -> Path:
        with np.load(path) as z:
            arrays = {k: z[k] for k in z.files}
        arrays.update(fields)
        out = tmp_path / "broken.npz"
        np.savez(out, **arrays)
        return out

    cases = [
        broken(powers=np.int64(2)),
        broken(powers=fitted.powers.astype(float) + 0.5),
        broken(powers=np.vstack([fitted.powers[:-1], [[3, 0, 0, 0]]])),
        broken(powers=np.zeros((0, 4), int), mean=np.zeros(0), scale=np.ones(0), theta=np.zeros(0)),
        broken(metadata=np.str_('{"table_z": NaN}')),
        broken(metadata=np.str_('{"table_z": 0.75, "min_height_m": "x"}')),
        broken(metadata=np.str_('{"table_z": 0.75, "min_height_m": -0.01}')),
        broken(metrics=np.str_("[1, 2]")),
        broken(theta=np.full(len(fitted.theta), np.nan)),
        broken(scale=np.zeros(len(fitted.scale))),
        broken(mean=np.zeros(3)),
        broken(powers=np.zeros((14, 3), int)),
        broken(model_kind=np.str_("other")),
        broken(metadata=np.str_('{"pick_threshold": 0.5}')),
        broken(metadata=np.str_('{"table_z": 0.75, "pick_threshold": 2}')),
    ]
    truncated = tmp_path / "truncated.npz"
    truncated.write_bytes(path.read_bytes()[:100])
    for bad in [*cases, truncated, tmp_path / "missing.npz"]:
        with pytest.raises(ModelFileError):
            GeometryClassifier.load(bad)
    with pytest.raises(ModelFileError, match="not 'full'"):
        load_classifier(path, expect="full")


def test_classify_refuses_a_geometry_model(tmp_path: Path, fitted, capsys) -> None:
    """``classify`` maps one image: a geometry model is one line, exit 2."""
    path = fitted.save(tmp_path / "geometry.npz")
    image = tmp_path / "x.png"
    import cv2

    cv2.imwrite(str(image), np.zeros((48, 64, 3), np.uint8))
    code = cli_main(["classify", str(image), "--model", str(path)])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "stereo_geometry" in err[0]


def _table_with_block(patch: bool = True) -> np.ndarray:
    """A (120, 160) map of world points: the table, a 6 cm block in the middle and, with
    ``patch``, a small false match floating 10 cm up in a corner."""
    v, u = np.mgrid[0:120, 0:160]
    points = np.stack([0.4 + u * 0.002, -0.2 + v * 0.002, np.full(u.shape, TABLE_TOP_Z)], -1)
    points[50:70, 70:90, 2] += 0.06
    if patch:
        points[5:9, 5:9, 2] += 0.10
    points[0, 0] = np.nan
    return points


def test_object_is_the_largest_region_above_the_table(fitted: GeometryClassifier) -> None:
    """A floating speckle is not the object; the map is 0 beyond the band around it and
    everywhere on an empty table."""
    points = _table_with_block()
    region = object_region(points[..., 2] - TABLE_TOP_Z, 0.015)
    assert region.sum() == 400 and region[60, 80] and not region[6, 6]
    prob = fitted.probability_map(points)
    assert prob.dtype == np.float32 and prob.shape == (120, 160)
    assert prob[6, 6] == 0 and prob[0, 0] == 0 and prob[60, 30] == 0 and prob[60, 80] > 0
    flat = points.copy()
    flat[..., 2] = TABLE_TOP_Z
    assert object_region(flat[..., 2] - TABLE_TOP_Z, 0.015) is None
    assert not fitted.probability_map(flat).any()


def test_table_plane_is_fitted_to_what_stereo_sees() -> None:
    """A table seen 1.2 cm low and tilted by 0.5 deg (a hand-eye error) is the floor heights
    are measured from, within a millimetre, block and speckle notwithstanding; the block
    stays the object."""
    points = _table_with_block()
    tilt = np.tan(np.deg2rad(0.5)) * (points[..., 0] - 0.5)
    seen = points.copy()
    seen[..., 2] += tilt - 0.012
    floor = plane_height(table_plane(seen, TABLE_TOP_Z), seen)
    table = np.isfinite(seen[..., 2]) & (points[..., 2] == TABLE_TOP_Z)
    assert np.abs(floor - (TABLE_TOP_Z + tilt - 0.012))[table].max() < 0.001
    assert object_region(seen[..., 2] - floor, 0.01).sum() == 400
    assert table_plane(np.full((10, 10, 3), np.nan), 0.7).tolist() == [0.0, 0.0, 0.7]


def test_fill_gives_a_blank_face_its_neighbours_points(fitted: GeometryClassifier) -> None:
    """Pixels of the object without a disparity take the nearest point of the object, and
    their height is measured from the tilted table under that point (6 cm, as the block's
    other pixels); the table's holes stay holes."""
    points = _table_with_block(patch=False)
    points[58:62, 78:82] = np.nan  # a blank patch on the block
    region = object_region(points[..., 2] - TABLE_TOP_Z, 0.015)
    filled = fill_object_points(points, region)
    assert np.isfinite(filled[58:62, 78:82]).all()
    assert filled[60, 80, 2] == pytest.approx(TABLE_TOP_Z + 0.06)
    assert np.isnan(filled[0, 0]).all()
    tilted = points.copy()
    tilted[..., 2] += np.tan(np.deg2rad(0.5)) * (points[..., 0] - 0.5) - 0.012
    near, X = fitted.map_facts(tilted)
    heights = np.full(near.shape, np.nan)
    heights[near] = X[:, 0]
    assert heights[58:62, 78:82] == pytest.approx(0.06, abs=5e-4)
    assert heights[51, 71] == pytest.approx(0.06, abs=5e-4)


def test_arm_of_a_geometry_model(tmp_path: Path, fitted: GeometryClassifier) -> None:
    """A model file of this kind makes a geometry arm under any name but a feature set's;
    ``--models DIR`` finds it by the arm's name; ``geometry`` alone is the shipped file."""
    path = fitted.save(tmp_path / "geometry.npz")
    arm = resolve_arm("geometry", str(path))
    assert (arm.kind, arm.features) == ("model", MODEL_KIND)
    assert isinstance(arm.source(), GeometrySource)
    with pytest.raises(ModelFileError):
        resolve_arm("full", str(path))
    assert models_in_dir(["geometry", "oracle", "silhouette"], tmp_path) == {"geometry": str(path)}
    shipped = resolve_arm("geometry")  # no file given: the shipped one
    assert shipped.model == str(SHIPPED) and shipped.features == MODEL_KIND
    with pytest.raises(UnknownNameError):  # any other name needs a file
        resolve_arm("geometric")


def test_episode_with_the_shipped_geometry_model() -> None:
    """One bumblebee2 episode with the shipped model: the map has good points, the pick's
    stereo point lies within 3 cm of the true surface point, and the same seed gives the
    same record."""
    source = GeometrySource("geometry", GeometryClassifier.load(SHIPPED))
    settings = EpisodeSettings(perception="bumblebee2")
    record = run_episode("mug", source, 3, settings)
    assert record.grasp_pixel is not None, record.failure
    assert record.extra["max_prob"] > 0.5 and record.extra["n_good_points"] > 0
    assert record.grasp_point_error_m < 0.03
    again = run_episode("mug", source, 3, settings)
    assert (again.success, again.failure, again.grasp_pixel) == (
        record.success,
        record.failure,
        record.grasp_pixel,
    )


@pytest.fixture(scope="module")
def labelled(tmp_path_factory) -> gd.Dataset:
    """Three tiny mug images, 12 candidates each, grasped physically."""
    out = tmp_path_factory.mktemp("geo") / "ds"
    return gd.generate(
        out, per_class=3, seed=2, classes=["mug"], width=160, height=120,
        perception="ideal", labels=label_spec("physical", candidates=12),
    )  # fmt: skip


def test_cli_trains_and_scores_a_geometry_model(labelled: gd.Dataset, tmp_path: Path) -> None:
    """``train --features geometry`` writes a model (its training metrics inside) that the
    AUC report scores over every candidate."""
    from grasp_sim.analysis.outcomes import outcome_auc

    code = cli_main(
        ["train", "--data", str(labelled.root), "--features", "geometry", "--labels",
         "physical", "--fraction", "0.6", "--out", str(tmp_path), "--seed", "0"]
    )  # fmt: skip
    assert code == 0
    clf = load_classifier(tmp_path / "geometry.npz")
    assert isinstance(clf, GeometryClassifier) and clf.fingerprint == labelled.fingerprint
    assert clf.metadata["training"]["n_train_images"] == 2
    assert clf.metrics["n_train_images"] == 2 and clf.metrics["feature_set"] == MODEL_KIND
    auc = outcome_auc(clf, labelled, range(len(labelled)))
    assert auc["n"] == 36 and 0.0 <= auc["holds"] <= 1.0


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--features", "geometry", "--labels", "human"], "physical labels only"),
        (["--features", "geometric"], "geometry"),
    ],
)
def test_cli_train_geometry_bad_input_exit_2(
    labelled: gd.Dataset, tmp_path: Path, capsys, args, needle
) -> None:
    """A geometry model of human labels, or a misspelt name (the message lists geometry):
    one line, exit 2."""
    code = cli_main(["train", "--data", str(labelled.root), "--out", str(tmp_path), *args])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and needle in err[0]


def test_shipped_geometry_model_loads() -> None:
    """The shipped model file is whole and carries its held-out scores."""
    clf = GeometryClassifier.load(SHIPPED)
    assert clf.pick_threshold == 0.5 and clf.metadata["heldout"]["roc_auc_near"] > 0.7
    with zipfile.ZipFile(SHIPPED) as archive:
        assert "model_kind.npy" in archive.namelist()


def test_bench_episode_times_a_model_file_arm(tmp_path: Path, capsys) -> None:
    """``bench episode --models DIR`` times the arm of DIR/<features>.npz (one episode); a
    folder without that file is one line, exit 2 (not the shipped file in its place)."""
    args = ["bench", "episode", "--object", "mug", "--features", "geometry", "--repeats", "1"]
    assert cli_main([*args, "--models", str(SHIPPED.parent), "--json"]) == 0
    out = capsys.readouterr().out
    assert '"features": "geometry"' in out and "classify_s" in out
    assert cli_main([*args, "--models", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "geometry.npz" in err[0]

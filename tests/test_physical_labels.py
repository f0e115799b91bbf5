"""Physical grasp labels: equal to an episode's outcome, deterministic, resumable, unmixed."""

from __future__ import annotations

import dataclasses
import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from grasp_sim import dataset as gd
from grasp_sim.cli import main as cli_main
from grasp_sim.dataset.labels import HUMAN, label_spec
from grasp_sim.dataset.physical import GraspLab
from grasp_sim.episode import EpisodeSettings, run_episode
from grasp_sim.episode.picking import choose_grasp_pixel
from grasp_sim.episode.run import episode_streams
from grasp_sim.episode.sources import Pick
from grasp_sim.exceptions import DatasetError
from grasp_sim.perception.camera_chain import observe, scene_settings_for
from grasp_sim.training import TrainSettings, train_feature_set
from grasp_sim.world.objects import get_object
from grasp_sim.world.scene import build_scene

SIZE = (160, 120)  # [px] tiny images: labelling does not depend on the size
CANDIDATES = 3
SEED = 5
LABELS = label_spec("physical", candidates=CANDIDATES)


@dataclasses.dataclass(frozen=True)
class PixelSource:
    """Picks one fixed pixel at its true (snapped) depth: a physical label's grasp."""

    pixel: tuple[int, int]
    name: str = "pixel"

    def propose(self, obs) -> Pick:
        return Pick(pixel=self.pixel, true_depth=True, snap=True)


def _generate(out: Path, labels=LABELS, per_class: int = 1, **kw) -> gd.Dataset:
    args = dict(per_class=per_class, seed=SEED, classes=["mug"], width=SIZE[0], height=SIZE[1])
    return gd.generate(out, perception="ideal", labels=labels, **{**args, **kw})


@pytest.fixture(scope="module")
def two(tmp_path_factory) -> gd.Dataset:
    return _generate(tmp_path_factory.mktemp("phys") / "ds", per_class=2)


@pytest.mark.parametrize(
    ("perception", "size"), [("ideal", (320, 240)), ("bumblebee2", (640, 480))]
)
def test_label_equals_the_episode_from_that_pixel(perception: str, size: tuple[int, int]) -> None:
    """A candidate's label is the outcome of an episode (same seed) picking that pixel."""
    scene_settings = dataclasses.replace(EpisodeSettings().scene, width=size[0], height=size[1])
    settings = EpisodeSettings(perception=perception, scene=scene_settings)
    seed = 3
    scene_rng, _, grasp_rng = episode_streams(seed)
    scene = build_scene(
        get_object("mug"), scene_rng, scene_settings_for(settings.scene, perception)
    )
    try:
        lab = GraspLab(scene, LABELS)
        view = observe(scene, perception, seed)
        v, u = np.nonzero(view.object_mask)
        target = choose_grasp_pixel(view.object_mask)
        other = (int(u[len(u) // 2]), int(v[len(v) // 2]))
        # Another grasp first: each candidate starts from the saved settled state.
        lab.grasp_pixel(view.truth, view.depth, other, np.random.default_rng(0))
        label = lab.grasp_pixel(view.truth, view.depth, target, grasp_rng)
    finally:
        scene.close()
    record = run_episode("mug", PixelSource(target), seed, settings)
    assert record.grasp_point_world == pytest.approx(label.point.tolist(), abs=0)
    assert (record.success, record.failure) == (label.success, label.failure)
    # The labeller stops a grasp whose miss is certain (hold_after_miss off): its end state
    # is the episode's under that setting.
    quick = dataclasses.replace(
        settings, grasp=dataclasses.replace(settings.grasp, hold_after_miss=False)
    )
    assert run_episode("mug", PixelSource(target), seed, quick).lift_m == pytest.approx(
        label.lift_m, abs=1e-9
    )


def test_labels_are_deterministic_per_seed(two: gd.Dataset, tmp_path: Path) -> None:
    """The same seed gives the same candidates and outcomes; the manifest names the grasp."""
    again = _generate(tmp_path / "again", per_class=2)
    assert [again.physical_labels(i) for i in range(2)] == [
        two.physical_labels(i) for i in range(2)
    ]
    assert again.fingerprint == two.fingerprint
    labels = two.physical_labels(0)
    assert len(labels["pixels"]) == CANDIDATES == len(labels["success"])
    assert two.labels_spec["protocol"] == "paper" and two.labels_spec["hand"]
    assert two.entries[0]["holds"] == sum(labels["success"])


def test_interrupted_dataset_resumes_without_relabelling(two: gd.Dataset, tmp_path: Path) -> None:
    """A run cut after one image keeps that image's labels and labels only the rest."""
    out = tmp_path / "cut"
    _generate(out, per_class=2)
    manifest = out / gd.MANIFEST_FILE
    first, second = manifest.read_text().splitlines()
    row = json.loads(second)
    for key in ("image", "mask", "object_mask", "labels"):
        (out / row[key]).unlink()
    manifest.write_text(first + "\n")
    kept = out / json.loads(first)["labels"]
    stamp = kept.stat().st_mtime_ns
    seen: list[int] = []
    ds = _generate(out, per_class=2, progress=lambda done, total: seen.append(done))
    assert seen == [1, 2] and kept.stat().st_mtime_ns == stamp
    assert [ds.physical_labels(i) for i in range(2)] == [two.physical_labels(i) for i in range(2)]


def test_dataset_refuses_another_label_kind_or_protocol(two: gd.Dataset) -> None:
    """One folder holds one label kind and protocol: other arguments are refused."""
    for labels in (HUMAN, label_spec("physical", protocol="touch_retry", candidates=3)):
        with pytest.raises(DatasetError, match="one label kind"):
            _generate(two.root, per_class=2, labels=labels)


def test_manifest_row_of_another_protocol_is_refused(two: gd.Dataset, tmp_path: Path) -> None:
    """A manifest row labelled under another protocol than the header's is refused."""
    out = tmp_path / "mixed"
    shutil.copytree(two.root, out)
    rows = [json.loads(line) for line in (two.root / gd.MANIFEST_FILE).read_text().splitlines()]
    rows[1]["protocol"] = "touch_retry"
    (out / gd.MANIFEST_FILE).write_text("".join(json.dumps(r) + "\n" for r in rows))
    with pytest.raises(DatasetError, match="one label kind and one protocol"):
        _generate(out, per_class=2)


def test_training_fits_the_outcomes_and_refuses_missing_labels(two: gd.Dataset, tmp_path) -> None:
    """--labels physical trains on the candidates; a human dataset has none to train on."""
    _, m = train_feature_set(
        two, "hyp12", rng=np.random.default_rng(0), settings=TrainSettings(0.5, labels="physical")
    )
    assert m.n_train_pixels == CANDIDATES and m.n_eval_pixels == CANDIDATES
    human = _generate(tmp_path / "human", labels=HUMAN, per_class=2)
    with pytest.raises(DatasetError, match="--labels physical or both"):
        train_feature_set(
            human,
            "hyp12",
            rng=np.random.default_rng(0),
            settings=TrainSettings(0.5, labels="physical"),
        )


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--labels", "phys"], "known: both, human, physical"),
        (["--labels", "physical", "--protocol", "grab"], "known: paper, touch_retry"),
        (["--labels", "physical", "--candidates", "0"], "at least 1"),
        (["--labels", "physical", "--background-share", "1.2"], "--background-share"),
        (
            ["--labels", "physical", "--off-object-share", "0.5", "--background-share", "0.5"],
            "candidates on the object",
        ),
    ],
)
def test_cli_bad_label_input_exits_2(tmp_path: Path, capsys, args, needle) -> None:
    """Bad label arguments: one line on stderr and exit 2, nothing written."""
    code = cli_main(["dataset", "--out", str(tmp_path / "x"), *args])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and needle in err[0]
    assert not (tmp_path / "x").exists()


def test_outcome_auc_scores_the_candidates(two: gd.Dataset) -> None:
    """The AUC report reads every candidate of the images and its outcome."""
    from grasp_sim.analysis.outcomes import candidate_logits, geometry_auc, outcome_auc
    from grasp_sim.vision import load_model

    clf = load_model("hyp12")
    logit, y, on, near = candidate_logits(clf, two, [0, 1])
    assert len(logit) == len(y) == len(on) == 2 * CANDIDATES
    assert near.all() and (near >= on).all()  # no background candidates in this set
    assert list(y) == two.physical_labels(0)["success"] + two.physical_labels(1)["success"]
    assert outcome_auc(clf, two, [0, 1])["holds"] == pytest.approx(float(np.mean(y)))
    none = outcome_auc(clf, two, [])  # no images: nothing to score, no error
    assert none["n"] == 0 and np.isnan(none["roc_auc"]) and np.isnan(none["holds"])
    geometry = geometry_auc(two, [0, 1])
    assert set(geometry) == {"height", "towards_hand"}
    assert all(np.isnan(v) or 0.0 <= v <= 1.0 for v in geometry.values())


def test_background_candidates_come_from_the_workspace_beyond_the_band() -> None:
    """Background candidates lie in the workspace, farther off the object than the band, and
    come last; without them the draws are those of a set made before them."""
    from grasp_sim.dataset.labels import OFF_OBJECT_BAND_PX
    from grasp_sim.dataset.physical import near_object, sample_candidates

    obj = np.zeros((240, 320), bool)
    obj[100:140, 140:180] = True
    workspace = np.zeros_like(obj)
    workspace[60:200, 60:300] = True
    spec = label_spec("physical", candidates=20, off_object_share=0.2, background_share=0.25)
    pixels = sample_candidates(obj, spec, np.random.default_rng(1), workspace)
    assert len(pixels) == 20
    on, ring, bg = pixels[:11], pixels[11:15], pixels[15:]
    assert obj[on[:, 1], on[:, 0]].all() and not obj[ring[:, 1], ring[:, 0]].any()
    u, v = bg[:, 0], bg[:, 1]
    assert workspace[v, u].all() and not near_object(obj)[v, u].any()
    band = OFF_OBJECT_BAND_PX * 320 / 640  # the ring lies within the band of the object
    gap = np.maximum(
        np.maximum(140 - ring[:, 0], ring[:, 0] - 179),
        np.maximum(100 - ring[:, 1], ring[:, 1] - 139),
    )
    assert (gap <= band).all()
    plain = label_spec("physical", candidates=20, off_object_share=0.2)
    before = sample_candidates(obj, plain, np.random.default_rng(1))
    assert "background_share" not in plain.identity() and spec.identity()["background_share"]
    assert len(before) == 20 and obj[before[:16, 1], before[:16, 0]].all()
    with pytest.raises(ValueError, match="workspace"):
        sample_candidates(obj, spec, np.random.default_rng(1))


def test_background_labels_are_grasped_and_not_mixed(tmp_path: Path) -> None:
    """A set with background candidates grasps them too (the last of each image's), and a
    run with another background share into it is refused."""
    spec = label_spec("physical", candidates=4, off_object_share=0.0, background_share=0.5)
    ds = _generate(tmp_path / "bg", labels=spec)
    labels = ds.physical_labels(0)
    mask = ds.object_mask(0)
    (u0, v0), (u1, v1) = labels["pixels"][2:]
    assert not mask[v0, u0] and not mask[v1, u1] and len(labels["failure"]) == 4
    assert ds.labels_spec["background_share"] == 0.5
    with pytest.raises(DatasetError):
        _generate(tmp_path / "bg", labels=LABELS)


def test_a_ray_made_set_equals_the_process_made_one(two: gd.Dataset, tmp_path: Path) -> None:
    """--backend ray: Ray tasks render and grasp, this process writes their files; the
    labels, images and fingerprint are those of the process backend's set."""
    ray = _generate(tmp_path / "ray", per_class=2, workers=2, backend="ray")
    assert ray.fingerprint == two.fingerprint
    for i in range(2):
        assert ray.physical_labels(i) == two.physical_labels(i)
        assert np.array_equal(ray.image(i), two.image(i))
    assert (ray.root / gd.MANIFEST_FILE).read_text() == (two.root / gd.MANIFEST_FILE).read_text()


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--address", "127.0.0.1:1"], "--address needs --backend ray"),
        (["--backend", "ray", "--address", "127.0.0.1:1"], "cannot reach the Ray cluster"),
    ],
)
def test_cli_dataset_bad_ray_arguments_exit_2(tmp_path: Path, capsys, args, needle) -> None:
    """A Ray address without the Ray backend, or one nobody answers at: one line, exit 2,
    no folder."""
    code = cli_main(["dataset", "--out", str(tmp_path / "x"), "--per-class", "1", *args])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and needle in err[0]
    assert not (tmp_path / "x").exists()


class _Candidates:
    """Physical labels of made-up candidates: a dataset's three reads the geometry uses."""

    def __init__(self, points: np.ndarray, success: np.ndarray, base=(0.1, -0.2, 0.75)):
        self.entries = [{"object_pose": {"pos": list(base)}}]
        self.labels = {
            "pixels": [[0, 0]] * len(points),
            "points": points.tolist(),
            "success": [int(v) for v in success],
        }

    def physical_labels(self, i: int) -> dict:
        return self.labels

    def object_mask(self, i: int) -> np.ndarray:
        return np.ones((1, 1), bool)  # every candidate (at pixel 0, 0) on the object


def test_candidate_geometry_is_the_point_relative_to_the_object(two: gd.Dataset) -> None:
    """Height, offset towards the hand (-y, along the approach), across it (+x), off the
    axis; near_only drops no candidate of a set without background ones."""
    from grasp_sim.analysis.outcomes import candidate_geometry

    X, y = candidate_geometry(two, [0])
    (bx, by, bz), points = two.entries[0]["object_pose"]["pos"], two.physical_labels(0)["points"]
    x, yy, z = next(p for p in points if p is not None)
    assert X.shape[1] == 4 and len(X) == len(y)
    assert X[0] == pytest.approx([z - bz, by - yy, x - bx, np.hypot(x - bx, yy - by)])
    assert np.array_equal(candidate_geometry(two, [0], near_only=True)[0], X)


def test_geometry_models_learn_a_height_band_and_not_noise() -> None:
    """Outcomes that hold only between 3 and 8 cm up are learnt from the 3-D facts (a band a
    linear score of the height alone cannot rank); coin-flip outcomes are not."""
    from grasp_sim.analysis.outcomes import geometry_auc, geometry_model_auc, geometry_models

    rng = np.random.default_rng(0)
    base = np.array([0.1, -0.2, 0.75])
    fit, test = (
        base + rng.uniform([-0.05, -0.05, 0.0], [0.05, 0.05, 0.12], (400, 3)) for _ in "ab"
    )
    band = lambda p: (p[:, 2] - base[2] > 0.03) & (p[:, 2] - base[2] < 0.08)  # noqa: E731
    models = geometry_models(_Candidates(fit, band(fit)), [0])
    held_out = _Candidates(test, band(test))
    auc = geometry_model_auc(models, held_out, [0])
    assert auc["logistic"] > 0.95 and auc["boosted"] > 0.95
    assert geometry_auc(held_out, [0])["height"] < 0.75
    coin = geometry_models(_Candidates(fit, rng.random(400) < 0.5), [0])
    noise = geometry_model_auc(coin, _Candidates(test, rng.random(400) < 0.5), [0])
    assert all(0.35 < v < 0.65 for v in noise.values())


def test_paired_against_controls_counts_discordant_trials() -> None:
    """An arm that wins 8 trials its control loses (and loses none) is ahead, p < 0.05."""
    records = [
        {"object": "mug", "seed": s, "arm": arm, "features": arm, "success": ok, "failure": None}
        for s in range(10)
        for arm, ok in (("phys", s < 9), ("silhouette", s < 1))
    ]
    from grasp_sim.analysis.outcomes import paired_against

    (row,) = paired_against(records, ["phys"], ["silhouette"])
    assert (row["pairs"], row["arm_only"], row["control_only"]) == (10, 8, 0)
    assert row["diff"] == pytest.approx(0.8) and row["p"] < 0.05


def test_cli_train_unknown_label_kind_exits_2(two: gd.Dataset, tmp_path: Path, capsys) -> None:
    """`grasp-sim train --labels` with an unknown kind: one line, exit 2."""
    code = cli_main(
        ["train", "--data", str(two.root), "--labels", "phisical", "--out", str(tmp_path)]
    )
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "physical" in err[0]


def test_pick_outcomes_replay_the_stored_image(two: gd.Dataset) -> None:
    """Each model's and rule's pick is grasped in the image's scene rendered again."""
    from grasp_sim.analysis.pick_outcomes import RULES, pick_outcomes
    from grasp_sim.vision import model_path

    held = pick_outcomes({"hyp12": str(model_path("hyp12"))}, two, [0, 1])
    assert set(held) == {"hyp12", *RULES}
    for row in held.values():
        assert row["images"] == 2 and 0 <= row["held"] <= 2 - row["no_pick"]


def test_both_labels_train_on_candidates_and_grasp_region(tmp_path: Path) -> None:
    """--labels both: the candidates plus as many pixels sampled from the grasp region."""
    both = _generate(
        tmp_path / "both", labels=label_spec("both", candidates=CANDIDATES), per_class=2
    )
    _, m = train_feature_set(
        both, "hyp12", rng=np.random.default_rng(0), settings=TrainSettings(0.5, labels="both")
    )
    assert m.n_train_pixels == 2 * CANDIDATES
    assert both.mask(0).any() and both.label_kind == "both"


def test_scales_add_the_resized_images_pixels(two: gd.Dataset) -> None:
    """--scales 1,0.5 trains on every labelled pixel twice: at full and at half size."""
    settings = TrainSettings(0.5, labels="physical", scales=(1.0, 0.5))
    clf, m = train_feature_set(two, "hyp12", rng=np.random.default_rng(0), settings=settings)
    assert m.n_train_pixels == 2 * CANDIDATES and m.n_eval_pixels == CANDIDATES
    assert list(clf.metadata["training"]["scales"]) == [1.0, 0.5]


def test_cli_bad_scales_exit_2(two: gd.Dataset, tmp_path: Path, capsys) -> None:
    """`grasp-sim train --scales` outside [0.1, 1] or not numbers: one line, exit 2."""
    for bad in ("1,2", "1,x"):
        code = cli_main(
            ["train", "--data", str(two.root), "--labels", "physical", "--scales", bad,
             "--out", str(tmp_path)]
        )  # fmt: skip
        err = capsys.readouterr().err.strip().splitlines()
        assert code == 2 and len(err) == 1 and "--scales" in err[0]


def test_bench_dataset_physical_reports_rates_and_the_grasps_physics(capsys) -> None:
    """`bench dataset --labels physical`: one image of two candidates with one worker, then
    one image profiled in the process; the rate counts the candidates it labelled."""
    code = cli_main(
        ["bench", "dataset", "--labels", "physical", "--workers", "1", "--images", "1"]
        + ["--candidates", "2", "--json"]
    )
    (row,) = json.loads(capsys.readouterr().out)
    assert code == 0 and row["workers"] == 1 and row["images"] == 1 and row["candidates"] == 2
    assert row["candidates_per_s"] == pytest.approx(2 / row["wall_s"], rel=0.02)
    profile = row["profile"]
    assert profile["grasps"] == 2 and profile["grasp_steps_mean"] > 0
    assert profile["steps_per_wall_s"] > 0

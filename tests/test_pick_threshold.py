"""A model file's own good-point threshold: written by training on outcomes, used by episodes."""

from __future__ import annotations

import dataclasses
import io
import json
import zipfile
from pathlib import Path

import numpy as np
import pytest

from grasp_sim.cli import main as cli_main
from grasp_sim.episode import EpisodeSettings, run_episode
from grasp_sim.episode.sources import ClassifierSource
from grasp_sim.exceptions import ConfigError, ModelFileError
from grasp_sim.training import PHYSICAL_PICK_THRESHOLD, TrainSettings
from grasp_sim.vision import GraspClassifier, load_model

SMALL = dataclasses.replace(EpisodeSettings().scene, width=320, height=240)


def _with_threshold(threshold: float | None) -> GraspClassifier:
    clf = load_model("hyp12")
    meta = {k: v for k, v in clf.metadata.items() if k != "pick_threshold"}
    if threshold is not None:
        meta["pick_threshold"] = threshold
    return dataclasses.replace(clf, metadata=meta)


def test_training_on_outcomes_writes_its_operating_point() -> None:
    """Physical labels carry 0.5 unless told otherwise; the others carry none."""
    assert TrainSettings(labels="physical").model_threshold() == PHYSICAL_PICK_THRESHOLD == 0.5
    assert TrainSettings(labels="physical", pick_threshold=0.7).model_threshold() == 0.7
    assert TrainSettings(labels="grasp").model_threshold() is None
    assert TrainSettings(labels="both").model_threshold() is None
    with pytest.raises(ConfigError, match="pick_threshold"):
        TrainSettings(labels="physical", pick_threshold=1.5).model_threshold()
    assert load_model("hyp12").pick_threshold is None  # the shipped models: the paper's 0.98


def test_episode_thresholds_a_map_at_its_models_point() -> None:
    """The same map, the same trial: at the model's 0.5 more pixels are good than at the
    episode's 0.98, the record says which threshold was used, and model_thresholds=False
    holds the map to the episode's."""
    settings = EpisodeSettings(scene=SMALL, perception="ideal")
    own = run_episode("mug", ClassifierSource("low", _with_threshold(0.5)), 4, settings)
    held = run_episode(
        "mug",
        ClassifierSource("low", _with_threshold(0.5)),
        4,
        dataclasses.replace(settings, model_thresholds=False),
    )
    plain = run_episode("mug", ClassifierSource("plain", _with_threshold(None)), 4, settings)
    assert own.extra["threshold"] == 0.5
    assert held.extra["threshold"] == plain.extra["threshold"] == 0.98
    assert own.extra["n_good_points"] > held.extra["n_good_points"]
    assert held.extra["n_good_points"] == plain.extra["n_good_points"]


def test_pick_outcomes_threshold_a_map_at_its_models_point() -> None:
    """The picks report's pixel rule takes the model's own threshold, as an episode does."""
    from grasp_sim.analysis.pick_outcomes import PickLabeller

    prob = np.full((60, 80), 0.6)
    labeller = PickLabeller({}, EpisodeSettings(roi_margin_m=None, min_region_px=1))
    assert labeller.pick(prob, None, 0.5) == (79, 0)
    assert labeller.pick(prob, None, None) is None  # the episode's 0.98
    off = PickLabeller({}, EpisodeSettings(roi_margin_m=None, model_thresholds=False))
    assert off.pick(prob, None, 0.5) is None


@pytest.mark.parametrize("bad", ["0.5", 2.0, 0.0, True])
def test_a_predictors_bad_pick_threshold_is_its_error(bad) -> None:
    """A predictor's Pick with a threshold that is not a number in (0, 1) is refused."""
    from grasp_sim.episode.predictors import as_pick
    from grasp_sim.episode.sources import Pick
    from grasp_sim.exceptions import PredictorError

    prob = np.zeros((4, 4))
    with pytest.raises(PredictorError, match="threshold"):
        as_pick(Pick(prob=prob, threshold=bad), (4, 4), "mine")
    assert as_pick(Pick(prob=prob, threshold=0.4), (4, 4), "mine").threshold == 0.4


def test_cli_episode_threshold_holds_every_map_to_it() -> None:
    """`episode --threshold T` turns the model files' own thresholds off."""
    from grasp_sim.cli import build_parser
    from grasp_sim.cli.episode import settings_from_args

    args = build_parser().parse_args(
        ["episode", "--object", "mug", "--features", "full", "--threshold", "0.9"]
    )
    s = settings_from_args(args)
    assert s.threshold == 0.9 and not s.model_thresholds


def _rewrite_metadata(src: Path, dst: Path, **changes) -> None:
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w") as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename == "metadata.npy":
                arr = np.load(io.BytesIO(data), allow_pickle=False)
                meta = {**json.loads(str(arr)), **changes}
                buf = io.BytesIO()
                np.save(buf, np.str_(json.dumps(meta)))
                data = buf.getvalue()
            zout.writestr(item, data)


@pytest.mark.parametrize("bad", [1.5, 0.0, "high", True])
def test_a_bad_pick_threshold_in_a_model_file_is_refused(tmp_path: Path, bad) -> None:
    """A model file whose pick_threshold is not a number in (0, 1) is a corrupt file."""
    from grasp_sim.vision import model_path

    dst = tmp_path / "hyp12.npz"
    _rewrite_metadata(model_path("hyp12"), dst, pick_threshold=bad)
    with pytest.raises(ModelFileError, match="pick_threshold"):
        GraspClassifier.load(dst)
    good = tmp_path / "ok.npz"
    _rewrite_metadata(model_path("hyp12"), good, pick_threshold=0.6)
    assert GraspClassifier.load(good).pick_threshold == 0.6


@pytest.mark.parametrize("value", ["0", "1", "-0.2"])
def test_cli_train_bad_pick_threshold_exits_2(tmp_path: Path, capsys, value: str) -> None:
    """`train --pick-threshold` outside (0, 1): one line, exit 2, nothing written."""
    out = tmp_path / "models"
    code = cli_main(
        ["train", "--data", str(tmp_path / "none"), "--pick-threshold", value, "--out", str(out)]
    )
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "--pick-threshold" in err[0]
    assert not out.exists()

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
from grasp_sim.exceptions import ModelFileError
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

"""Tests of grasp_sim.experiments.report: summary.md, summary.csv, success.png from a log."""

from __future__ import annotations

import csv
import json

import matplotlib.image
import pytest

from grasp_sim.cli import main
from grasp_sim.experiments import parse_config
from grasp_sim.experiments.report import build_summary, format_table, write_report
from grasp_sim.experiments.runner import EXPERIMENT_FILE, FORMAT, LOG_FILE

EXIT_USER = 2
OBJECTS = ("mug", "box")
FEATURES = ("full", "hyp12", "oracle")
# Successes per (object, feature set) out of TRIALS; hyp12 misses every mug.
SUCCESSES = {("mug", "full"): 4, ("mug", "hyp12"): 0, ("mug", "oracle"): 4,
             ("box", "full"): 3, ("box", "hyp12"): 3, ("box", "oracle"): 4}  # fmt: skip
TRIALS = 4


def _write_log(out_dir, with_experiment=True):
    out_dir.mkdir(exist_ok=True)
    lines = []
    for (obj, fs), k in SUCCESSES.items():
        for i in range(TRIALS):
            ok = i < k
            timings = {"render_s": 0.1, "classify_s": 0.2, "total_s": 1.0 + i}
            lines.append({"object": obj, "features": fs, "seed": i, "trial": i, "success": ok,
                          "failure": None if ok else "missed", "timings": timings})  # fmt: skip
    lines.append({**lines[0], "trial": TRIALS, "success": False, "failure": "error",
                  "error": "ValueError: x", "timings": {}})  # fmt: skip
    (out_dir / LOG_FILE).write_text("".join(json.dumps(r) + "\n" for r in lines))
    if with_experiment:
        config = parse_config(
            {"features": list(FEATURES), "objects": list(OBJECTS), "trials": TRIALS, "seed": 0}
        )
        (out_dir / EXPERIMENT_FILE).write_text(
            json.dumps({"format": FORMAT, "config": config.to_dict()})
        )
    return lines


def test_report_files_hold_the_tallies(tmp_path):
    """summary.md, summary.csv and success.png are written with the log's counts."""
    _write_log(tmp_path)
    write_report(tmp_path)
    md = (tmp_path / "summary.md").read_text()
    assert "| hyp12 | 3/8 | 38% |" in md
    assert "| mug | 4/4 [0.51, 1.00] | 0/4 [0.00, 0.49]* |" in md
    with open(tmp_path / "summary.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == len(FEATURES) * (1 + len(OBJECTS))
    full = next(r for r in rows if (r["object"], r["features"]) == ("all", "full"))
    assert (full["trials"], full["successes"], full["errors"]) == ("8", "7", "1")
    assert full["fail_missed"] == "1" and full["fail_error"] == "1"
    assert float(full["median_total_s"]) == pytest.approx(2.5)
    assert full["grasp_point_error_mm_median"] == ""  # the log has no triangulated points
    image = matplotlib.image.imread(tmp_path / "success.png")
    assert image.ndim == 3 and image.shape[0] > 200 and image.shape[1] > 400


def test_report_order_follows_the_experiment(tmp_path):
    """Feature sets and objects appear in the config's order, or the log's without one."""
    _write_log(tmp_path)
    assert build_summary(tmp_path).features == FEATURES
    (tmp_path / EXPERIMENT_FILE).unlink()
    assert build_summary(tmp_path).objects == OBJECTS


def test_headline_table_marks_significant_differences(tmp_path):
    """The table gives the difference against full and flags p < 0.05 with a star."""
    _write_log(tmp_path)
    table = format_table(build_summary(tmp_path))
    assert "| full | 7/8 | 88% | [0.53, 0.98] | - | - | 1 |" in table
    assert "| hyp12 | 3/8 | 38% | [0.14, 0.69] | -50 pts | 0.119 | 0 |" in table


def test_cli_report_rebuilds_from_the_log_alone(tmp_path, capsys):
    """grasp-sim report DIR works from trials.jsonl alone and prints the table."""
    _write_log(tmp_path, with_experiment=False)
    assert main(["report", str(tmp_path)]) == 0
    assert "| oracle | 8/8 | 100% |" in capsys.readouterr().out
    assert (tmp_path / "summary.csv").exists() and (tmp_path / "success.png").exists()


def test_cli_report_of_a_folder_without_log(tmp_path, capsys):
    """A folder with no trials is a user's mistake: exit 2, one line."""
    assert main(["report", str(tmp_path)]) == EXIT_USER
    assert "holds no trial records" in capsys.readouterr().err

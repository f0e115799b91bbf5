"""``grasp-sim outcomes``: the report of :mod:`grasp_sim.analysis.outcomes` as markdown."""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from grasp_sim.analysis import paper
from grasp_sim.analysis.outcome_measure import families, family_measure, measure_table
from grasp_sim.analysis.outcomes import (
    geometry_auc,
    geometry_model_auc,
    geometry_models,
    outcome_auc,
    paired_against,
)

AUC_GOAL = 0.70  # the goal on novel objects: ROC-AUC against physical outcomes


def outcome_report(
    models: Mapping[str, str],
    *,
    synthetic: str | None,
    fraction: float,
    seed: int,
    novel: str | None,
    experiment: str | None,
    arms: Sequence[str],
    controls: Sequence[str],
    picks: bool = False,
    workers: int = 1,
) -> tuple[str, dict]:
    """The AUC tables, the paper's measure between the sets of each training run (every
    family of ``models``, :mod:`grasp_sim.analysis.outcome_measure`) and the paired tests
    as (markdown, JSON-ready dict).

    Args:
        models: Name -> model file.
        synthetic: A physically labelled synthetic dataset; its held-out images (the split
            ``training.split_images`` draws with ``fraction`` and ``seed``) are scored.
        fraction, seed: The training run's ``--fraction`` and ``--seed``.
        novel: A physically labelled novel dataset, scored whole.
        experiment: An experiment folder (``trials.jsonl``) whose arms are paired.
        arms, controls: The arms paired against each control.
        picks: Also grasp each model's episode pick on every scored image
            (:mod:`grasp_sim.analysis.pick_outcomes`), with ``workers`` processes.
    """
    from grasp_sim.dataset import load_dataset
    from grasp_sim.training import check_labels, split_images
    from grasp_sim.vision.geometry import GeometryClassifier, load_classifier

    clfs = {name: load_classifier(path) for name, path in models.items()}
    # The paper's measure is of filter-bank maps of one image; a stereo-geometry model is
    # scored by its AUC, its picks and on the robot.
    maps = {n: c for n, c in clfs.items() if not isinstance(c, GeometryClassifier)}
    data: dict = {"models": dict(models), "auc": {}}
    lines = ["# Grasp-point maps against simulated grasp outcomes", ""]
    sets, fitted = [], {}
    if synthetic:
        ds = load_dataset(synthetic)
        train, held = split_images(ds, fraction, np.random.default_rng(seed))
        sets.append(("synthetic (held-out)", ds, held))
        check_labels(ds, "physical")
        fitted = geometry_models(ds, train, seed)
    if novel:
        ds = load_dataset(novel)
        sets.append(("novel", ds, np.arange(len(ds))))
    for title, ds, idx in sets:
        check_labels(ds, "physical")
        rows = {name: outcome_auc(clf, ds, idx) for name, clf in clfs.items()}
        geometry = geometry_auc(ds, idx)
        geometry_near = geometry_auc(ds, idx, near_only=True)
        fit = geometry_model_auc(fitted, ds, idx)
        fit_near = geometry_model_auc(fitted, ds, idx, near_only=True)
        data["auc"][title] = {
            "dataset": str(ds.root), "images": len(idx), "rows": rows, "geometry": geometry,
            "geometry_near": geometry_near, "geometry_models": fit,
            "geometry_models_near": fit_near,
        }  # fmt: skip
        lines += _auc_table(title, ds, len(idx), rows)
        lines += [
            "References that see 3-D, not the image (all candidates; near the object): ROC-AUC"
            f" of the candidate's height above the object's base {_fmt(geometry['height'])};"
            f" {_fmt(geometry_near['height'])}, of its offset towards the approaching hand"
            f" (-y) {_fmt(geometry['towards_hand'])}; {_fmt(geometry_near['towards_hand'])}.",
            "",
        ]
        if fit:
            lines += [
                "Fitted on the training images' candidates to their true 3-D point relative to"
                " the object (height, offsets towards the hand and across the approach,"
                " distance from the object's axis): logistic regression on those and their"
                f" squares and products {_fmt(fit['logistic'])}; {_fmt(fit_near['logistic'])},"
                f" gradient-boosted trees {_fmt(fit['boosted'])}; {_fmt(fit_near['boosted'])}.",
                "",
            ]
        measures = _paper_measure(maps, ds, idx)
        if measures:
            data.setdefault("paper_measure", {})[title] = measures
            table = paper.TABLE_II if title == "novel" else paper.TABLE_I
            lines += measure_table(title, measures, table)
        if picks:
            from grasp_sim.analysis.pick_outcomes import pick_outcomes

            held = pick_outcomes(models, ds, idx, workers)
            data.setdefault("picks", {})[title] = held
            lines += _picks_table(title, held)
    if experiment:
        path = Path(experiment) / "trials.jsonl"
        records = [json.loads(line) for line in path.read_text().splitlines() if line.strip()]
        rows = paired_against(records, arms, controls)
        data["paired"] = {"experiment": str(experiment), "rows": rows}
        lines += _paired_table(rows)
    return "\n".join(lines), data


def _paper_measure(clfs: Mapping[str, object], ds, idx) -> dict[str, dict]:
    """Table I/II's measure of each family of the models on the scored images."""
    return {prefix: family_measure(sets, ds, idx) for prefix, sets in families(clfs).items()}


def _fmt(x: float, digits: int = 3) -> str:
    return "n/a" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{x:.{digits}f}"


def _auc_table(title: str, ds, n_images: int, rows: Mapping[str, dict]) -> list[str]:
    n = next(iter(rows.values()))["n"] if rows else 0
    holds = next(iter(rows.values()))["holds"] if rows else float("nan")
    out = [
        f"## {title}: {n_images} images of `{ds.root.name}`, {n} candidates,"
        f" {_fmt(holds * 100, 1)}% held",
        "",
        "All candidates; those near the object (on it or within the off-object band: a set"
        " without background candidates has no others); those on it.",
        "",
        "| model | ROC-AUC | near the object | on the object |",
        "|---|---:|---:|---:|",
    ]
    out += [
        f"| {k} | {_fmt(r['roc_auc'])} | {_fmt(r['roc_auc_near'])} | {_fmt(r['roc_auc_object'])} |"
        for k, r in rows.items()
    ]
    return [*out, ""]


def _picks_table(title: str, rows: Mapping[str, dict]) -> list[str]:
    out = [
        f"### {title}: the episode's pick of each map, grasped at its true depth",
        "",
        "Each image rendered again from its seed; a stereo-geometry model's map made from the"
        " scene's stereo pair, as in an episode. The map's ROC-AUC at the stored candidates"
        " (all; near the object) is that re-made map's.",
        "",
        "| model | images | held | share | no pick | pick on object | map ROC-AUC | near |",
        "|---|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for k, r in rows.items():
        auc = r.get("map_auc", {})
        out.append(
            f"| {k} | {r['images']} | {r['held']} | {_fmt(r['share'], 2)} | {r['no_pick']} |"
            f" {r['on_object']} | {_fmt(auc.get('roc_auc'))} | {_fmt(auc.get('roc_auc_near'))} |"
        )
    return [*out, ""]


def _paired_table(rows: Sequence[dict]) -> list[str]:
    out = [
        "## Robot validation: each arm paired against each control",
        "",
        "Exact McNemar test on the shared (object, seed) trials; Tango's 95% interval of the"
        " difference; Holm across the arms compared with one control.",
        "",
        "| arm | control | pairs | arm | control | arm only | control only | diff | 95% CI"
        " | p | p (Holm) |",
        "|---|---|---:|---:|---:|---:|---:|---:|---|---:|---:|",
    ]
    for r in rows:
        star = "*" if r["p"] < 0.05 and r["diff"] > 0 else ""
        out.append(
            f"| {r['arm']} | {r['control']} | {r['pairs']} | {_fmt(r['arm_rate'], 2)} |"
            f" {_fmt(r['control_rate'], 2)} | {r['arm_only']} | {r['control_only']} |"
            f" {r['diff'] * 100:+.1f} pts | [{r['ci_low'] * 100:+.1f}, {r['ci_high'] * 100:+.1f}]"
            f" | {_fmt(r['p'])}{star} | {_fmt(r['p_holm'])} |"
        )
    return [*out, ""]

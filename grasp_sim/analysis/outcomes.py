"""How well grasp-point maps predict where this robot's grasp holds, and whether the arms
trained on simulated outcomes beat the controls on the robot.

Two measures:
    :func:`outcome_auc`: ROC-AUC of a classifier's logit at the candidate pixels of a
        physically labelled dataset against their grasp outcomes (all candidates, and the
        on-object ones only).
    :func:`paired_against`: each arm of an experiment log against each control arm, paired on
        the shared (object, seed) trials (exact McNemar, Tango's interval).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence

import numpy as np

from grasp_sim.dataset import Dataset
from grasp_sim.dataset.geometry import candidate_flags, candidate_geometry, image_geometry
from grasp_sim.vision.geometry import GeometryClassifier


def candidate_logits(clf, dataset: Dataset, indices: Iterable[int]) -> tuple[np.ndarray, ...]:
    """(logits (N,), outcomes (N,) int8, on-object flags (N,) bool, near-object flags (N,)
    bool: on the object or within the off-object band, i.e. not a background candidate)
    over the candidates of the images ``indices``."""
    from grasp_sim.vision import materialize

    out = [(np.zeros(0), np.zeros(0, np.int8), np.zeros(0, bool), np.zeros(0, bool))]
    for i in indices:
        uv, y, on, near = candidate_flags(dataset, int(i))
        x = materialize(dataset.image(int(i)), clf.feature_set.name, uv[:, ::-1].copy())
        out.append((x.astype(np.float64) @ clf.theta + clf.bias, y.astype(np.int8), on, near))
    return tuple(np.concatenate(a) for a in zip(*out, strict=True))


def geometry_scores(clf, dataset: Dataset, indices: Iterable[int]) -> tuple[np.ndarray, ...]:
    """:func:`candidate_logits` of a stereo-geometry classifier: its P(holds) of each
    candidate's facts seen from its true point (:func:`image_geometry`, ``"seen"``), 0 for a
    candidate without a depth (no point, no grasp)."""
    out = [(np.zeros(0), np.zeros(0, int), np.zeros(0, bool), np.zeros(0, bool))]
    for i in indices:
        X, y, on, near = image_geometry(dataset, int(i), "seen")
        p = np.zeros(len(y))
        ok = np.isfinite(X).all(axis=1)
        p[ok] = clf.probability(X[ok])
        out.append((p, y, on, near))
    return tuple(np.concatenate(a) for a in zip(*out, strict=True))


def outcome_auc(clf, dataset: Dataset, indices: Iterable[int]) -> dict[str, float]:
    """ROC-AUC of the classifier (a feature set's, or a stereo-geometry one) against the
    grasp outcomes of the candidates.

    Returns:
        ``roc_auc`` (all candidates), ``roc_auc_near`` (those on the object or within the
        band: all of a set without background candidates), ``roc_auc_object`` (on-object
        ones), ``n``, ``holds`` (share of candidates that held); an AUC is nan where one
        outcome is missing.
    """
    from grasp_sim.training import outcome_aucs

    scores = geometry_scores if isinstance(clf, GeometryClassifier) else candidate_logits
    logit, y, on, near = scores(clf, dataset, indices)
    return {
        **outcome_aucs(logit, y, on, near),
        "n": int(len(y)),
        "holds": float(np.mean(y)) if len(y) else np.nan,
    }


def geometry_auc(
    dataset: Dataset, indices: Iterable[int], near_only: bool = False
) -> dict[str, float]:
    """ROC-AUC of two 3-D facts of a candidate against its outcome (references that no image
    feature is given, :func:`candidate_geometry`): ``height`` and ``towards_hand``."""
    from sklearn.metrics import roc_auc_score

    X, y = candidate_geometry(dataset, indices, near_only)
    if len(set(y)) < 2:
        return {"height": np.nan, "towards_hand": np.nan}
    return {
        "height": float(roc_auc_score(y, X[:, 0])),
        "towards_hand": float(roc_auc_score(y, X[:, 1])),
    }


def geometry_models(dataset: Dataset, indices: Iterable[int], seed: int = 0) -> dict[str, object]:
    """Two classifiers of a candidate's outcome from its true 3-D facts
    (:func:`candidate_geometry`), fitted on the candidates of ``indices``: how far a
    per-candidate predictor gets that sees where the point lies on the object, which the
    filter bank does not. ``logistic``: the paper's model on the facts and their squares
    and products (a hold is lost both too low and too high); ``boosted``: gradient-boosted
    trees (scikit-learn's histogram boosting), a flexible learner on the same facts.

    Returns:
        Name -> fitted scikit-learn estimator (``predict_proba``); empty when the
        candidates have one outcome only.
    """
    from sklearn.ensemble import HistGradientBoostingClassifier
    from sklearn.linear_model import LogisticRegression
    from sklearn.pipeline import make_pipeline
    from sklearn.preprocessing import PolynomialFeatures, StandardScaler

    X, y = candidate_geometry(dataset, indices)
    if len(set(y)) < 2:
        return {}
    logistic = make_pipeline(
        PolynomialFeatures(2, include_bias=False),
        StandardScaler(),
        LogisticRegression(max_iter=2000),
    )
    boosted = HistGradientBoostingClassifier(max_iter=200, learning_rate=0.05, random_state=seed)
    return {"logistic": logistic.fit(X, y), "boosted": boosted.fit(X, y)}


def geometry_model_auc(
    models: Mapping[str, object],
    dataset: Dataset,
    indices: Iterable[int],
    near_only: bool = False,
) -> dict[str, float]:
    """ROC-AUC of each :func:`geometry_models` classifier on the candidates of ``indices``
    (with ``near_only``, those on the object or within the band)."""
    from sklearn.metrics import roc_auc_score

    X, y = candidate_geometry(dataset, indices, near_only)
    if len(set(y)) < 2:
        return {name: np.nan for name in models}
    return {name: float(roc_auc_score(y, m.predict_proba(X)[:, 1])) for name, m in models.items()}


def outcomes_by_arm(records: Iterable[Mapping]) -> dict[str, dict[tuple, bool]]:
    """Success by (object, seed) for each arm of an experiment log (errors left out)."""
    out: dict[str, dict[tuple, bool]] = {}
    for r in records:
        if r.get("failure") == "error":
            continue
        arm = str(r.get("arm") or r["features"])
        out.setdefault(arm, {})[(r["object"], int(r["seed"]))] = bool(r["success"])
    return out


def paired_against(
    records: Iterable[Mapping], arms: Sequence[str], controls: Sequence[str]
) -> list[dict]:
    """Every arm against every control, paired on shared trials.

    Returns:
        One row per (arm, control): rates, pairs, discordant counts, difference and its 95%
        interval, exact McNemar p (and Holm-adjusted across the arms for that control).
    """
    from grasp_sim.experiments.paired import compare_arms, pair_outcomes

    by_arm = outcomes_by_arm(records)
    rows = []
    for control in controls:
        shared = None
        for name in (*arms, control):
            keys = set(by_arm.get(name, {}))
            shared = keys if shared is None else shared & keys
        keys = sorted(shared or ())
        outcomes = {name: np.array([by_arm[name][k] for k in keys]) for name in (*arms, control)}
        for name, cmp in compare_arms(outcomes, control).items():
            a, c = pair_outcomes(by_arm[name], by_arm[control])
            rows.append(
                {
                    "arm": name,
                    "control": control,
                    "pairs": cmp.table.trials,
                    "arm_rate": float(np.mean(a)) if len(a) else np.nan,
                    "control_rate": float(np.mean(c)) if len(c) else np.nan,
                    "arm_only": cmp.table.arm_only,
                    "control_only": cmp.table.reference_only,
                    "diff": cmp.diff,
                    "ci_low": cmp.ci_low,
                    "ci_high": cmp.ci_high,
                    "p": cmp.p_value,
                    "p_holm": cmp.p_holm,
                }
            )
    return rows

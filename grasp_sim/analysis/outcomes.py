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


def candidate_logits(clf, dataset: Dataset, indices: Iterable[int]) -> tuple[np.ndarray, ...]:
    """(logits (N,), outcomes (N,) int8, on-object flags (N,) bool, near-object flags (N,)
    bool: on the object or within the off-object band, i.e. not a background candidate)
    over the candidates of the images ``indices``."""
    from grasp_sim.dataset.physical import near_object
    from grasp_sim.training import candidate_pixels
    from grasp_sim.vision import materialize

    logits, ys, on_obj, near = [], [], [], []
    for i in indices:
        pixels, y = candidate_pixels(dataset, int(i))
        x = materialize(dataset.image(int(i)), clf.feature_set.name, pixels)
        logits.append(x.astype(np.float64) @ clf.theta + clf.bias)
        ys.append(y)
        mask = dataset.object_mask(int(i))
        on_obj.append(mask[pixels[:, 0], pixels[:, 1]])
        near.append(near_object(mask)[pixels[:, 0], pixels[:, 1]])
    return tuple(np.concatenate(a) for a in (logits, ys, on_obj, near))


def outcome_auc(clf, dataset: Dataset, indices: Iterable[int]) -> dict[str, float]:
    """ROC-AUC of the classifier against the grasp outcomes of the candidates.

    Returns:
        ``roc_auc`` (all candidates), ``roc_auc_near`` (those on the object or within the
        band: all of a set without background candidates), ``roc_auc_object`` (on-object
        ones), ``n``, ``holds`` (share of candidates that held); an AUC is nan where one
        outcome is missing.
    """
    from sklearn.metrics import roc_auc_score

    logit, y, on, near = candidate_logits(clf, dataset, indices)

    def auc(mask: np.ndarray) -> float:
        return float(roc_auc_score(y[mask], logit[mask])) if len(set(y[mask])) == 2 else np.nan

    return {
        "roc_auc": auc(np.ones(len(y), bool)),
        "roc_auc_near": auc(near),
        "roc_auc_object": auc(on),
        "n": int(len(y)),
        "holds": float(np.mean(y)) if len(y) else np.nan,
    }


GEOMETRY_FEATURES = ("height", "towards_hand", "across_approach", "off_axis")


def candidate_geometry(
    dataset: Dataset, indices: Iterable[int], near_only: bool = False
) -> tuple[np.ndarray, np.ndarray]:
    """3-D facts of each candidate that no image feature is given, from its true point and
    the object's pose: (X (N, 4) [m] in the order of :data:`GEOMETRY_FEATURES`, outcomes
    (N,) int). ``height`` is above the object's base, ``towards_hand`` how far it lies -y
    from the object's origin (along the approach, towards the hand that comes from -y),
    ``across_approach`` its offset +x, and ``off_axis`` its horizontal distance from the
    object's vertical axis. Candidates without a finite depth are left out, and with
    ``near_only`` those beyond the off-object band (background candidates)."""
    from grasp_sim.dataset.physical import near_object

    rows, ys = [], []
    for i in indices:
        labels, base = dataset.physical_labels(int(i)), dataset.entries[int(i)]["object_pose"]
        near = near_object(dataset.object_mask(int(i))) if near_only else None
        bx, by, bz = base["pos"]
        for (u, v), point, y in zip(
            labels["pixels"], labels["points"], labels["success"], strict=True
        ):
            if point is not None and (near is None or near[v, u]):
                x, yy, z = point
                rows.append((z - bz, by - yy, x - bx, float(np.hypot(x - bx, yy - by))))
                ys.append(y)
    return np.array(rows, float).reshape(-1, len(GEOMETRY_FEATURES)), np.array(ys, int)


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

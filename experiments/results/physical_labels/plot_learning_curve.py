"""Draws learning_curve_1000.png from learning_curve_1000.json (``grasp-sim outcomes`` of
the models trained on 99, 252, 504 and 900 images of ``physbg-syn-s3-n111``).

Run from the repository root: ``python experiments/results/physical_labels/plot_learning_curve.py``.
"""

from __future__ import annotations

import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

HERE = Path(__file__).resolve().parent
# Each run's model-name prefix and its training images (10, 25, 50, 90% of 111 a class).
RUNS = {"n100": 99, "n250": 252, "n500": 504, "n899": 900}
SIZES = tuple(RUNS.values())
SETS = ("saxena", "full", "hyp1", "hyp2", "hyp12")
CONTROLS = {"objectness": "objectness (human labels, whole object)", "full": "full (human labels)"}


def main() -> None:
    auc = json.loads((HERE / "learning_curve_1000.json").read_text())["auc"]
    fig, axes = plt.subplots(1, 2, figsize=(10, 4), sharey=True)
    for ax, (split, block) in zip(axes, auc.items(), strict=True):
        rows = block["rows"]
        for s in SETS:
            ys = [rows[f"{run}_{s}"]["roc_auc_near"] for run in RUNS]
            ax.plot(SIZES, ys, marker="o", label=f"{s} (physical labels)")
        for (name, label), ls in zip(CONTROLS.items(), ("--", "-."), strict=True):
            ax.axhline(rows[name]["roc_auc_near"], ls=ls, lw=1, color="grey", label=label)
        ref = block["geometry_models_near"]["logistic"]
        ax.axhline(ref, ls=":", color="black")
        ax.text(SIZES[0], ref, "true 3-D point on the object (fitted)", fontsize=7, va="bottom")
        ax.axhline(0.70, color="red", lw=0.8)
        ax.text(SIZES[0], 0.70, "goal 0.70", fontsize=7, va="bottom", color="red")
        ax.set_title(f"{split}: {block['images']} images")
        ax.set_xlabel("training images")
        ax.set_xscale("log")
        ax.set_xticks(SIZES, [str(n) for n in SIZES])
    axes[0].set_ylabel("ROC-AUC near the object")
    axes[1].legend(fontsize=7, loc="upper right", bbox_to_anchor=(1.0, 0.68))
    fig.suptitle("Grasp maps against simulated grasp outcomes, by training-set size")
    fig.tight_layout()
    fig.savefig(HERE / "learning_curve_1000.png", dpi=120)


if __name__ == "__main__":
    main()

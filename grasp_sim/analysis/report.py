"""REPORT.md of a reproduction, written from the measured numbers.

Nothing here is a hard-coded conclusion: every sentence that judges is built from the
numbers with the thresholds of ``agreement``, and the report states them. ``agreement``
also builds the agreement table and ``report_text`` the paragraphs; their public names
are re-exported here.
"""

from __future__ import annotations

from collections.abc import Sequence

from grasp_sim.analysis.agreement import (
    AGREE_ACCURACY,
    AGREE_EIG_FACTOR,
    AGREE_FP_RATE,
    HYP_AUC_DROP,
    HYP_PRECISION_DROP,
    LINEAR_R2,
    PAPER_FP_RATE,
    PERIODIC_R2,
    RING_LESS,
    SATURATED_H,
    TIE,
    agreement_rows,
)
from grasp_sim.analysis.report_text import (
    _accuracy_text,
    _diagnostic_text,
    _hypotheses_text,
    _lda_text,
    _pca_text,
    _setup,
    _timing_text,
)

__all__ = [
    "AGREE_ACCURACY",
    "AGREE_EIG_FACTOR",
    "AGREE_FP_RATE",
    "ARTEFACT_NOTES",
    "HYP_AUC_DROP",
    "HYP_PRECISION_DROP",
    "LINEAR_R2",
    "PAPER_FP_RATE",
    "PERIODIC_R2",
    "RING_LESS",
    "SATURATED_H",
    "TIE",
    "agreement_rows",
    "report_markdown",
]

ARTEFACT_NOTES = {
    "fig1_spectrum.png": "Figure 1: first 100 eigenvalues / λmax (log) and cumulative energy",
    "fig2_eigenvector.png": "Figure 2: first eigenvector, per-filter and window loadings",
    "fig2b_eigenvector_texture.png": "Figure 2 again, without the brightness filter",
    "fig3_examples.png": "Figure 3 analogue: full's P ≥ 0.98 points and each hypothesis' best",
    "fig4_timing.png": "Figure 4: seconds per 640×480 image against feature count",
    "lda_confusion.png": "LDA and logistic confusion matrices beside the paper's",
    "table1.png": "Table I as bars, grasp_sim beside the paper",
    "table2.png": "Table II as bars, grasp_sim beside the paper",
    "beyond_precision.png": "top-15 precision on the ground-truth grasp mask, every set",
    "beyond_auc_object.png": "ROC-AUC over the object's pixels, every set",
    "table1": "Table I: the paper's measure per class, held-out synthetic images",
    "table2": "Table II: the paper's measure per class, novel split",
    "beyond_synthetic": "ground-truth measures per class, synthetic",
    "beyond_novel": "ground-truth measures per class, novel",
    "beyond_summary": "every set, both splits, every measure (All rows)",
    "lda": "LDA and logistic confusion matrices",
    "pca": "Figure 1 and 2 numbers beside the paper's",
    "filter_loadings": "per-filter loading of the top eigenvectors",
    "timing": "Figure 4's points",
    "per_image.csv": "every measure of every evaluated image",
    "results.json": "headline numbers and run context",
    "REPORT.md": "this report",
}


def report_markdown(numbers: dict, context: dict, tables: dict, artefacts: Sequence[str]) -> str:
    """REPORT.md: artefacts, agreement with the paper, and what the data says.

    Args:
        numbers: ``reproduce.headline_numbers`` output.
        context: The run's sizes, sources and stage times.
        tables: Table name -> ``figures.Table`` (embedded in the report).
        artefacts: Every file of the run, relative to its folder.

    Returns:
        The Markdown text.
    """
    n = numbers
    out = ["# grasp_sim: the paper's analyses, reproduced", "", _setup(context), ""]
    out += ["## Artefacts", ""]
    for a in artefacts:
        key = a if a in ARTEFACT_NOTES else a.rsplit(".", 1)[0]
        note = ARTEFACT_NOTES.get(key, "")
        if a.startswith("models/"):
            note = "the classifier trained in this run (`grasp-sim classify --model`)"
        out.append(f"- `{a}`: {note}")
    out += ["", "## Where grasp_sim agrees with the paper and where not", ""]
    out += ["| item | paper | grasp_sim | verdict |", "|---|---|---|---|"]
    out += [f"| {a} | {b} | {c} | {d} |" for a, b, c, d in agreement_rows(n)]
    out += [
        "",
        f"Verdicts: accuracies agree within {AGREE_ACCURACY:.0%} (absolute), the LDA "
        f"false-positive rate within {AGREE_FP_RATE:.0%}, the eigenvector count within a "
        f"factor of {AGREE_EIG_FACTOR:g}; a period-20 pattern means R² ≥ {PERIODIC_R2}; "
        f"'ring less' means below {RING_LESS}; linear means R² ≥ {LINEAR_R2}; a ranking "
        f"agrees unless it reverses a pair the paper separates (ties within {TIE:.1%}). "
        "'partly' = the same direction, not the same size.",
        "",
        "## What the data says about the two hypotheses",
        "",
        *_hypotheses_text(n),
        "",
        "## Figures 1 and 2: PCA",
        "",
        "![Figure 1](fig1_spectrum.png)",
        "",
        "![Figure 2](fig2_eigenvector.png)",
        "",
        "![Figure 2 without the brightness filter](fig2b_eigenvector_texture.png)",
        "",
        _pca_text(n),
        "",
        tables["pca"].to_markdown(),
        "## LDA",
        "",
        "![LDA](lda_confusion.png)",
        "",
        _lda_text(n),
        "",
        tables["lda"].to_markdown(),
        "## Tables I and II: the paper's accuracy measure",
        "",
        _accuracy_text(n),
        "",
        tables["table1"].to_markdown(),
        "![Table I](table1.png)",
        "",
        tables["table2"].to_markdown(),
        "![Table II](table2.png)",
        "",
        "## Beyond the paper: against the ground-truth grasp masks",
        "",
        tables["beyond_summary"].to_markdown(),
        _diagnostic_text(n),
        "",
        "![precision](beyond_precision.png)",
        "",
        "![object AUC](beyond_auc_object.png)",
        "",
        "![Figure 3 analogue](fig3_examples.png)",
        "",
        "## Figure 4: speed against feature count",
        "",
        "![Figure 4](fig4_timing.png)",
        "",
        _timing_text(n),
        "",
        "## How this run differs from the paper",
        "",
        "- Images are rendered by MuJoCo (synthetic split: the stereo head jittered around its "
        "pose; novel split: the robot's own left camera), not the paper's synthetic set and "
        "real photographs.",
        f"- {context['synthetic']['size']} synthetic images instead of 13,247, so that the "
        "run fits in minutes; `grasp-sim dataset --paper` renders the paper's size.",
        "- Training pixels are class-balanced (half good points; half of the bad ones on the "
        "object), so LDA's rows are about equal; the paper's matrix has 62% bad points.",
        "- '2%' is read as two percentage points of probability (|G − H| ≤ 0.02, inclusive); "
        "pixels are ranked by logit, which orders them as the probability does without "
        "float32 saturation.",
        "- Times are Python/NumPy/OpenCV, not the paper's C++.",
    ]
    return "\n".join(out) + "\n"

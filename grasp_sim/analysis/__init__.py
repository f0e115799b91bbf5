"""The paper's analyses, regenerated from grasp_sim's own data.

- ``accuracy``: the paper's accuracy measure (top 15 of H against G in a 5x5 window,
  within 2 percentage points) and ground-truth measures (top-15 precision, ROC-AUC),
  re-exported from ``paper_measure`` and ``ground_truth``, and every measure of one
  image with per-class means.
- ``pca``: eigen-spectrum, eigenvectors for 99% energy, per-filter and window loadings.
- ``lda``: LDA against logistic regression, confusion matrices on held-out features.
- ``timing``: seconds to classify a 640x480 image against the feature count.
- ``figures``: the PNG figures and Markdown/CSV tables, re-exported from ``figure_style``
  (Agg backend, DPI, colours), ``result_table`` (``Table``), ``pca_figures`` (Figures 1
  and 2) and ``classifier_figures`` (LDA confusions, accuracy bars, Figure 4).
- ``paper``: the paper's published numbers.
- ``report``: REPORT.md, its sentences generated from the numbers, with ``agreement``
  (thresholds, the agreement table) and ``report_text`` (the paragraphs).
- ``reproduce``: the whole reproduction behind ``grasp-sim reproduce``, in stages:
  ``settings`` (what to run), ``analyses`` (train and evaluate), ``tables``, ``plots``
  (figure files) and ``headline`` (the numbers results.json and REPORT.md quote).
"""

from grasp_sim.analysis.accuracy import (
    PAPER_ACCURACY,
    AccuracySettings,
    accurate_pixels,
    paper_accuracy,
    roc_auc,
    top_k_precision,
    top_pixels,
)
from grasp_sim.analysis.lda import Confusion, LinearComparison, compare_linear
from grasp_sim.analysis.pca import (
    LoadingSummary,
    Spectrum,
    eigen_spectrum,
    filter_r2,
    loading_summary,
    normalized_eigenvector,
)

__all__ = [
    "PAPER_ACCURACY",
    "AccuracySettings",
    "Confusion",
    "LinearComparison",
    "LoadingSummary",
    "Spectrum",
    "accurate_pixels",
    "compare_linear",
    "eigen_spectrum",
    "filter_r2",
    "loading_summary",
    "normalized_eigenvector",
    "paper_accuracy",
    "roc_auc",
    "top_k_precision",
    "top_pixels",
]

"""Figures (matplotlib, Agg) and tables (Markdown + CSV) of the reproduction.

Every plotting function takes result objects and a path, writes one PNG and
returns the path; nothing here computes an analysis. Where the paper gives a number
it is drawn beside grasp_sim's, in grey and labelled "paper".

The code lives beside this module, whose names it re-exports: ``figure_style``
(backend, DPI, colours), ``result_table`` (``Table``), ``pca_figures`` (Figures 1
and 2) and ``classifier_figures`` (LDA confusions, accuracy bars, Figure 4).
"""

from grasp_sim.analysis.classifier_figures import (
    plot_accuracy_table,
    plot_confusions,
    plot_ground_truth,
    plot_timing,
)
from grasp_sim.analysis.figure_style import DPI, GROUP_COLORS, PAPER_COLOR, PATH_COLORS
from grasp_sim.analysis.pca_figures import plot_eigenvector, plot_spectrum
from grasp_sim.analysis.result_table import Table

__all__ = [
    "DPI",
    "GROUP_COLORS",
    "PAPER_COLOR",
    "PATH_COLORS",
    "Table",
    "plot_accuracy_table",
    "plot_confusions",
    "plot_eigenvector",
    "plot_ground_truth",
    "plot_spectrum",
    "plot_timing",
]

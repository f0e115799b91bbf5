"""Figures (matplotlib, Agg) and tables (Markdown + CSV) of the reproduction.

Every plotting function takes result objects and a path, writes one PNG and
returns the path; nothing here computes an analysis. Where the paper gives a number
it is drawn beside grasp_sim's, in grey and labelled "paper".
"""

from __future__ import annotations

import csv
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # headless: never open a window

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from grasp_sim.analysis import paper  # noqa: E402
from grasp_sim.analysis.lda import Confusion, LinearComparison  # noqa: E402
from grasp_sim.analysis.pca import LoadingSummary, Spectrum, normalized_eigenvector  # noqa: E402

DPI = 120
PAPER_COLOR = "0.55"
GROUP_COLORS = {
    "edge": "tab:red",
    "laws": "tab:blue",
    "sobel": "tab:green",
    "laplacian": "tab:purple",
    "color": "tab:orange",
}
PATH_COLORS = {"dense": "tab:blue", "materialized": "tab:orange"}


@dataclass(frozen=True)
class Table:
    """A result table, written as Markdown (formatted) and CSV (raw values).

    Attributes:
        name: File stem (``table1`` -> table1.md, table1.csv).
        title: One-line title (the Markdown heading).
        columns: Column headers.
        rows: Rows of raw values (str, int, float or None).
        formats: Per-column format spec for Markdown (e.g. ``"{:.2%}"``); "" = str().
        note: Text under the Markdown table (how it was measured).
    """

    name: str
    title: str
    columns: tuple[str, ...]
    rows: tuple[tuple, ...]
    formats: tuple[str, ...] = ()
    note: str = ""
    extra: dict = field(default_factory=dict)

    def to_markdown(self) -> str:
        """The table as a Markdown section (heading, table, note)."""
        formats = self.formats or ("",) * len(self.columns)

        def cell(value: object, fmt: str) -> str:
            if value is None or (isinstance(value, float) and np.isnan(value)):
                return "–"
            if fmt:
                text = fmt.format(value)
            else:
                text = f"{value:.4g}" if isinstance(value, float) else str(value)
            return text.replace("|", "\\|")  # a bare pipe would split the Markdown cell

        lines = [f"### {self.title}", "", "| " + " | ".join(self.columns) + " |"]
        lines.append("|" + "|".join("---" for _ in self.columns) + "|")
        for row in self.rows:
            lines.append(
                "| " + " | ".join(cell(v, f) for v, f in zip(row, formats, strict=True)) + " |"
            )
        if self.note:
            lines += ["", self.note]
        return "\n".join(lines) + "\n"

    def write(self, out_dir: Path) -> list[Path]:
        """Writes ``<name>.md`` and ``<name>.csv`` into out_dir; returns both paths."""
        md, csv_path = out_dir / f"{self.name}.md", out_dir / f"{self.name}.csv"
        md.write_text(self.to_markdown())
        with csv_path.open("w", newline="") as fh:
            writer = csv.writer(fh)
            writer.writerow(self.columns)
            for row in self.rows:
                writer.writerow(["" if v is None else v for v in row])
        return [md, csv_path]


def _save(fig: plt.Figure, path: Path, dpi: int = DPI) -> Path:
    fig.savefig(path, dpi=dpi, bbox_inches="tight")
    plt.close(fig)
    return path


def plot_spectrum(
    spectrum: Spectrum,
    path: Path,
    *,
    scaled: Spectrum | None = None,
    texture: Spectrum | None = None,
) -> Path:
    """Figure 1: first 100 eigenvalues over λmax (log) and the cumulative energy.

    Args:
        spectrum: Spectrum of the raw features (the paper's analysis).
        path: PNG to write.
        scaled: Optional spectrum of standardised features, drawn dashed.
        texture: Optional spectrum without the brightness filter, drawn dash-dotted.
    """
    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(11, 4))
    n = min(100, spectrum.eigenvalues.size)
    k = np.arange(1, n + 1)
    ax.semilogy(k, np.maximum(spectrum.normalized[:n], 1e-12), "o-", ms=3, label="grasp_sim (raw)")
    if scaled is not None:
        m = min(100, scaled.eigenvalues.size)
        ax.semilogy(
            np.arange(1, m + 1), scaled.normalized[:m], "--", label="grasp_sim (standardised)"
        )
    if texture is not None:
        m = min(100, texture.eigenvalues.size)
        ax.semilogy(
            np.arange(1, m + 1), texture.normalized[:m], "-.", label="grasp_sim (no brightness)"
        )
    ax.axvline(spectrum.n_energy, color="tab:blue", ls=":")
    ax.axvline(paper.PCA_EIGENVECTORS_99, color=PAPER_COLOR, ls="--", label="paper: 9 for 99%")
    ax.set(xlabel="eigenvalue index", ylabel="λ / λmax (log)", title="Fig. 1: eigen-spectrum")
    ax.legend(fontsize=8)
    cum = spectrum.cumulative_energy[:n]
    ax2.plot(k, cum, "o-", ms=3, label="grasp_sim")
    ax2.axhline(spectrum.energy, color="k", lw=0.8)
    ax2.axvline(
        spectrum.n_energy, color="tab:blue", ls=":", label=f"grasp_sim: {spectrum.n_energy}"
    )
    ax2.axvline(paper.PCA_EIGENVECTORS_99, color=PAPER_COLOR, ls="--", label="paper: 9")
    ax2.set(
        xlabel="number of eigenvectors",
        ylabel="cumulative energy",
        xlim=(0, max(30, 2 * spectrum.n_energy)),
        ylim=(min(cum[0], 0.9) - 0.02, 1.002),
        title=f"{spectrum.energy:.0%} of the energy",
    )
    ax2.legend(fontsize=8)
    return _save(fig, path)


def plot_eigenvector(
    spectrum: Spectrum,
    summary: LoadingSummary,
    filter_index: np.ndarray,
    path: Path,
    *,
    variant: str = "",
) -> Path:
    """Figure 2: first eigenvector (normalised), per-filter loadings, window loadings.

    Args:
        spectrum: Spectrum of the raw features.
        summary: Loading summary of the leading eigenvectors.
        filter_index: Filter of each feature, shape (D,).
        path: PNG to write.
        variant: Words added to the title (e.g. which filters were left out).
    """
    fig = plt.figure(figsize=(12, 7.5))
    grid = fig.add_gridspec(2, 3, height_ratios=(1.1, 1.0))
    ax = fig.add_subplot(grid[0, :])
    comp = normalized_eigenvector(spectrum.components[0])
    colors = [GROUP_COLORS.get(summary.filter_groups[f], "0.3") for f in filter_index]
    ax.bar(np.arange(comp.size), comp, width=1.0, color=colors)
    # Period boundaries: where the window pixel changes (every F features).
    starts = np.flatnonzero(np.diff(filter_index) < 0) + 1
    for s in starts:
        ax.axvline(s - 0.5, color="0.8", lw=0.6, zorder=0)
    ax.set(
        xlim=(-0.5, comp.size - 0.5),
        xlabel="feature index (grey lines: period boundaries, one per window pixel)",
        ylabel="component / max |component|",
        title=f"Fig. 2{variant and ' (' + variant + ')'}: first eigenvector "
        f"(R² of |component| on filter: {summary.first_filter_r2:.2f})",
    )
    handles = [
        plt.Rectangle((0, 0), 1, 1, color=c)
        for g, c in GROUP_COLORS.items()
        if g in summary.filter_groups
    ]
    ax.legend(handles, [g for g in GROUP_COLORS if g in summary.filter_groups], fontsize=8, ncol=5)

    ax2 = fig.add_subplot(grid[1, :2])
    x = np.arange(len(summary.filter_names))
    bar_colors = [GROUP_COLORS.get(g, "0.3") for g in summary.filter_groups]
    ax2.bar(x, summary.filter_loading, color=bar_colors)
    ax2.axhline(1 / len(x), color="k", lw=0.8, ls=":", label="uniform share")
    for i, name in enumerate(summary.filter_names):
        if name in summary.dominant:
            ax2.text(i, summary.filter_loading[i], "*", ha="center", va="bottom")
    ax2.set_xticks(x, summary.filter_names, rotation=60, ha="right", fontsize=7)
    ax2.set(
        ylabel="share of retained energy",
        title=f"per-filter loading, top {summary.n_eigenvectors} eigenvectors "
        f"(* = {summary.coverage:.0%} coverage; paper: the six edge filters)",
    )
    ax2.legend(fontsize=8)

    ax3 = fig.add_subplot(grid[1, 2])
    im = ax3.imshow(summary.position_loading, cmap="viridis")
    r = summary.window // 2
    ax3.set_xticks(range(summary.window), range(-r, r + 1))
    ax3.set_yticks(range(summary.window), range(-r, r + 1))
    ax3.add_patch(plt.Rectangle((r - 1.5, r - 1.5), 3, 3, fill=False, ec="w", lw=1.5))
    ax3.set(
        xlabel="du [px]",
        ylabel="dv [px]",
        title=f"window loading: ring/centre = {summary.edge_to_centre:.2f}",
    )
    fig.colorbar(im, ax=ax3, fraction=0.046)
    fig.tight_layout()
    return _save(fig, path)


def plot_confusions(comparison: LinearComparison, path: Path) -> Path:
    """LDA confusion matrices: the paper's, grasp_sim's LDA and its logistic regression."""
    mats: Sequence[Confusion] = (
        Confusion(paper.LDA_CONFUSION, "paper: LDA"),
        Confusion(comparison.lda.matrix, "grasp_sim: LDA"),
        Confusion(comparison.logistic.matrix, "grasp_sim: logistic"),
    )
    fig, axes = plt.subplots(1, 3, figsize=(12, 3.8))
    for ax, conf in zip(axes, mats, strict=True):
        m = conf.matrix.astype(float)
        rate = m / np.maximum(m.sum(axis=1, keepdims=True), 1)
        ax.imshow(rate, cmap="Blues", vmin=0, vmax=1)
        for (i, j), count in np.ndenumerate(conf.matrix):
            ax.text(
                j,
                i,
                f"{count:,}\n{rate[i, j]:.1%}",
                ha="center",
                va="center",
                color="w" if rate[i, j] > 0.5 else "k",
            )
        ax.set_xticks([0, 1], ["bad", "good"])
        ax.set_yticks([0, 1], ["bad", "good"])
        ax.set(
            xlabel="predicted",
            ylabel="true",
            title=f"{conf.method}\nFP rate {conf.false_positive_rate:.1%}, "
            f"accuracy {conf.accuracy:.1%}",
        )
    fig.tight_layout()
    return _save(fig, path)


def plot_accuracy_table(
    classes: Sequence[str],
    ours: dict[str, Sequence[float]],
    theirs: dict[str, Sequence[float | None]],
    path: Path,
    *,
    title: str,
    ylabel: str = "accuracy (paper's measure)",
) -> Path:
    """Grouped bars per class: grasp_sim's value per hypothesis, the paper's beside it.

    Args:
        classes: Row labels (classes and "All").
        ours: Per hypothesis, one value per class.
        theirs: Per hypothesis, the paper's value per class (None where it has none).
        path: PNG to write.
        title: Figure title.
        ylabel: Y-axis label.
    """
    hyps = list(ours)
    fig, ax = plt.subplots(figsize=(max(7, 1.1 * len(classes) + 2), 4))
    width = 0.8 / (2 * len(hyps))
    x = np.arange(len(classes))
    cmap = plt.get_cmap("tab10")
    for h, hyp in enumerate(hyps):
        label = paper.HYPOTHESIS_LABELS.get(hyp, hyp)
        off = (2 * h - len(hyps) + 0.5) * width
        ax.bar(x + off, ours[hyp], width, color=cmap(h), label=f"{label} (grasp_sim)")
        if hyp in theirs:
            vals = [np.nan if v is None else v for v in theirs[hyp]]
            ax.bar(
                x + off + width,
                vals,
                width,
                color=cmap(h),
                alpha=0.35,
                hatch="//",
                label=f"{label} (paper)",
            )
    ax.set_xticks(x, classes, rotation=30, ha="right")
    ax.set(ylabel=ylabel, title=title, ylim=(0, 1.05))
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    fig.tight_layout()
    return _save(fig, path)


def plot_ground_truth(
    classes: Sequence[str],
    values: dict[str, Sequence[float]],
    path: Path,
    *,
    title: str,
    ylabel: str,
    chance: float | None = None,
) -> Path:
    """Grouped bars per class of a ground-truth measure for every feature set.

    ``chance``: the value a map without information scores (0.5 for a ROC-AUC), drawn dotted.
    """
    sets = list(values)
    fig, ax = plt.subplots(figsize=(max(7, 1.0 * len(classes) + 2), 3.8))
    width = 0.8 / len(sets)
    x = np.arange(len(classes))
    for i, name in enumerate(sets):
        ax.bar(x + (i - (len(sets) - 1) / 2) * width, values[name], width, label=name)
    if chance is not None:
        ax.axhline(chance, color="k", lw=0.8, ls=":", label="chance")
    ax.set_xticks(x, classes, rotation=30, ha="right")
    ax.set(ylabel=ylabel, title=title, ylim=(0, 1.05))
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    fig.tight_layout()
    return _save(fig, path)


def plot_timing(
    points: Sequence[dict],
    fits: dict[str, tuple[float, float, float]],
    path: Path,
) -> Path:
    """Figure 4: time to classify a 640x480 image against the number of features.

    Args:
        points: Timing rows with keys ``label``, ``kind`` ("set" | "sweep"), ``path``
            ("dense" | "materialized"), ``n_features``, ``seconds``.
        fits: Per path, (slope [s/feature], intercept [s], r²) of a linear fit.
        path: PNG to write.
    """
    paths = [p for p in PATH_COLORS if any(pt["path"] == p for pt in points)]
    fig, axes = plt.subplots(1, len(paths), figsize=(6 * len(paths), 4.2), squeeze=False)
    for ax, kind in zip(axes[0], paths, strict=True):
        rows = [pt for pt in points if pt["path"] == kind]
        sweep = [pt for pt in rows if pt["kind"] == "sweep"]
        sets = [pt for pt in rows if pt["kind"] == "set"]
        color = PATH_COLORS[kind]
        ax.plot(
            [p["n_features"] for p in sweep],
            [p["seconds"] for p in sweep],
            "o",
            mfc="none",
            color=color,
            label="filter-subset sweep",
        )
        ax.plot(
            [p["n_features"] for p in sets],
            [p["seconds"] for p in sets],
            "s",
            color=color,
            label="feature sets",
        )
        for p in sets:
            ax.annotate(
                p["label"],
                (p["n_features"], p["seconds"]),
                xytext=(4, 4),
                textcoords="offset points",
            )
        if kind in fits:
            slope, icpt, r2 = fits[kind]
            xs = np.array([0, 520])
            ax.plot(
                xs, icpt + slope * xs, "-", color=color, lw=0.8, label=f"linear fit, R²={r2:.3f}"
            )
        ax.plot(
            [paper.TIMING_FULL_FEATURES],
            [paper.TIMING_FULL_S],
            "*",
            ms=14,
            color=PAPER_COLOR,
            label="paper: ~8 s at 500 (C++)",
        )
        ax.plot(
            [paper.TIMING_HYP12_FEATURES],
            [paper.TIMING_HYP12_MAX_S],
            "v",
            ms=10,
            color=PAPER_COLOR,
            label="paper: < 1 s at 54",
        )
        scaled = any(p.get("scaled") for p in rows)
        ax.set(
            xlabel="number of features",
            ylabel="seconds per 640×480 image",
            title=f"Fig. 4: {kind} path" + (" (extrapolated from row bands)" if scaled else ""),
            xlim=(0, 520),
        )
        ax.set_yscale("log")
        ax.legend(fontsize=7)
    fig.tight_layout()
    return _save(fig, path)

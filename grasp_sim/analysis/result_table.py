"""The result table of the reproduction, written as Markdown (formatted) and CSV (raw)."""

from __future__ import annotations

import csv
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np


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

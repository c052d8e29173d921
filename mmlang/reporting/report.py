"""What the one-table, one-figure reports share (tuning, learning curve, variance, scales):
writing them, the figure stamped with the commits, machines and days of its runs."""

from __future__ import annotations

from pathlib import Path
from typing import ClassVar

from mmlang.provenance import Commits
from mmlang.visualize import stamp_figure


class TableAndFigure:
    """A report written as one Markdown table and one figure, under the names its class gives."""

    table_file: ClassVar[str]
    figure_file: ClassVar[str]
    commits: Commits  # what the runs were made with

    def markdown(self) -> str:
        raise NotImplementedError

    def plot(self, path: str | Path) -> Path:
        raise NotImplementedError

    def write(self, out_dir: str | Path) -> list[Path]:
        """Write the table and the stamped figure into ``out_dir`` (made if missing); returns both paths."""
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        (out / self.table_file).write_text(self.markdown())
        return [out / self.table_file, stamp_figure(self.plot(out / self.figure_file), self.commits.stamp())]

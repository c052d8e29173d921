"""What every report shares (the study's table, the architectures', the analyses' summary,
tuning, learning curve, variance, scales, leave-outs): writing its tables and its figures, each
figure stamped with the commits, machines and days of its runs."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import ClassVar

from mmlang.provenance import Commits
from mmlang.visualize import stamp_figure


class TableAndFigure:
    """A report written as tables (text files) and figures under the names it gives. A report of
    one table and one figure names them in ``table_file`` and ``figure_file`` and implements
    ``markdown`` and ``plot``; one of more overrides ``tables`` and ``figures``."""

    table_file: ClassVar[str]
    figure_file: ClassVar[str]
    commits: Commits  # what the runs were made with

    def markdown(self) -> str:
        raise NotImplementedError

    def plot(self, path: str | Path) -> Path:
        raise NotImplementedError

    def tables(self) -> dict[str, str]:
        """``{file name: text}`` of every table."""
        return {self.table_file: self.markdown()}

    def figures(self) -> dict[str, Callable[[Path], Path]]:
        """``{file name: draw(path) -> path}`` of every figure."""
        return {self.figure_file: self.plot}

    def write(self, out_dir: str | Path) -> list[Path]:
        """Write the tables and the stamped figures into ``out_dir`` (made if missing); returns
        their paths, tables first."""
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        written = []
        for name, text in self.tables().items():
            (out / name).write_text(text)
            written.append(out / name)
        stamp = self.commits.stamp()
        return written + [stamp_figure(draw(out / name), stamp) for name, draw in self.figures().items()]

"""Two study tables of the same conditions side by side (two scales, a grid and its rerun): the
cells of the second, each beside the first's, the finding pairs the second can test with the
first's judgement of each, and one figure of both tables' generalization."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from mmlang.data.conditions import condition_label
from mmlang.provenance import Commits
from mmlang.reporting import findings
from mmlang.reporting.report import TableAndFigure
from mmlang.reporting.study_table import GENERALIZATION, StudyTable, study_order
from mmlang.visualize import BarSeries, grouped_accuracy_bars


@dataclass(frozen=True)
class SideBySide(TableAndFigure):
    """``second``'s cells (every one it has) beside the same cells of ``first``; a subclass names
    the two (``names``) and writes the table."""

    first: StudyTable
    second: StudyTable

    def names(self) -> tuple[str, str]:
        raise NotImplementedError

    @property
    def commits(self) -> Commits:
        return self.first.commits + self.second.commits

    @property
    def keys(self) -> list[tuple[str, bool]]:
        """(condition, joints) of the second table, with joints first, in the study's order."""
        return sorted(self.second.cells, key=study_order)

    def pairs(self) -> list[tuple[findings.Pair | None, findings.Pair]]:
        """Each pair the second table tests, with the first's judgement of it (None if it has none)."""
        first = {(p.finding, p.before, p.after): p for p in findings.judge(self.first)}
        return [(first.get((p.finding, p.before, p.after)), p) for p in findings.judge(self.second)]

    def plot(self, path: str | Path) -> Path:
        series = {}
        for name, table in zip(self.names(), (self.first, self.second)):
            spreads = [table.spread(c, j, GENERALIZATION) for c, j in self.keys]
            series[name] = BarSeries([s.mean if s else math.nan for s in spreads],
                                     [s.percent() if s else "missing" for s in spreads],
                                     [0.0 if s is None or math.isnan(s.std) else s.std for s in spreads])
        labels = ["{} {}\n{}".format(*condition_label(c).split(" ", 2)) + ("" if j else "\nno joints") for c, j in self.keys]
        return grouped_accuracy_bars(path, labels, series, "generalization sentence accuracy (mean ± std)")

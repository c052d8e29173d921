"""A grid made again with the same config (``grid=small_rerun``) beside the runs it repeats: per
condition the seeds' validation and generalization in both and the difference (Welch), then each
finding pair the rerun can test with its verdict in both, and whether the verdicts agree. The
rerun's runs record their commit and machine; the runs they repeat may not (they are named as
the provenance lines say). One rule throughout: Welch's two-sided t-test over seeds
(``repeats.SIGNIFICANCE``), as ``mmlang.reporting.findings``.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import ClassVar

from mmlang.data.conditions import condition_label
from mmlang.provenance import Commits
from mmlang.records import differing_keys, load_runs, result_files
from mmlang.reporting import findings
from mmlang.reporting.repeats import SIGNIFICANCE
from mmlang.reporting.report import TableAndFigure
from mmlang.reporting.scales import VAL, verdict_text, welch_text
from mmlang.reporting.study_table import CONDITION_KEYS, GENERALIZATION, StudyTable, cell_label, study_order, table_of
from mmlang.visualize import BarSeries, grouped_accuracy_bars

ORIGINAL, RERUN = "committed runs", "rerun"


@dataclass(frozen=True)
class Replication(TableAndFigure):
    """The cells of ``rerun`` (every one it has) beside the same cells of ``original``."""

    table_file: ClassVar[str] = "replication.md"
    figure_file: ClassVar[str] = "replication.png"

    original: StudyTable
    rerun: StudyTable

    @property
    def commits(self) -> Commits:
        return self.original.commits + self.rerun.commits

    @property
    def keys(self) -> list[tuple[str, bool]]:
        return sorted(self.rerun.cells, key=study_order)

    def pairs(self) -> list[tuple[findings.Pair | None, findings.Pair]]:
        """Each pair the rerun tests, with the original's judgement of it (None if it has none)."""
        original = {(p.finding, p.before, p.after): p for p in findings.judge(self.original)}
        return [(original.get((p.finding, p.before, p.after)), p) for p in findings.judge(self.rerun)]

    def markdown(self) -> str:
        header = ["condition", "seeds", f"val {ORIGINAL}", f"val {RERUN}", "Δ val (Welch)",
                  f"generalization {ORIGINAL}", f"generalization {RERUN}", "Δ generalization (Welch)"]
        lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
        for key in self.keys:
            row = [cell_label(*key), "/".join(str(len(t.cells[key].seeds)) if key in t.cells else "0"
                                              for t in (self.original, self.rerun))]
            for set_name in (VAL, GENERALIZATION):
                spreads = [t.spread(*key, set_name) for t in (self.original, self.rerun)]
                row += [s.percent() if s else "missing" for s in spreads] + [welch_text(spreads[1], spreads[0])]
            lines.append("| " + " | ".join(row) + " |")
        lines += ["", f"Free-running sentence accuracy (%), mean ± std over seeds (seeds: {ORIGINAL}/{RERUN}); "
                      f"each condition on its own visibility's generalization set. Δ: {RERUN} minus {ORIGINAL}, "
                      f"Welch's two-sided p (p < {SIGNIFICANCE} counts).", "", self._findings_markdown(), "",
                  f"{ORIGINAL.capitalize()}: {self.original.commits.stamp()}", "",
                  f"{RERUN.capitalize()}: {self.rerun.commits.stamp()}"]
        return "\n".join(lines) + "\n"

    def _findings_markdown(self) -> str:
        pairs = self.pairs()
        same = sum(o is not None and o.verdict == r.verdict for o, r in pairs)
        lines = [f"| finding | before | after | {ORIGINAL}: Δ (Welch), verdict | {RERUN}: Δ (Welch), verdict | "
                 "same verdict |", "|---|---|---|---|---|---|"]
        for original, rerun in pairs:
            agree = "n/a" if original is None else "yes" if original.verdict == rerun.verdict else "no"
            lines.append(f"| {rerun.finding.title} | {cell_label(*rerun.before)} | {cell_label(*rerun.after)} | "
                         f"{verdict_text(original)} | {verdict_text(rerun)} | {agree} |")
        if not pairs:
            lines.append("| (no pair of conditions differing in one knob has rerun runs yet) | | | | | |")
        lines += ["", f"Pairs the rerun tests: {len(pairs)}; with the same verdict in both: {same}."]
        return "\n".join(lines)

    def plot(self, path: str | Path) -> Path:
        series = {}
        for name, table in ((ORIGINAL, self.original), (RERUN, self.rerun)):
            spreads = [table.spread(c, j, GENERALIZATION) for c, j in self.keys]
            series[name] = BarSeries([s.mean if s else math.nan for s in spreads],
                                     [s.percent() if s else "missing" for s in spreads],
                                     [0.0 if s is None or math.isnan(s.std) else s.std for s in spreads])
        labels = ["{} {}\n{}".format(*condition_label(c).split(" ", 2)) + ("" if j else "\nno joints") for c, j in self.keys]
        return grouped_accuracy_bars(path, labels, series, "generalization sentence accuracy (mean ± std)")


def build_replication(original: Iterable[str | Path], rerun: Iterable[str | Path]) -> Replication:
    """The runs under ``rerun`` beside those under ``original`` (each one grid of one config, as
    ``build_table`` checks); refuses a folder without runs, and a rerun of another config than the
    runs it is said to repeat."""
    original_files, rerun_files = result_files(original), result_files(rerun)
    first_original, first_rerun = load_runs(original_files[:1]) + load_runs(rerun_files[:1])
    differ = differing_keys(first_original, first_rerun, CONDITION_KEYS)
    if differ:
        raise ValueError(f"{rerun_files[0]} does not repeat {original_files[0]}: their configs differ in "
                         f"{differ[:5]}; a replication reruns the same grid (grid=small_rerun for grid=small)")
    return Replication(table_of(original_files, load_runs(original_files)), table_of(rerun_files, load_runs(rerun_files)))

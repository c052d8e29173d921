"""Two scales of the grid side by side (e.g. the small grid's 480 training episodes against the
study's 5000, ``grid=large``): per condition the seeds' train, validation and generalization at
each scale and the fit gap (train minus validation, per seed), each tested between the scales;
then the study's findings judged at each scale on the pairs both scales can test. One rule
throughout: Welch's two-sided t-test over seeds (``repeats.SIGNIFICANCE``), as
``mmlang.reporting.findings``.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import ClassVar

from mmlang.reporting import findings
from mmlang.reporting.repeats import SIGNIFICANCE, Spread, p_text, welch
from mmlang.reporting.side_by_side import SideBySide
from mmlang.reporting.study_table import GENERALIZATION, StudyTable, build_table, cell_label, visibility

TRAIN, VAL = "train_final", "val_final"


def training_episodes(table: StudyTable) -> int:
    """The training episodes of a table's runs (its train_final set is the whole training split)."""
    sizes = {cell.sentences.get(TRAIN) for cell in table.cells.values()}
    if len(sizes) != 1 or None in sizes:
        raise ValueError(f"the runs were trained on different or unrecorded numbers of episodes ({sorted(map(str, sizes))}): "
                         "a scale's runs all share one training split size")
    return int(sizes.pop())


def fit_gap(table: StudyTable, condition: str, joints: bool) -> Spread | None:
    """Train minus validation accuracy, per seed (how much of the fit does not carry over)."""
    train, val = (table.spread(condition, joints, s) for s in (TRAIN, VAL))
    if train is None or val is None:
        return None
    return Spread.of([t - v for t, v in zip(train.values, val.values)])


def welch_text(after: Spread | None, before: Spread | None) -> str:
    """``after - before`` in points with Welch's p, ``n/a`` where either is missing or too small."""
    test = welch(after, before) if after and before else None
    return "n/a" if test is None else f"{100 * test[0]:+.1f} ({p_text(test[1])})"


def verdict_text(pair: findings.Pair | None) -> str:
    """A finding pair's difference, p and verdict, ``not testable`` without the pair."""
    if pair is None:
        return "not testable"
    if pair.test is None:
        return f"n/a, {pair.verdict}"
    return f"{100 * pair.test[0]:+.1f} ({p_text(pair.test[1])}), {pair.verdict}"


@dataclass(frozen=True)
class ScaleComparison(SideBySide):
    """The conditions of the larger scale (``second``, every one it has), beside the same
    conditions at the smaller (``first``)."""

    table_file: ClassVar[str] = "scales.md"
    figure_file: ClassVar[str] = "scales.png"

    @property
    def smaller(self) -> StudyTable:
        return self.first

    @property
    def larger(self) -> StudyTable:
        return self.second

    def names(self) -> tuple[str, str]:
        return f"{training_episodes(self.smaller)} episodes", f"{training_episodes(self.larger)} episodes"

    def markdown(self) -> str:
        small, large = self.names()
        header = ["condition", "seeds", f"train {small}", f"train {large}", f"val {small}", f"val {large}",
                  f"generalization {small}", f"generalization {large}", "Δ generalization (Welch)",
                  f"fit gap {small}", f"fit gap {large}", "Δ fit gap (Welch)"]
        lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
        for condition, joints in self.keys:
            row = [cell_label(condition, joints)]
            seeds = [len(t.cells[(condition, joints)].seeds) if (condition, joints) in t.cells else 0
                     for t in (self.smaller, self.larger)]
            row.append("/".join(map(str, seeds)))
            for set_name in (TRAIN, VAL, GENERALIZATION):
                spreads = [t.spread(condition, joints, set_name) for t in (self.smaller, self.larger)]
                row += [s.percent() if s else "missing" for s in spreads]
                if set_name == GENERALIZATION:
                    row.append(welch_text(spreads[1], spreads[0]))
            gaps = [fit_gap(t, condition, joints) for t in (self.smaller, self.larger)]
            row += [g.percent() if g else "missing" for g in gaps] + [welch_text(gaps[1], gaps[0])]
            lines.append("| " + " | ".join(row) + " |")
        lines += ["", f"Free-running sentence accuracy (%), mean ± std over seeds (seeds: {small}/{large}); each "
                      "condition on its own visibility's generalization set. Set sizes: "
                      f"{self._set_sizes()}. Fit gap: train minus validation, per seed. Δ: {large} minus "
                      f"{small}, Welch's two-sided p (p < {SIGNIFICANCE} counts).", "",
                  self._findings_markdown()]
        return "\n".join(lines) + "\n"

    def _set_sizes(self) -> str:
        def sizes(table: StudyTable, set_name: str) -> str:
            found = {table.cells[k].sentences.get(set_name.format(v=visibility(k[0]))) for k in self.keys
                     if k in table.cells}
            return "/".join(str(n) for n in sorted(found - {None})) or "?"
        return "; ".join(f"{label} {sizes(self.smaller, s)} against {sizes(self.larger, s)}"
                         for label, s in (("val", VAL), ("generalization", GENERALIZATION)))

    def _findings_markdown(self) -> str:
        """Every pair the larger scale tests, with its verdict at both scales."""
        small, large = self.names()
        lines = [f"| finding | before | after | {small}: Δ (Welch), verdict | {large}: Δ (Welch), verdict |",
                 "|---|---|---|---|---|"]
        for before, pair in self.pairs():
            lines.append(f"| {pair.finding.title} | {cell_label(*pair.before)} | {cell_label(*pair.after)} | "
                         f"{verdict_text(before)} | {verdict_text(pair)} |")
        if len(lines) == 2:
            lines.append("| (no pair of conditions differing in one knob has runs at the larger scale yet) | | | | |")
        return "\n".join(lines)



def build_scale_comparison(smaller: Iterable[str | Path], larger: Iterable[str | Path] | StudyTable) -> ScaleComparison:
    """The comparison of the runs under ``larger`` (or its table, already built) with those under
    ``smaller`` (each one grid, as ``build_table`` checks); refuses two scales of the same
    training size."""
    comparison = ScaleComparison(build_table(smaller), larger if isinstance(larger, StudyTable) else build_table(larger))
    small, large = (training_episodes(t) for t in (comparison.smaller, comparison.larger))
    if small >= large:
        raise ValueError(f"the smaller scale's runs train on {small} episodes and the larger's on {large}: pass the "
                         "larger scale's runs as RUNS and the smaller's after --beside")
    return comparison

"""A grid made again with the same config (``grid=small_rerun``) beside the runs it repeats: per
condition the seeds' validation and generalization in both and the difference (Welch), then each
finding pair the rerun can test with its verdict in both, and whether the verdicts agree. The
rerun's runs record their commit and machine; the runs they repeat may not (they are named as
the provenance lines say). One rule throughout: Welch's two-sided t-test over seeds
(``repeats.SIGNIFICANCE``), as ``mmlang.reporting.findings``.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import ClassVar

from mmlang.records import differing_keys, load_runs, result_files
from mmlang.reporting.repeats import SIGNIFICANCE
from mmlang.reporting.scales import VAL, verdict_text, welch_text
from mmlang.reporting.side_by_side import SideBySide
from mmlang.reporting.study_table import CONDITION_KEYS, GENERALIZATION, StudyTable, cell_label, table_of

ORIGINAL, RERUN = "committed runs", "rerun"


@dataclass(frozen=True)
class Replication(SideBySide):
    """The cells of the rerun (``second``, every one it has) beside the same cells of the runs it
    repeats (``first``)."""

    table_file: ClassVar[str] = "replication.md"
    figure_file: ClassVar[str] = "replication.png"

    @property
    def original(self) -> StudyTable:
        return self.first

    @property
    def rerun(self) -> StudyTable:
        return self.second

    def names(self) -> tuple[str, str]:
        return ORIGINAL, RERUN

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


def build_replication(original: Iterable[str | Path], rerun: Iterable[str | Path]) -> Replication:
    """The runs under ``rerun`` beside those under ``original`` (each one grid of one config, as
    ``build_table`` checks); refuses a folder without runs, and a rerun of another config than the
    runs it is said to repeat."""
    original_files, rerun_files = result_files(original), result_files(rerun)
    original_runs, rerun_runs = load_runs(original_files), load_runs(rerun_files)
    differ = differing_keys(original_runs[0], rerun_runs[0], CONDITION_KEYS)
    if differ:
        raise ValueError(f"{rerun_files[0]} does not repeat {original_files[0]}: their configs differ in "
                         f"{differ[:5]}; a replication reruns the same grid (grid=small_rerun for grid=small)")
    return Replication(table_of(original_files, original_runs), table_of(rerun_files, rerun_runs))

"""The study's grid judged with the leave-out as a factor: the small grid on each grid-wide
leave-out (``grid=leave_outs``, one training seed each) beside the study's own (``grid=small``).

Every comparison is made at training seed 0, the seed every leave-out ran, so a cell's spread
over leave-outs and its spread over the study's seeds are each the spread of one source.

- Per condition: generalization on each leave-out, their mean ± std, beside the std of the
  study's seeds (and, given the data-seed study, the spreads of data draws and test draws).
- Per finding pair (``mmlang.reporting.findings``): the difference after - before on each
  leave-out, and a paired t-test over the leave-outs (two-sided: the leave-out is the unit, each
  pair's two conditions share its held-out set). Its verdict beside the study's own (Welch over
  its seeds on the study's leave-out) says whether a pair holds across leave-outs, only on the
  study's, or not at all.
"""

from __future__ import annotations

import math
import statistics
from collections import Counter
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

from scipy import stats

from mmlang.data.conditions import STUDY_CONDITIONS
from mmlang.data.leave_outs import GRID_LEAVE_OUTS, STUDY, leave_out_of
from mmlang.provenance import Commits
from mmlang.records import differing_keys, load_runs, result_files, uses_joints
from mmlang.reporting.findings import AGREES, CONTRADICTS, FINDINGS, UNDECIDED, judge, verdict_of
from mmlang.reporting.repeats import SIGNIFICANCE, p_text
from mmlang.reporting.report import TableAndFigure
from mmlang.reporting.study_table import CONDITION_KEYS, GENERALIZATION, MODE, cell_label, study_order, table_of, visibility
from mmlang.reporting.variance import VarianceStudy
from mmlang.visualize import accuracy_heatmap

#: The config keys a leave-out sets, besides those in which one grid's runs may differ.
LEAVE_OUT_KEYS = ("leave_out", "data.condition.held_out", "data.condition.constant")
#: The training seed every leave-out's runs share.
SEED = 0
#: What a pair's two verdicts say about its finding.
HOLDS, STUDY_ONLY, OPPOSITE, NEITHER, UNTESTED = ("holds across leave-outs", "only on the study's leave-out",
                                                  "opposite across leave-outs", "neither", "on fewer than two leave-outs")
READINGS = (HOLDS, STUDY_ONLY, OPPOSITE, NEITHER, UNTESTED)


def paired_test(differences: list[float]) -> tuple[float, float] | None:
    """``(mean difference, two-sided p)`` of a one-sample t-test of ``differences`` against 0
    (a paired test, each difference one leave-out's); None below two. Without spread, p is 1 for
    a zero mean and 0 otherwise (every leave-out moved the same way by the same amount)."""
    if len(differences) < 2:
        return None
    mean = statistics.fmean(differences)
    if statistics.pstdev(differences) == 0:
        return mean, 1.0 if mean == 0 else 0.0
    return mean, float(stats.ttest_1samp(differences, 0.0).pvalue)


def paired_comparisons(rows: list[tuple[str, str, dict[Any, float]]]) -> list[str]:
    """A table with a line per pair of ``rows`` (label, condition label, ``{(leave-out, seed):
    value}``) of one condition: the later row minus the earlier over the (leave-out, seed) runs
    both made, with the paired t-test; pairs with fewer than two shared runs are left out, and
    without any pair the table is empty."""
    lines = []
    for i, (first, condition, a) in enumerate(rows):
        for second, _, b in (row for row in rows[i + 1:] if row[1] == condition):
            shared = sorted(set(a) & set(b))
            test = paired_test([b[k] - a[k] for k in shared])
            if test is not None:
                lines.append(f"| {condition} | {second} − {first} | {len(shared)} | {100 * test[0]:+.1f} | "
                             f"{p_text(test[1])} |")
    if not lines:
        return []
    return ["| condition | rows compared (later − earlier) | (leave-out, seed) runs both made | Δ | paired t-test |",
            "|---|---|---|---|---|", *lines]


@dataclass(frozen=True)
class PairAcrossLeaveOuts:
    title: str
    before: tuple[str, bool]
    after: tuple[str, bool]
    differences: dict[str, float]  # leave-out -> after - before, at seed SEED
    study_verdict: str  # Welch over the study's seeds, as findings.md
    study_p: float | None

    @property
    def test(self) -> tuple[float, float] | None:
        return paired_test(list(self.differences.values()))

    @property
    def verdict(self) -> str:
        return verdict_of(self.test)

    @property
    def reading(self) -> str:
        if self.test is None:
            return UNTESTED
        if self.verdict == AGREES:
            return HOLDS
        if self.verdict == CONTRADICTS:
            return OPPOSITE
        return STUDY_ONLY if self.study_verdict == AGREES else NEITHER


@dataclass(frozen=True)
class LeaveOutStudy(TableAndFigure):
    """Generalization per (leave-out, condition, joints, seed), and what the findings become."""

    table_file: ClassVar[str] = "leave_outs.md"
    figure_file: ClassVar[str] = "generalization_leave_outs.png"

    values: dict[tuple[str, str, bool, int], float]
    pairs: list[PairAcrossLeaveOuts]
    set_sizes: tuple[int, ...]
    draws: VarianceStudy | None = None
    commits: Commits = field(default_factory=Commits)

    @property
    def leave_outs(self) -> list[str]:
        return [name for name in GRID_LEAVE_OUTS if any(key[0] == name for key in self.values)]

    @property
    def cells(self) -> list[tuple[str, bool]]:
        return sorted({(c, j) for _, c, j, _ in self.values}, key=study_order)

    def at_seed(self, cell: tuple[str, bool]) -> dict[str, float]:
        """Generalization of ``cell`` on each leave-out that has its seed-``SEED`` run."""
        return {name: v for name in self.leave_outs if (v := self.values.get((name, *cell, SEED))) is not None}

    def study_seeds(self, cell: tuple[str, bool]) -> list[float]:
        return [v for (name, c, j, _), v in sorted(self.values.items()) if name == STUDY and (c, j) == cell]

    def spreads(self) -> dict[str, list[float]]:
        """Per cell: the std over leave-outs (cells on every leave-out) and over the study's seeds."""
        over_leave_outs = [statistics.stdev(v.values()) for c in self.cells
                           if len(v := self.at_seed(c)) == len(self.leave_outs) > 1]
        over_seeds = [statistics.stdev(v) for c in self.cells if len(v := self.study_seeds(c)) > 1]
        return {"leave-out": over_leave_outs, "training seed": over_seeds}

    def markdown(self) -> str:
        names = self.leave_outs
        header = ["condition", *(f"{n} (seeds)" if n == STUDY else n for n in names), "over leave-outs",
                  "sd: leave-out", "sd: seed"]
        lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
        for cell in self.cells:
            values, seeds = self.at_seed(cell), self.study_seeds(cell)
            row = [cell_label(*cell)]
            for name in names:
                text = f"{100 * values[name]:.1f}" if name in values else "missing"
                if name == STUDY and len(seeds) > 1:
                    text += f" ({100 * statistics.fmean(seeds):.1f} ± {100 * statistics.stdev(seeds):.1f}, n={len(seeds)})"
                row.append(text)
            over = list(values.values())
            row.append(f"{100 * statistics.fmean(over):.1f} ± {100 * statistics.stdev(over):.1f} (n={len(over)})"
                       if len(over) > 1 else "–")
            row.append(f"{100 * statistics.stdev(over):.1f}" if len(over) == len(names) > 1 else "–")
            row.append(f"{100 * statistics.stdev(seeds):.1f}" if len(seeds) > 1 else "–")
            lines.append("| " + " | ".join(row) + " |")
        sizes = "/".join(map(str, self.set_sizes))
        lines += ["", f"Generalization: free-running sentence accuracy (%) on the condition's own generalization set "
                      f"({sizes} episodes), training seed {SEED} on every leave-out (the study's: its seed-{SEED} run, "
                      "then mean ± std over its seeds). sd: leave-out, over the leave-outs at that seed (cells run on "
                      "all of them); sd: seed, over the study's seeds on its leave-out.", ""]
        lines += self._spread_summary() + [""] + self._findings_markdown()
        provenance = self.commits.markdown()
        return "\n".join(lines) + "\n" + (f"\n{provenance}" if provenance else "")

    def _spread_summary(self) -> list[str]:
        lines = ["| source of spread | cells | median sd (points) | range |", "|---|---|---|---|"]
        for source, sds in self.spreads().items():
            if sds:
                lines.append(f"| {source} | {len(sds)} | {100 * statistics.median(sds):.1f} | "
                             f"{100 * min(sds):.1f}–{100 * max(sds):.1f} |")
        if self.draws is not None:
            for name in self.draws.sets:
                if name.startswith("test_generalization"):
                    for source in ("data seed", "test draw"):
                        lines.append(f"| {source} (grid=data_seeds, {name}) | 1 | "
                                     f"{100 * self.draws.spreads(name)[source]:.1f} | – |")
        return lines

    def _findings_markdown(self) -> list[str]:
        lines = ["| finding | pairs | " + " | ".join(READINGS) + " |", "|---|---|" + "---|" * len(READINGS)]
        for title in dict.fromkeys(p.title for p in self.pairs):
            counts = Counter(p.reading for p in self.pairs if p.title == title)
            lines.append(f"| {title} | {sum(counts.values())} | " + " | ".join(str(counts[r]) for r in READINGS) + " |")
        lines += ["", "| finding | before | after | " + " | ".join(f"Δ {n}" for n in self.leave_outs)
                  + " | mean Δ | paired t | across leave-outs | study's leave-out (Welch) | reading |",
                  "|" + "---|" * (len(self.leave_outs) + 8)]
        for p in self.pairs:
            test = p.test
            deltas = [f"{100 * p.differences[n]:+.1f}" if n in p.differences else "–" for n in self.leave_outs]
            mean, pvalue = ("n/a", "n/a") if test is None else (f"{100 * test[0]:+.1f}", p_text(test[1]))
            study = p.study_verdict + ("" if p.study_p is None else f" ({p_text(p.study_p)})")
            lines.append(f"| {p.title.split(' ', 1)[0]} | {cell_label(*p.before)} | {cell_label(*p.after)} | "
                         + " | ".join(deltas) + f" | {mean} | {pvalue} | {p.verdict} | {study} | {p.reading} |")
        lines += ["", f"Δ: generalization after - before (points) on each leave-out at training seed {SEED}. Paired "
                      f"t: a one-sample t-test of the Δs against 0 (two-sided), each leave-out one pair; p < "
                      f"{SIGNIFICANCE} with the study's sign is {AGREES}, with the other {CONTRADICTS}, else "
                      f"{UNDECIDED}. Study's leave-out: Welch over its seeds (findings.md). Reading: "
                      f"{HOLDS} (paired test as the study), {STUDY_ONLY} (only the Welch test on the study's "
                      f"leave-out as the study), {OPPOSITE}, {NEITHER}, or {UNTESTED} (not yet run). {len(self.pairs)} pairs: were no knob to "
                      f"matter, about {SIGNIFICANCE * len(self.pairs):.1f} would reach p < {SIGNIFICANCE} by chance."]
        return lines

    def plot(self, path: str | Path) -> Path:
        names = self.leave_outs
        rows, values, texts = [], [], []
        for cell in self.cells:
            at = self.at_seed(cell)
            rows.append(cell_label(*cell))
            row = [at.get(n, math.nan) for n in names]
            mean = statistics.fmean(at.values()) if at else math.nan
            values.append([*row, mean])
            texts.append([f"{100 * v:.1f}" if not math.isnan(v) else "missing" for v in [*row, mean]])
        return accuracy_heatmap(path, rows, [*names, "mean"], values, texts,
                                f"generalization (%) per leave-out, training seed {SEED}")


def build_leave_out_study(study_runs: Iterable[str | Path], leave_out_runs: Iterable[str | Path],
                          draws: VarianceStudy | None = None, metric: str = "sentence_acc") -> LeaveOutStudy:
    """The study of the grid's runs on the study's leave-out (``study_runs``: grid=small's) and on
    the others (``leave_out_runs``: grid=leave_outs's). Refuses runs of another grid (they may
    differ only in leave-out, condition, joints, seed and places) and a run given twice."""
    files = [*result_files(study_runs), *result_files(leave_out_runs)]
    runs = load_runs(files)
    groups: dict[str, list[tuple[Path, dict[str, Any]]]] = {}
    values: dict[tuple[str, str, bool, int], float] = {}
    seen: dict[tuple[str, str, bool, int], Path] = {}
    sizes = set()
    for file, run in zip(files, runs):
        differ = differing_keys(runs[0], run, (*CONDITION_KEYS, *LEAVE_OUT_KEYS))
        if differ:
            raise ValueError(f"{file} is not a run of the same grid as {files[0]}: their configs differ in {differ[:5]}; "
                             "a leave-out study holds runs that differ only in leave-out, condition, joints and seed")
        name, condition = leave_out_of(run), run["config"]["data"]["condition"]["name"]
        if name not in GRID_LEAVE_OUTS or condition not in STUDY_CONDITIONS:
            raise ValueError(f"{file}: leave-out {name!r} on {condition!r}: a leave-out study tabulates the study's "
                             f"conditions on the grid-wide leave-outs ({', '.join(GRID_LEAVE_OUTS)})")
        key = (name, condition, uses_joints(run["config"]), int(run["config"]["seed"]))
        if key in seen:
            raise ValueError(f"{file} and {seen[key]} are both {key}: pass each run once")
        seen[key] = file
        generalization = run["metrics"][GENERALIZATION.format(v=visibility(condition))][MODE]
        values[key] = float(generalization[metric])
        sizes.add(int(generalization["n_sentences"]))
        groups.setdefault(name, []).append((file, run))
    if STUDY not in groups:
        raise ValueError("no run on the study's leave-out: pass grid=small's runs (experiments/results/small) first")
    study_table = table_of(*map(list, zip(*groups[STUDY])), metric)
    pairs = []
    for pair in judge(study_table, FINDINGS):
        differences = {name: values[(name, *pair.after, SEED)] - values[(name, *pair.before, SEED)]
                       for name in GRID_LEAVE_OUTS
                       if (name, *pair.after, SEED) in values and (name, *pair.before, SEED) in values}
        pairs.append(PairAcrossLeaveOuts(pair.finding.title, pair.before, pair.after, differences, pair.verdict,
                                         None if pair.test is None else pair.test[1]))
    return LeaveOutStudy(values, pairs, tuple(sorted(sizes)), draws, Commits.of(runs))

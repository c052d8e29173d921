"""The architecture comparison on the test leave-outs: does its ranking hold beyond the study's
held-out set?

Rows architectures (with their learning rate where it is not the YAML's), columns the
comparison's six conditions; a cell is generalization at training seed 0 on each test leave-out
the row ran (grid-wide ones, and drawn ones where run), summarised as mean ± std (n) with a
paired t-test against the LSTM over the leave-outs both ran. Per condition, the rows ranked on
the leave-outs they all ran, with which row comes first on each and Kendall's W of their ranks
(1: the same order on every leave-out; 0: no agreement; ties take average ranks, uncorrected).
Only test leave-outs are tabulated: dev ones are the tuning's (comparison=dev_tuning).

Where a row ran more training seeds on two or more test leave-outs of a condition (the
composition goals ask for three per leave-out), a second table gives each leave-out's mean ± std
over its seeds, their mean over the leave-outs and the lowest leave-out.
"""

from __future__ import annotations

import math
import statistics
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

from scipy import stats

from mmlang.data.conditions import condition_label
from mmlang.data.leave_outs import STUDY, TEST, leave_out_of, role
from mmlang.provenance import Commits
from mmlang.records import BASELINE, differing_keys, load_runs, result_files, uses_joints
from mmlang.reporting.architecture_table import ARCHITECTURE_KEYS, CONDITIONS, row_of
from mmlang.reporting.leave_outs import LEAVE_OUT_KEYS, SEED, paired_comparisons, paired_test
from mmlang.reporting.repeats import SIGNIFICANCE, mean_std_text, p_text
from mmlang.reporting.report import TableAndFigure
from mmlang.reporting.study_table import GENERALIZATION, MODE, visibility
from mmlang.visualize import accuracy_heatmap


def kendalls_w(scores: list[list[float]]) -> float | None:
    """Kendall's coefficient of concordance of ``scores[leave_out][row]`` (higher is better);
    None below two leave-outs or two rows."""
    m, n = len(scores), len(scores[0]) if scores else 0
    if m < 2 or n < 2:
        return None
    ranks = [stats.rankdata([-v for v in row]) for row in scores]
    totals = [sum(r[i] for r in ranks) for i in range(n)]
    mean = statistics.fmean(totals)
    return 12 * sum((t - mean) ** 2 for t in totals) / (m ** 2 * (n ** 3 - n))


@dataclass(frozen=True)
class ArchitecturesAcrossLeaveOuts(TableAndFigure):
    """Generalization per (row, condition, test leave-out) at training seed ``SEED`` (``values``)
    and at every training seed run (``seeds``: (row, condition, test leave-out, seed))."""

    table_file: ClassVar[str] = "architecture_leave_outs.md"
    figure_file: ClassVar[str] = "architecture_leave_outs.png"

    values: dict[tuple[str, str, str], float]
    set_sizes: tuple[int, ...]
    commits: Commits = field(default_factory=Commits)
    seeds: dict[tuple[str, str, str, int], float] = field(default_factory=dict)

    @property
    def rows(self) -> list[str]:
        return sorted({r for r, _, _ in self.values}, key=lambda r: (r != BASELINE, r))

    def on(self, row: str, condition: str) -> dict[str, float]:
        """The row's generalization on each test leave-out it ran of ``condition``."""
        return {lo: v for (r, c, lo), v in sorted(self.values.items()) if (r, c) == (row, condition)}

    def over_seeds(self, row: str, condition: str) -> dict[str, list[float]]:
        """The row's generalization at each training seed run, per test leave-out of ``condition``."""
        per: dict[str, list[float]] = {}
        for (r, c, lo, _), v in sorted(self.seeds.items()):
            if (r, c) == (row, condition):
                per.setdefault(lo, []).append(v)
        return per

    def seeded(self) -> list[tuple[str, str]]:
        """(row, condition) pairs with two or more seeds on two or more test leave-outs."""
        return [(r, c) for r in self.rows for c in CONDITIONS
                if sum(len(v) > 1 for v in self.over_seeds(r, c).values()) > 1]

    def against_baseline(self, row: str, condition: str) -> tuple[float, float] | None:
        mine, baseline = self.on(row, condition), self.on(BASELINE, condition)
        return None if row == BASELINE else paired_test([mine[lo] - baseline[lo] for lo in mine if lo in baseline])

    def ranking(self, condition: str) -> tuple[list[str], list[str], dict[str, str], float | None]:
        """(rows by mean, best first; the leave-outs they all ran; the first row on each; W)."""
        rows = [r for r in self.rows if self.on(r, condition)]
        shared = sorted(set.intersection(*(set(self.on(r, condition)) for r in rows))) if rows else []
        if not shared:
            return rows, [], {}, None
        scores = [[self.on(r, condition)[lo] for r in rows] for lo in shared]
        order = sorted(rows, key=lambda r: -statistics.fmean(self.on(r, condition)[lo] for lo in shared))
        first = {lo: rows[max(range(len(rows)), key=lambda i: s[i])] for lo, s in zip(shared, scores)}
        return order, shared, first, kendalls_w(scores)

    def markdown(self) -> str:
        header = ["architecture", *(condition_label(c) for c in CONDITIONS)]
        lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
        for row in self.rows:
            cells = []
            for condition in CONDITIONS:
                values = list(self.on(row, condition).values())
                if not values:
                    cells.append("–")
                    continue
                text = (f"{100 * statistics.fmean(values):.1f} ± {100 * statistics.stdev(values):.1f} (n={len(values)})"
                        if len(values) > 1 else f"{100 * values[0]:.1f} (n=1)")
                test = self.against_baseline(row, condition)
                if test is not None:
                    text += f" · Δ {100 * test[0]:+.1f}, {p_text(test[1])}{' *' if test[1] < SIGNIFICANCE else ''}"
                cells.append(text)
            lines.append(f"| {row} | " + " | ".join(cells) + " |")
        sizes = "/".join(map(str, self.set_sizes))
        lines += ["", f"Cells: generalization sentence accuracy (free-running, %, {sizes} episodes per set) at training "
                      f"seed {SEED}, mean ± std over the test leave-outs the row ran (n). Δ: mean difference to the "
                      f"LSTM over the leave-outs both ran, p: paired t-test over them; * p < {SIGNIFICANCE}.", "",
                  "| condition | ranking on the leave-outs all rows ran (mean) | first on each | Kendall's W |",
                  "|---|---|---|---|"]
        for condition in CONDITIONS:
            order, shared, first, w = self.ranking(condition)
            if not shared:
                continue
            means = ", ".join(f"{r} {100 * statistics.fmean(self.on(r, condition)[lo] for lo in shared):.1f}"
                              for r in order)
            firsts = ", ".join(f"{lo}: {r}" for lo, r in first.items())
            lines.append(f"| {condition_label(condition)} | {means} ({len(shared)} leave-outs) | {firsts} | "
                         f"{'–' if w is None else f'{w:.2f}'} |")
        lines += self.seeds_markdown()
        provenance = self.commits.markdown()
        return "\n".join(lines) + "\n" + (f"\n{provenance}" if provenance else "")

    def seeds_markdown(self) -> list[str]:
        """The table of the rows with several seeds per test leave-out; empty without any."""
        pairs = self.seeded()
        if not pairs:
            return []
        leave_outs = sorted({lo for r, c in pairs for lo in self.over_seeds(r, c)}, key=lambda lo: (lo != STUDY, lo))
        lines = ["", "| architecture | condition | " + " | ".join(leave_outs) + " | mean over leave-outs | lowest |",
                 "|" + "---|" * (len(leave_outs) + 4)]
        for row, condition in pairs:
            per = self.over_seeds(row, condition)
            cells = [mean_std_text(per[lo]) if lo in per else "–" for lo in leave_outs]
            means = {lo: statistics.fmean(v) for lo, v in per.items()}
            lowest = min(means, key=means.get)
            lines.append(f"| {row} | {condition_label(condition)} | " + " | ".join(cells) + f" | "
                         f"{mean_std_text(list(means.values()))} | {100 * means[lowest]:.1f} ({lowest}) |")
        lines += ["", "Cells: generalization sentence accuracy (free-running, %) at every training seed run on each "
                      "test leave-out, mean ± std (n seeds); then the mean of those means over the leave-outs ± their "
                      "std (n leave-outs), and the lowest leave-out's mean."]
        compared = paired_comparisons([(row, condition_label(condition),
                                        {(lo, seed): v for (r, c, lo, seed), v in self.seeds.items()
                                         if (r, c) == (row, condition)}) for row, condition in pairs])
        return lines + (["", *compared] if compared else [])

    def plot(self, path: str | Path) -> Path:
        values, texts = [], []
        for row in self.rows:
            on = [list(self.on(row, c).values()) for c in CONDITIONS]
            values.append([statistics.fmean(v) if v else math.nan for v in on])
            texts.append([f"{100 * statistics.fmean(v):.1f} ({len(v)})" if v else "not run" for v in on])
        return accuracy_heatmap(path, self.rows, [condition_label(c) for c in CONDITIONS], values, texts,
                                f"generalization (% mean over test leave-outs, (n)), training seed {SEED}")


def build_architectures_across_leave_outs(paths: Iterable[str | Path]) -> ArchitecturesAcrossLeaveOuts:
    """Every run under ``paths`` of a comparison condition (with joints) on a test leave-out: the
    grid's and grid=leave_outs's for the LSTM, comparison=small's (and the kept rates' tuning
    runs) and comparison=leave_outs's for the others. Runs on dev leave-outs are passed over; a
    row's runs may differ only in condition, leave-out and seed; a (row, condition, leave-out,
    seed) given twice is refused."""
    files = result_files(paths)
    seeds: dict[tuple[str, str, str, int], float] = {}
    seen: dict[tuple[str, str, str, int], Path] = {}
    first_of: dict[str, tuple[Path, dict[str, Any]]] = {}
    sizes, tabulated = set(), []
    for file, run in zip(files, load_runs(files)):
        condition = run["config"]["data"]["condition"]["name"]
        if condition not in CONDITIONS or not uses_joints(run["config"]) or role(name := leave_out_of(run)) != TEST:
            continue
        row = row_of(run)
        first_file, first = first_of.setdefault(row, (file, run))
        differ = differing_keys(first, run, (*ARCHITECTURE_KEYS, *LEAVE_OUT_KEYS))
        if differ:
            raise ValueError(f"{file} and {first_file} are both {row!r} runs but differ in {differ[:5]}; a row's runs "
                             "may differ only in condition, leave-out and seed")
        key = (row, condition, name, int(run["config"]["seed"]))
        if key in seen:
            raise ValueError(f"{file} and {seen[key]} are both {key}: pass each run once")
        generalization = run["metrics"][GENERALIZATION.format(v=visibility(condition))][MODE]
        seen[key], seeds[key] = file, float(generalization["sentence_acc"])
        sizes.add(int(generalization["n_sentences"]))
        tabulated.append(run)
    values = {key[:3]: v for key, v in seeds.items() if key[3] == SEED}
    if not values:
        raise ValueError(f"no seed-{SEED} run of a comparison condition on a test leave-out among the runs given")
    return ArchitecturesAcrossLeaveOuts(values, tuple(sorted(sizes)), Commits.of(tabulated), seeds)

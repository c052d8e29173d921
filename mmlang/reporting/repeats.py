"""Repeated runs summarised: mean and standard deviation per set and language mode, as the
study reports each condition (three runs, mean and std). Runs are read from their
``results.json``; only runs of the same experiment (configs equal but for the seed and where
they write) are summarised together."""

from __future__ import annotations

import math
import statistics
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from scipy import stats

from mmlang.records import check_repeats
from mmlang.visualize import accuracy_bars

#: The rule a difference between two sets of runs is judged by: Welch's two-sided p below this.
SIGNIFICANCE = 0.05


@dataclass(frozen=True)
class Spread:
    """One metric over ``n`` runs."""

    mean: float
    std: float  # sample standard deviation; nan for a single run
    n: int
    values: tuple[float, ...] = ()  # one per run, for tests between spreads

    @classmethod
    def of(cls, values: Sequence[float]) -> Spread:
        """Mean and sample standard deviation of one metric's values, one per run."""
        if not values:
            raise ValueError("a spread needs at least one run's value")
        std = statistics.stdev(values) if len(values) > 1 else math.nan
        return cls(statistics.fmean(values), std, len(values), tuple(values))

    def percent(self) -> str:
        if math.isnan(self.std):
            return f"{100 * self.mean:.1f}"
        return f"{100 * self.mean:.1f} ± {100 * self.std:.1f}"


def welch(a: Spread, b: Spread) -> tuple[float, float] | None:
    """``(mean of a - mean of b, two-sided p)`` of Welch's t-test over the runs' values; None
    when a side has fewer than two runs. Where the test is undefined (no variance on either
    side): p = 1 for equal means (e.g. both at 0 %), p = 0 for different ones (every run of a
    above every run of b by the same amount)."""
    if min(len(a.values), len(b.values)) < 2:
        return None
    if a.std == 0 and b.std == 0:
        return a.mean - b.mean, 1.0 if a.mean == b.mean else 0.0
    with warnings.catch_warnings():
        # One side without variance (e.g. every seed at 0 %) is a defined Welch test; scipy's
        # warning that its values are "nearly identical" says nothing about the other side.
        warnings.filterwarnings("ignore", "Precision loss occurred", RuntimeWarning)
        pvalue = stats.ttest_ind(a.values, b.values, equal_var=False).pvalue
    return a.mean - b.mean, float(pvalue)


def p_text(p: float) -> str:
    """A p-value as the tables print it: ``p = 0.034``, or ``p < 0.001``."""
    return "p < 0.001" if p < 0.001 else f"p = {p:.3f}"


def mean_std_text(values: Sequence[float]) -> str:
    """Accuracies as the tables print them, in %: ``m ± s (n)``; a single value as ``v (1)``."""
    if len(values) == 1:
        return f"{100 * values[0]:.1f} (1)"
    return f"{100 * statistics.fmean(values):.1f} ± {100 * statistics.stdev(values):.1f} ({len(values)})"


def summarize(runs: list[dict[str, Any]], metric: str = "sentence_acc") -> dict[str, dict[str, Spread]]:
    """``{set: {mode: Spread}}`` of ``metric`` over the runs (sets and modes all runs have)."""
    check_repeats(runs)
    sets = [s for s in runs[0]["metrics"] if all(s in r["metrics"] for r in runs)]
    out: dict[str, dict[str, Spread]] = {}
    for s in sets:
        modes = [m for m in runs[0]["metrics"][s] if all(m in r["metrics"][s] for r in runs)]
        for m in modes:
            out.setdefault(s, {})[m] = Spread.of([r["metrics"][s][m][metric] for r in runs])
    return out


def markdown_table(summary: dict[str, dict[str, Spread]]) -> str:
    """One row per language mode, one column per set, cells ``mean ± std`` in percent."""
    sets = list(summary)
    modes = list(dict.fromkeys(m for s in sets for m in summary[s]))
    lines = ["| mode | " + " | ".join(sets) + " |", "|---|" + "---|" * len(sets)]
    for m in modes:
        cells = [summary[s][m].percent() if m in summary[s] else "" for s in sets]
        lines.append(f"| {m} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def plot_summary(summary: dict[str, dict[str, Spread]], path: str | Path, metric: str = "sentence_acc") -> Path:
    """Bar chart of the means with the standard deviation as error bars, one bar per set and mode."""
    cells = [(f"{s}\n{m}", v) for s, modes in summary.items() for m, v in modes.items()]
    errors = [0 if math.isnan(v.std) else v.std for _, v in cells]
    n = cells[0][1].n if cells else 0
    return accuracy_bars(path, [label for label, _ in cells], [v.mean for _, v in cells],
                         [v.percent() for _, v in cells], f"{metric} (mean ± std over {n} runs)", errors)

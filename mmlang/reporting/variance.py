"""Where the spread of a test accuracy comes from: runs trained on several draws of their
training and validation episodes (``data.seed``) with several training seeds, each evaluated
on several draws of every test set (``data.more_test_seeds``; ``grid=data_seeds``).

For each test set, over the accuracies y[d, k, t] (data seed d, training seed k, test draw t):
- test draw: sqrt(mean over d, k of the variance over t);
- training seed: sqrt(mean over d of the variance over k of the mean over t);
- data seed: sqrt(the variance over d of the mean over k and t);
- as the grid reports it: sqrt(mean over d, t of the variance over k), the spread of three
  training seeds on one data draw and one test draw.
These are the spreads seen when only that source varies (sample variances, not variance
components corrected for the other sources). Whether the test draws differ in their mean is
tested by a two-way ANOVA without replication, every run a block (each run is scored on every
draw: F = the draws' mean square over the residual's of the additive model); whether the data
seeds do, by a one-way ANOVA over the data seeds (each run's mean over the test draws: the
training runs are independent). p < ``repeats.SIGNIFICANCE`` counts; without any spread, p is 1
for equal means and 0 for different ones.
"""

from __future__ import annotations

import itertools
import statistics
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import ClassVar

import matplotlib.pyplot as plt
from scipy import stats

from mmlang.data.conditions import test_draw_name
from mmlang.provenance import Commits
from mmlang.records import differing_keys, load_runs, result_files
from mmlang.reporting.repeats import p_text
from mmlang.reporting.report import TableAndFigure
from mmlang.reporting.study_table import MODE
from mmlang.visualize import SERIES_COLOURS, save_figure

#: The settings the runs of one study vary.
VARIED_KEYS = ("seed", "data.seed")


@dataclass(frozen=True)
class VarianceStudy(TableAndFigure):
    """Sentence accuracy per (test set, data seed, training seed, test draw)."""

    table_file: ClassVar[str] = "variance.md"
    figure_file: ClassVar[str] = "variance.png"

    values: dict[tuple[str, int, int, int], float]
    set_sizes: dict[str, int]
    commits: Commits = field(default_factory=Commits)

    def axis(self, position: int) -> list:
        return sorted({key[position] for key in self.values})

    @property
    def sets(self) -> list[str]:
        return self.axis(0)

    def y(self, name: str, d: int, k: int, t: int) -> float:
        return self.values[(name, d, k, t)]

    def spreads(self, name: str) -> dict[str, float]:
        """The standard deviations of the module's docstring, in points of accuracy (0..1)."""
        data, train, test = self.axis(1), self.axis(2), self.axis(3)
        over_t = {(d, k): statistics.fmean(self.y(name, d, k, t) for t in test) for d in data for k in train}
        return {
            "test draw": statistics.fmean(statistics.variance([self.y(name, d, k, t) for t in test])
                                          for d in data for k in train) ** 0.5,
            "training seed": statistics.fmean(statistics.variance([over_t[(d, k)] for k in train]) for d in data) ** 0.5,
            "data seed": statistics.variance([statistics.fmean(over_t[(d, k)] for k in train) for d in data]) ** 0.5,
            "as the grid reports": statistics.fmean(statistics.variance([self.y(name, d, k, t) for k in train])
                                                    for d in data for t in test) ** 0.5,
        }

    def draw_means(self, name: str, position: int) -> tuple[list[float], float]:
        """Mean accuracy per test draw (``position`` 3) or per data seed (1), and the p of the
        module docstring's ANOVA."""
        data, train, test = self.axis(1), self.axis(2), self.axis(3)
        if position == 3:
            table = [[self.y(name, d, k, t) for t in test] for d in data for k in train]  # a row per run
            means = [statistics.fmean(column) for column in zip(*table)]
            return means, _blocked_anova(table)
        groups = [[statistics.fmean(self.y(name, d, k, t) for t in test) for k in train] for d in data]
        means = [statistics.fmean(g) for g in groups]
        if all(statistics.variance(g) == 0 for g in groups):
            return means, 1.0 if len(set(means)) == 1 else 0.0
        return means, float(stats.f_oneway(*groups).pvalue)

    def markdown(self) -> str:
        components = ("test draw", "training seed", "data seed", "as the grid reports")
        header = ["test set", "runs x draws", "mean", *(f"sd: {c}" for c in components),
                  "mean per test draw (ANOVA)", "mean per data seed (ANOVA)"]
        lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
        runs = len(self.axis(1)) * len(self.axis(2))
        for name in self.sets:
            spreads = self.spreads(name)
            cells = [name, f"{runs} x {len(self.axis(3))}",
                     f"{100 * statistics.fmean(v for key, v in self.values.items() if key[0] == name):.1f}",
                     *(f"{100 * spreads[c]:.1f}" for c in components)]
            for position in (3, 1):
                means, p = self.draw_means(name, position)
                cells.append(" / ".join(f"{100 * m:.1f}" for m in means) + f" ({p_text(p)})")
            lines.append("| " + " | ".join(cells) + " |")
        sizes = ", ".join(f"{n} {s}" for n, s in sorted(self.set_sizes.items()))
        lines += ["", f"Free-running sentence accuracy (%); data seeds {self.axis(1)}, training seeds {self.axis(2)}, "
                      f"test draws {self.axis(3)}; episodes per set: {sizes}. Standard deviations in points: see "
                      "mmlang/reporting/variance.py for each definition."]
        return "\n".join(lines) + "\n"

    def plot(self, path: str | Path) -> Path:
        sets = self.sets
        fig, axes = plt.subplots(1, len(sets), figsize=(3.2 * len(sets), 3.6), sharey=True, squeeze=False)
        data, train, test = self.axis(1), self.axis(2), self.axis(3)
        for ax, name in zip(axes[0], sets):
            for (i, d), (j, t) in itertools.product(enumerate(data), enumerate(test)):
                x = i * (len(test) + 1) + j
                ax.scatter([x] * len(train), [100 * self.y(name, d, k, t) for k in train], s=14,
                           color=SERIES_COLOURS[j], label=f"test draw {t}" if i == 0 else None)
            ax.set_xticks([i * (len(test) + 1) + (len(test) - 1) / 2 for i in range(len(data))],
                          [f"data {d}" for d in data])
            ax.set_title(name, fontsize=9)
            ax.grid(alpha=0.3, axis="y")
        axes[0][0].set_ylabel("sentence accuracy (%), one dot per training seed")
        axes[0][0].legend(fontsize=7)
        return save_figure(fig, path)



def _blocked_anova(table: list[list[float]]) -> float:
    """p of the column (treatment) effect in a two-way ANOVA without replication: rows are
    blocks, columns treatments, the additive model's residual the error."""
    rows, columns = len(table), len(table[0])
    grand = statistics.fmean(v for row in table for v in row)
    row_means = [statistics.fmean(row) for row in table]
    column_means = [statistics.fmean(column) for column in zip(*table)]
    treatment = rows * sum((m - grand) ** 2 for m in column_means) / (columns - 1)
    residual = sum((table[i][j] - row_means[i] - column_means[j] + grand) ** 2
                   for i in range(rows) for j in range(columns)) / ((rows - 1) * (columns - 1))
    if residual < 1e-15:
        return 1.0 if treatment < 1e-15 else 0.0
    return float(stats.f.sf(treatment / residual, columns - 1, (rows - 1) * (columns - 1)))


def build_variance_study(paths: Iterable[str | Path]) -> VarianceStudy:
    """The study of every run under ``paths``; refuses runs that differ in anything but the data
    and training seeds (and places), runs evaluated on other test draws, and a run given twice,
    and needs at least two of each source."""
    files = result_files(paths)
    runs = load_runs(files)
    first = runs[0]["config"]["data"]
    draws = [first["test_seed"], *first["more_test_seeds"]] if first.get("more_test_seeds") else []
    if len(draws) < 2 or draws[0] is None:
        raise ValueError(f"{files[0]} has data.test_seed={first.get('test_seed')} and data.more_test_seeds="
                         f"{first.get('more_test_seeds', [])}: a variance study needs one fixed test seed and at least "
                         "one more draw for every run (grid=data_seeds: test_seed 0, more_test_seeds [1, 2])")
    values: dict[tuple[str, int, int, int], float] = {}
    sizes: dict[str, int] = {}
    seen: dict[tuple[int, int], Path] = {}
    for file, run in zip(files, runs):
        differ = differing_keys(runs[0], run, VARIED_KEYS)
        if differ:
            raise ValueError(f"{file} differs from {files[0]} in {differ[:5]}: one study varies only {VARIED_KEYS}")
        d, k = run["config"]["data"]["seed"], run["config"]["seed"]
        if (d, k) in seen:
            raise ValueError(f"{file} and {seen[(d, k)]} are both data seed {d}, training seed {k}: pass each run once")
        seen[(d, k)] = file
        for name in run["config"]["data"]["test_sets"]:
            for t in draws:
                metric = name if t == draws[0] else test_draw_name(name, t)
                values[(name, d, k, t)] = run["metrics"][metric][MODE]["sentence_acc"]
            sizes[name] = int(run["metrics"][name][MODE]["n_sentences"])
    study = VarianceStudy(values, sizes, Commits.of(runs))
    missing = [(d, k) for d in study.axis(1) for k in study.axis(2) if (d, k) not in seen]
    if missing or min(len(study.axis(1)), len(study.axis(2))) < 2:
        raise ValueError(f"a variance study needs every data seed with every training seed, at least two of each "
                         f"(missing (data seed, training seed): {missing or 'none'}; have {sorted(seen)})")
    return study

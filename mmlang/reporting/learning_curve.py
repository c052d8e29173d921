"""The learning curve: validation and generalization against the number of training episodes,
from runs trained on the first n episodes of one split (``grid=learning_curve``) beside the
whole split's own runs (``grid=large``), mean ± std over seeds, each size tested against the
whole split with Welch's test (``repeats.SIGNIFICANCE``), and each condition's trend: a line of
every run's generalization on the log of its training episodes.

Only runs of one scale and schedule are read together: their configs may differ in the
condition, the joint input, the seed, ``data.train_first`` and places, nothing else.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

import matplotlib.pyplot as plt
from scipy import stats

from mmlang.data.conditions import condition_label
from mmlang.provenance import Commits
from mmlang.records import differing_keys, load_runs, result_files, uses_joints
from mmlang.reporting.repeats import SIGNIFICANCE, Spread, p_text, welch
from mmlang.reporting.report import TableAndFigure
from mmlang.reporting.study_table import CONDITION_KEYS, MODE, seeds_of, visibility
from mmlang.visualize import SERIES_COLOURS, save_figure

#: The setting a curve varies: the first n episodes of the training split (null: all of them).
CURVE_KEY = "data.train_first"
#: Columns: (label, set name; {v} is the condition's visibility).
SETS = (("val", "val_final"), ("constant", "test_constant_{v}"), ("generalization", "test_generalization_{v}"))


def training_episodes(run: dict[str, Any]) -> int:
    """How many training episodes the run learned from."""
    data = run["config"]["data"]
    return int(data.get("train_first") or data["episodes"]["train"])


@dataclass(frozen=True)
class LearningCurve(TableAndFigure):
    """Per (condition, training episodes): the seeds' spreads of each of ``SETS``."""

    table_file: ClassVar[str] = "learning_curve.md"
    figure_file: ClassVar[str] = "learning_curve.png"

    points: dict[tuple[str, int], dict[str, Spread]]
    set_sizes: dict[str, int]  # episodes per evaluated set, as the runs report them
    commits: Commits = field(default_factory=Commits)

    @property
    def conditions(self) -> list[str]:
        return sorted({c for c, _ in self.points})

    def sizes(self, condition: str) -> list[int]:
        return sorted(n for c, n in self.points if c == condition)

    def trend(self, condition: str) -> tuple[float, float, int] | None:
        """``(slope, two-sided p, runs)`` of a least-squares line of every run's generalization
        on the log of its training episodes (points per e-fold); None below three runs or two sizes."""
        pairs = [(math.log(n), v) for n in self.sizes(condition)
                 for v in self.points[(condition, n)]["generalization"].values]
        if len(pairs) < 3 or len(self.sizes(condition)) < 2:
            return None
        fit = stats.linregress(*zip(*pairs))
        return float(fit.slope), float(fit.pvalue), len(pairs)

    def markdown(self) -> str:
        lines = ["| condition | training episodes | runs | " + " | ".join(label for label, _ in SETS) +
                 " | generalization against the largest set |", "|" + "---|" * (len(SETS) + 4)]
        for condition in self.conditions:
            most = self.sizes(condition)[-1]
            largest = self.points[(condition, most)]["generalization"]
            for n in self.sizes(condition):
                point = self.points[(condition, n)]
                test = welch(point["generalization"], largest) if n != most else None
                against = "–" if test is None else f"{100 * test[0]:+.1f} against {most} ({p_text(test[1])})"
                lines.append(f"| {condition_label(condition)} | {n} | {point['generalization'].n} | " +
                             " | ".join(point[label].percent() for label, _ in SETS) + f" | {against} |")
        sizes = ", ".join(f"{name} {n}" for name, n in sorted(self.set_sizes.items()))
        lines += ["", "Free-running sentence accuracy (%), mean ± std over seeds; every size has the same "
                      f"validation and test sets (episodes: {sizes}). Last column: the difference to the largest "
                      "training set run (the whole split once grid=large's runs are passed too) and Welch's two-sided "
                      f"p (p < {SIGNIFICANCE} counts).", "",
                  "| condition | runs | generalization per e-fold of training episodes | p |", "|---|---|---|---|"]
        for condition in self.conditions:
            trend = self.trend(condition)
            if trend is not None:
                lines.append(f"| {condition_label(condition)} | {trend[2]} | {100 * trend[0]:+.1f} points | "
                             f"{p_text(trend[1])} |")
        lines += ["", "Trend: a least-squares line of every run's generalization on the natural log of its training "
                      "episodes, its slope and two-sided p."]
        return "\n".join(lines) + "\n"

    def plot(self, path: str | Path) -> Path:
        fig, axes = plt.subplots(1, 2, figsize=(10, 4), sharey=True)
        ticks = sorted({n for _, n in self.points})
        for ax, label in zip(axes, ("generalization", "val")):
            for colour, condition in zip(SERIES_COLOURS, self.conditions):
                sizes = self.sizes(condition)
                spreads = [self.points[(condition, n)][label] for n in sizes]
                ax.errorbar(sizes, [100 * s.mean for s in spreads], yerr=[100 * (s.std if s.n > 1 else 0) for s in spreads],
                            marker="o", capsize=3, color=colour, label=condition_label(condition))
            ax.set_xscale("log")
            ax.minorticks_off()
            ax.set_xticks(ticks, [str(n) for n in ticks])
            ax.set_xlabel("training episodes")
            ax.set_title(f"{'validation' if label == 'val' else label} (free-running sentence accuracy)")
            ax.set_ylim(0, 100)
            ax.grid(alpha=0.3)
        axes[0].set_ylabel("%")
        axes[0].legend(fontsize=8)
        return save_figure(fig, path)


def build_learning_curve(paths: Iterable[str | Path]) -> LearningCurve:
    """The curve of every with-joints condition that has runs on part of its training split
    under ``paths`` (other runs there, e.g. the large grid's other conditions, are passed over);
    refuses runs of another scale or schedule and a seed given twice for one point."""
    files = result_files(paths)
    runs = load_runs(files)
    for file, run in zip(files[1:], runs[1:]):
        differ = differing_keys(runs[0], run, (*CONDITION_KEYS, CURVE_KEY))
        if differ:
            raise ValueError(f"{file} is not a run of the same scale and schedule as {files[0]}: their configs "
                             f"differ in {differ[:5]}; a learning curve holds runs that differ only in the number "
                             "of training episodes (data.train_first), condition, joint input, seed and places")
    with_joints = [(f, r) for f, r in zip(files, runs) if uses_joints(r["config"])]
    curved = {r["config"]["data"]["condition"]["name"] for _, r in with_joints
              if r["config"]["data"].get("train_first") is not None}
    groups: dict[tuple[str, int], list[tuple[Path, dict[str, Any]]]] = {}
    for file, run in with_joints:
        condition = run["config"]["data"]["condition"]["name"]
        if condition in curved:
            groups.setdefault((condition, training_episodes(run)), []).append((file, run))
    if not groups:
        raise ValueError("no runs trained on part of their split (data.train_first) under "
                         f"{', '.join(map(str, paths))}: pass grid=learning_curve's results beside grid=large's")
    points, set_sizes = {}, {}
    for (condition, n), members in groups.items():
        seeds_of(members, f"{condition} with {n} training episodes")
        point = {}
        for label, name in SETS:
            name = name.format(v=visibility(condition))
            point[label] = Spread.of([run["metrics"][name][MODE]["sentence_acc"] for _, run in members])
            set_sizes[name] = int(members[0][1]["metrics"][name][MODE]["n_sentences"])
        points[(condition, n)] = point
    return LearningCurve(points, set_sizes, Commits.of(run for members in groups.values() for _, run in members))

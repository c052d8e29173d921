"""Analyses of many runs side by side (tools/summarize_analyses.py): what each network's state
holds on its generalization set against what the network says there, and whether the first
predicts the second across conditions and architectures.

Per analysis (one run, ``analysis.run``) and factor (action, colour, object):
- ``said``: the network's own slot accuracy on the generalization set (its results.json, or
  the retrained network's, recorded in analysis.json, where the run was retrained);
- ``decodable``: the linear probe's accuracy on the same set at ``before_<factor>`` (the frame
  from which the network has to say the word), the best over the model's state modules;
- ``factorization``: that state's factorization score (``mmlang.analysis.probes``).
"Knows but does not say" is ``decodable`` well above ``said``. Across runs, Spearman's rank
correlation between each factor's ``decodable`` and the sentence generalization says whether
the representation predicts the behaviour; so does the weakest factor's (a sentence needs all
three words). In V2 scenes the distractor's colour and object are
probed at the same frames (``distractor``), beside the target's.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from scipy import stats

from mmlang.analysis.probes import DISTRACTOR_FACTORS
from mmlang.analysis.runs import read_run, run_name
from mmlang.language import SLOTS
from mmlang.provenance import Commits
from mmlang.records import architecture_of, uses_joints
from mmlang.reporting.repeats import p_text
from mmlang.reporting.report import TableAndFigure
from mmlang.reporting.study_table import GENERALIZATION, MODE, cell_label, visibility
from mmlang.visualize import SERIES_COLOURS, plt, save_figure

#: The correlation's fourth "factor": the least decodable of the three, per run.
WEAKEST = "weakest"
#: How close (points) a network's own slot accuracy and its state's probe count as agreeing.
AGREEING_POINTS = 10
TABLE_FILE, SCATTER_FILE, CORRELATION_FILE = "analysis_table.md", "knows_vs_says.png", "decodable_vs_generalization.png"


@dataclass(frozen=True)
class RunAnalysis:
    """One analysed run, reduced to what the comparison across runs needs."""

    architecture: str
    condition: str
    seed: int
    generalization: float  # the network's sentence accuracy on its generalization set
    said: dict[str, float]  # factor -> the network's slot accuracy there
    decodable: dict[str, float]  # factor -> the best state's probe accuracy there, at before_<factor>
    state: dict[str, str]  # factor -> that state module
    factorization: dict[str, float | None]  # factor -> that state's factorization score
    distractor: dict[str, float]  # V2: "<factor>" -> probe accuracy of the distractor's factor (best state)
    retrained: bool
    provenance: dict[str, Any] | None  # of the analysis (None: recorded without)
    grid: str = ""  # the run's grid folder and variant (run_name without architecture, experiment, seed)
    joints: bool = True  # whether the network was given the joints (a no-joints twin shares its condition)

    def decodability(self, factor: str) -> float:
        """A factor's decodability, or with ``WEAKEST`` the lowest of the three (a sentence
        needs all three words)."""
        return min(self.decodable.values()) if factor == WEAKEST else self.decodable[factor]

    def label(self, with_grid: bool = False) -> str:
        """``<architecture> <condition>[, no joints] s<seed>``, with the grid folder (``large_pooled``)
        where the summary holds runs of more than one."""
        return f"{self.architecture} {cell_label(self.condition, self.joints)} s{self.seed}" + (f" ({self.grid})" if with_grid else "")


def read_analysis(path: str | Path) -> RunAnalysis:
    """The ``analysis.json`` at ``path`` (written for a finished run, ``analysis.run``)."""
    analysis = json.loads(Path(path).read_text())
    if not analysis.get("run"):
        raise ValueError(f"{path} analyses a checkpoint, not a finished run (analysis.run): the summary compares "
                         "what a state holds with the run's recorded accuracy, so it needs the run")
    results = read_run(analysis["run"])
    condition = results["config"]["data"]["condition"]["name"]
    generalization = GENERALIZATION.format(v=visibility(condition))
    metrics = results["metrics"][generalization][MODE]
    if analysis.get("retrained"):  # the analysed network is the retrained one: its own numbers
        metrics = {k: v["retrained"] for k, v in analysis["retrained"][generalization].items()}
    decodable, state, factorization, distractor = {}, {}, {}, {}
    for factor in SLOTS:
        accuracy = {s: p["phases"][f"before_{factor}"][factor]["accuracy"][generalization]
                    for s, p in analysis["probes"].items()}
        state[factor] = max(accuracy, key=accuracy.get)
        decodable[factor] = accuracy[state[factor]]
        factorization[factor] = analysis["factorization"][state[factor]]["summary"][generalization][factor]
    for factor in DISTRACTOR_FACTORS:
        found = [p["distractor"][f"distractor_{factor}"]["accuracy"].get(generalization)
                 for p in analysis["probes"].values() if "distractor" in p]
        if found and None not in found:
            distractor[factor] = max(found)
    return RunAnalysis(architecture_of(results), condition, int(results["config"]["seed"]), metrics["sentence_acc"],
                       {f: metrics[f"slot_acc/{f}"] for f in SLOTS}, decodable, state, factorization, distractor,
                       analysis.get("retrained") is not None, analysis.get("provenance"), _grid(results),
                       uses_joints(results["config"]))


def _grid(results: dict[str, Any]) -> str:
    """The run's grid folder and variant: its ``run_name`` less architecture, experiment and seed."""
    name = run_name(results).parts
    return "/".join((name[0], *name[3:-1]))


@dataclass(frozen=True)
class AnalysisSummary(TableAndFigure):
    runs: list[RunAnalysis]

    @property
    def commits(self) -> Commits:
        """What the analyses were made with."""
        return Commits.of({"provenance": r.provenance} for r in self.runs)

    def correlation(self, factor: str, architecture: str | None = None) -> tuple[float, float, int] | None:
        """Spearman's (rho, two-sided p, n) between ``factor``'s decodability (a slot, or
        ``WEAKEST``) and sentence generalization over the runs (of ``architecture``, or all);
        None under 4 runs."""
        runs = [r for r in self.runs if architecture in (None, r.architecture)]
        if len(runs) < 4:
            return None
        result = stats.spearmanr([r.decodability(factor) for r in runs], [r.generalization for r in runs])
        return float(result.statistic), float(result.pvalue), len(runs)

    def markdown(self) -> str:
        header = ["run", "generalization", *(f"{f}: said / decodable (fact.)" for f in SLOTS), "distractor colour / object"]
        lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
        with_grid = len({r.grid for r in self.runs}) > 1
        for r in sorted(self.runs, key=lambda r: (r.architecture != "lstm", r.architecture, r.condition, not r.joints, r.seed, r.grid)):
            cells = [f"{100 * r.said[f]:.1f} / {100 * r.decodable[f]:.1f}"
                     + (f" ({r.factorization[f]:.2f})" if r.factorization[f] is not None else " (–)") for f in SLOTS]
            distractor = " / ".join(f"{100 * r.distractor[f]:.1f}" for f in DISTRACTOR_FACTORS) if r.distractor else "–"
            lines.append(f"| {r.label(with_grid)}{' (retrained)' if r.retrained else ''} | {100 * r.generalization:.1f} | "
                         + " | ".join(cells) + f" | {distractor} |")
        lines += ["", "Generalization set, free-running, %: said = the network's slot accuracy; decodable = a linear "
                      "probe of the state at the frame before the word (best state module); fact. = that state's "
                      "factorization score; distractor = probes of the distractor's colour and object at the same "
                      "frames (V2 only).", "", "Spearman's rank correlation of decodability with sentence "
                      "generalization:", ""]
        for architecture in (None, *sorted({r.architecture for r in self.runs})):
            for factor in (*SLOTS, WEAKEST):
                found = self.correlation(factor, architecture)
                if found is not None:
                    rho, p, n = found
                    lines.append(f"- {architecture or 'all runs'}, {factor}: rho = {rho:.2f}, {p_text(p)} (n = {n})")
        pairs = [(r.said[f], r.decodable[f]) for r in self.runs for f in SLOTS]
        close = sum(abs(said - decodable) < AGREEING_POINTS / 100 for said, decodable in pairs)
        lines += ["", f"(run, factor) pairs whose said and decodable lie less than {AGREEING_POINTS} points apart: "
                      f"{close} of {len(pairs)}."]
        return "\n".join(lines) + "\n"

    def plot_knows_vs_says(self, path: str | Path) -> Path:
        """Each run's probe accuracy (x) against the network's own accuracy (y), per factor: below
        the diagonal, the state holds the word the network does not say."""
        fig, axes = plt.subplots(1, len(SLOTS), figsize=(4.2 * len(SLOTS), 4), sharey=True)
        architectures = sorted({r.architecture for r in self.runs})
        for ax, factor in zip(axes, SLOTS):
            ax.plot([0, 1], [0, 1], color="grey", lw=0.8, ls="--")
            for k, arch in enumerate(architectures):
                runs = [r for r in self.runs if r.architecture == arch]
                ax.scatter([r.decodable[factor] for r in runs], [r.said[factor] for r in runs], s=22,
                           color=SERIES_COLOURS[k % len(SERIES_COLOURS)], label=arch)
            ax.set(title=factor, xlabel="decodable from the state (probe)", xlim=(0, 1.02), ylim=(0, 1.02))
        axes[0].set_ylabel("said by the network (slot accuracy)")
        axes[-1].legend(fontsize=7, loc="lower right")
        fig.suptitle("generalization set: what the state holds vs what the network says", fontsize=10)
        return save_figure(fig, path)

    def plot_correlation(self, path: str | Path) -> Path:
        """Each factor's decodability, and the weakest's, (x) against sentence generalization (y),
        one point per run."""
        factors = (*SLOTS, WEAKEST)
        fig, axes = plt.subplots(1, len(factors), figsize=(4.2 * len(factors), 4), sharey=True)
        for ax, factor in zip(axes, factors):
            for r in self.runs:
                ax.scatter(r.decodability(factor), r.generalization, s=22,
                           color=SERIES_COLOURS[0 if r.architecture == "lstm" else 1])
            found = self.correlation(factor)
            title = factor + (f": rho {found[0]:.2f} ({p_text(found[1])}, n {found[2]})" if found else "")
            ax.set(title=title, xlabel=f"{factor} decodable (probe)", xlim=(0, 1.02), ylim=(0, 1.02))
        axes[0].set_ylabel("sentence generalization (network)")
        fig.suptitle("does the state's content predict generalization? (blue: the study's LSTM)", fontsize=10)
        return save_figure(fig, path)

    def tables(self) -> dict[str, str]:
        return {TABLE_FILE: self.markdown()}

    def figures(self) -> dict[str, Callable[[Path], Path]]:
        return {SCATTER_FILE: self.plot_knows_vs_says, CORRELATION_FILE: self.plot_correlation}


def summarize(paths: Iterable[str | Path]) -> AnalysisSummary:
    """Every analysis.json under ``paths`` (folders searched recursively, or files)."""
    files = [f for p in map(Path, paths) for f in (sorted(p.rglob("analysis.json")) if p.is_dir() else [p])]
    if not files:
        raise FileNotFoundError(f"no analysis.json under {', '.join(map(str, paths))}: run tools/analyze.py "
                                "analysis.run=<run> first")
    return AnalysisSummary([read_analysis(f) for f in files])


"""The architecture comparison's tuning budget, judged on validation only: every architecture
gets the same trials (conf/comparison/tuning.yaml: Adam's learning rate 3e-4 and 3e-3 beside
its YAML's 1e-3), on seed 0 of the tuning conditions (``TUNING_CONDITIONS``). An architecture
keeps the learning rate whose mean final validation sentence accuracy over those conditions is
highest; on a tie, its YAML's. No test set is read here.

The trial at the YAML's learning rate is the comparison's own seed-0 run (the grid's, for the
LSTM); every other trial must equal it in config but for the learning rate.

The tuning redone by generalization (``DevTuningTable``, conf/comparison/dev_tuning.yaml) reads
the dev leave-outs' generalization sets only, through ``leave_outs.dev_generalization``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Hashable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

from mmlang.data.conditions import DEV_TUNING_CONDITIONS, TUNING_CONDITIONS, condition_label
from mmlang.data.leave_outs import DEV_GRID_LEAVE_OUTS, dev_generalization, leave_out_of
from mmlang.provenance import Commits
from mmlang.records import BASELINE, architecture_of, differing_keys, load_runs, result_files, uses_joints
from mmlang.reporting.architecture_table import DEFAULT_LR, learning_rate
from mmlang.reporting.leave_outs import LEAVE_OUT_KEYS, paired_comparisons
from mmlang.reporting.repeats import mean_std_text
from mmlang.reporting.report import TableAndFigure
from mmlang.reporting.study_table import CONDITION_KEYS, GENERALIZATION, MODE, visibility
from mmlang.visualize import accuracy_heatmap

#: The one setting the trials vary.
TRIAL_KEY = "model.optimizer.lr"
#: The seed every trial runs.
TRIAL_SEED = 0
#: The trials of every choice made by generalization: (condition, dev leave-out).
DEV_TRIALS: tuple[tuple[str, str], ...] = tuple((c, name) for c in DEV_TUNING_CONDITIONS for name in DEV_GRID_LEAVE_OUTS)


def trial_mean(values: Sequence[float | None]) -> float | None:
    """The mean over a fixed list of trials; None until every one has run."""
    return None if None in values else sum(values) / len(values)


def trial_cell(values: Sequence[float | None]) -> str:
    """``a / b / c / d → **mean**`` in %: a trial not yet run is ``–``, and the mean waits for all."""
    mean = trial_mean(values)
    return (" / ".join(f"{100 * v:.1f}" if v is not None else "–" for v in values)
            + (f" → **{100 * mean:.1f}**" if mean is not None else ""))


@dataclass(frozen=True)
class DevTrial:
    """One run of a choice made on the dev leave-outs, read through the protocol's one door."""

    file: Path
    run: dict[str, Any]
    condition: str
    leave_out: str
    generalization: float  # free-running sentence accuracy on the dev leave-out's generalization set
    episodes: int  # the size of that set
    seed: int


def dev_trials(runs: Iterable[str | Path], candidate_of: Callable[[dict[str, Any]], tuple[Any, ...]],
               may_differ: tuple[str, ...], what: str, where: str,
               group_of: Callable[[dict[str, Any]], Hashable] = lambda run: None,
               every_seed: bool = False) -> list[DevTrial]:
    """The seed-``TRIAL_SEED`` runs (with ``every_seed``, the runs of every seed) of the
    dev-tuning conditions under ``runs`` (others are passed over), each read through
    ``dev_generalization``: a run on a test leave-out raises ``ProtocolError``. Refuses a ``what``
    run twice (the same candidate, condition, leave-out and seed) and runs of one group that
    differ in more than ``may_differ``, condition, leave-out and seed."""
    files = result_files(runs)
    seen: dict[tuple[Any, ...], Path] = {}
    first_of: dict[Hashable, tuple[Path, dict[str, Any]]] = {}
    trials = []
    for file, run in zip(files, load_runs(files)):
        condition = run["config"]["data"]["condition"]["name"]
        seed = int(run["config"]["seed"])
        if (seed != TRIAL_SEED and not every_seed) or condition not in DEV_TUNING_CONDITIONS:
            continue
        value = dev_generalization(run)  # the protocol's one door: a test leave-out's run stops here
        name = leave_out_of(run)
        key = (*candidate_of(run), condition, name, seed)
        if key in seen:
            raise ValueError(f"{file} and {seen[key]} are both the {what} {key}: pass each run once")
        first_file, first = first_of.setdefault(group_of(run), (file, run))
        differ = differing_keys(first, run, (*may_differ, *CONDITION_KEYS, *LEAVE_OUT_KEYS))
        if differ:
            raise ValueError(f"{file} differs from {first_file} in {differ[:5]}; {what}s may differ only in "
                             f"{', '.join(may_differ)}, condition, leave-out and seed")
        seen[key] = file
        episodes = int(run["metrics"][GENERALIZATION.format(v=visibility(condition))][MODE]["n_sentences"])
        trials.append(DevTrial(file, run, condition, name, value, episodes, seed))
    if not trials:
        seeds = "any seed" if every_seed else f"seed {TRIAL_SEED}"
        raise ValueError(f"no {what} ({seeds} of {', '.join(DEV_TUNING_CONDITIONS)}) among the runs given: pass {where}")
    return trials


@dataclass(frozen=True)
class RateChoice(TableAndFigure):
    """A learning rate kept per architecture: the one whose mean accuracy over a fixed list of
    trials is highest (the YAML's on a tie). ``values`` maps (architecture, rate, *trial) to an
    accuracy; a subclass says what the trials and the accuracy are."""

    values: dict[tuple[Any, ...], float]
    episodes: tuple[int, ...]  # the sizes of the sets the accuracies are measured on
    commits: Commits = field(default_factory=Commits)

    #: The figure's title, before the trials.
    title: ClassVar[str]
    #: A rate's score before all its trials have run, in the figure.
    incomplete: ClassVar[str]

    #: The trials every rate is scored on: (condition, *more), e.g. (condition, leave-out).
    trials: ClassVar[tuple[tuple[str, ...], ...]]

    @staticmethod
    def trial_label(trial: tuple[str, ...]) -> str:
        """``V2 C6 O4 A4``, or ``V2 C6 O4 A4 on left_banana_ring``."""
        return " on ".join([condition_label(trial[0]), *trial[1:]])

    def note(self, trials: str, sizes: str) -> str:
        raise NotImplementedError

    @property
    def architectures(self) -> list[str]:
        return sorted({key[0] for key in self.values}, key=lambda a: (a != BASELINE, a))

    @property
    def learning_rates(self) -> list[float]:
        return sorted({key[1] for key in self.values})

    def trial_values(self, arch: str, lr: float) -> list[float | None]:
        return [self.values.get((arch, lr, *trial)) for trial in self.trials]

    def score(self, arch: str, lr: float) -> float | None:
        """Mean accuracy over the trials; None until every one has run."""
        return trial_mean(self.trial_values(arch, lr))

    def chosen(self, arch: str) -> float | None:
        """The learning rate the architecture keeps; None until all its trials have run."""
        scores = {lr: self.score(arch, lr) for lr in self.learning_rates}
        if None in scores.values():
            return None
        best = max(scores.values())
        return DEFAULT_LR if scores.get(DEFAULT_LR) == best else max(scores, key=scores.get)

    def markdown(self) -> str:
        header = ["architecture", *(f"lr {lr:g}" for lr in self.learning_rates), "kept"]
        lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
        for arch in self.architectures:
            cells = [trial_cell(self.trial_values(arch, lr)) for lr in self.learning_rates]
            kept = self.chosen(arch)
            lines.append(f"| {arch} | " + " | ".join(cells) + f" | {'not all run' if kept is None else f'{kept:g}'} |")
        trials = " / ".join(map(self.trial_label, self.trials))
        lines += ["", self.note(trials, "/".join(map(str, self.episodes)))]
        return "\n".join(lines) + "\n"

    def plot(self, path: str | Path) -> Path:
        values = [[self.score(a, lr) if self.score(a, lr) is not None else math.nan for lr in self.learning_rates]
                  for a in self.architectures]
        texts = [[f"{100 * v:.1f}{' kept' if lr == self.chosen(a) else ''}" if not math.isnan(v) else self.incomplete
                  for lr, v in zip(self.learning_rates, row)] for a, row in zip(self.architectures, values)]
        return accuracy_heatmap(path, self.architectures, [f"lr {lr:g}" for lr in self.learning_rates], values, texts,
                                self.title + ", ".join(map(self.trial_label, self.trials)))


@dataclass(frozen=True)
class TuningTable(RateChoice):
    """Final validation sentence accuracy per (architecture, learning rate, condition)."""

    table_file: ClassVar[str] = "tuning_table.md"
    figure_file: ClassVar[str] = "tuning_validation.png"
    title: ClassVar[str] = "tuning: mean validation sentence accuracy over "
    incomplete: ClassVar[str] = "not run"

    trials: ClassVar[tuple[tuple[str, ...], ...]] = tuple((c,) for c in TUNING_CONDITIONS)

    def note(self, trials: str, sizes: str) -> str:
        return (f"Cells: final validation sentence accuracy (free-running, %, seed {TRIAL_SEED}, {sizes} episodes "
                f"per set) on {trials} → their mean, which picks the kept learning rate (the YAML's on a tie). "
                "No test set is read.")


def build_tuning_table(trials: Iterable[str | Path], defaults: Iterable[str | Path]) -> TuningTable:
    """The trials under ``trials`` (conf/comparison/tuning.yaml's runs) beside the seed-0 runs of
    the tuning conditions under ``defaults`` at the YAML learning rate (``DEFAULT_LR``; the
    comparison's and the grid's results; runs at other rates there are passed over). Runs in ``trials`` of other seeds or conditions (a kept
    learning rate run on all six) are no trials and are passed over. Refuses a trial run twice
    and a trial whose config differs from its default run's in anything but the learning rate."""
    trial_files, default_files = result_files(trials), result_files(defaults)
    defaults_of: dict[tuple[str, str], tuple[Path, dict[str, Any]]] = {}
    for file, run in zip(default_files, load_runs(default_files)):
        condition = run["config"]["data"]["condition"]["name"]
        if (condition in TUNING_CONDITIONS and run["config"]["seed"] == TRIAL_SEED and uses_joints(run["config"])
                and learning_rate(run) == DEFAULT_LR):
            defaults_of[(architecture_of(run), condition)] = (file, run)
    val: dict[tuple[str, float, str], float] = {}
    seen: dict[tuple[str, float, str], Path] = {}
    sizes: set[int] = set()
    tabulated: list[dict[str, Any]] = []

    def add(file: Path, run: dict[str, Any]) -> None:
        key = (architecture_of(run), learning_rate(run), run["config"]["data"]["condition"]["name"])
        if key in seen:
            raise ValueError(f"{file} and {seen[key]} are both the trial {key}: pass each run once")
        seen[key] = file
        val[key] = run["metrics"]["val_final"][MODE]["sentence_acc"]
        tabulated.append(run)
        sizes.add(int(run["metrics"]["val_final"][MODE]["n_sentences"]))

    for file, run in defaults_of.values():
        add(file, run)
    for file, run in zip(trial_files, load_runs(trial_files)):
        arch, condition = architecture_of(run), run["config"]["data"]["condition"]["name"]
        if run["config"]["seed"] != TRIAL_SEED or condition not in TUNING_CONDITIONS:
            continue  # a kept learning rate's runs on the other conditions and seeds: not trials
        if (arch, condition) not in defaults_of:
            raise ValueError(f"{file}: no seed-{TRIAL_SEED} run of {arch} on {condition} among the defaults to compare "
                             "it with: pass the comparison's and the grid's results too")
        default_file, default = defaults_of[(arch, condition)]
        differ = differing_keys(default, run, (TRIAL_KEY,))
        if differ:
            raise ValueError(f"{file} differs from {default_file} in {differ[:5]}; a trial may differ only in {TRIAL_KEY}")
        add(file, run)
    return TuningTable(val, tuple(sorted(sizes)), Commits.of(tabulated))


@dataclass(frozen=True)
class DevTuningTable(RateChoice):
    """Generalization per (architecture, learning rate, condition, dev leave-out): the tuning
    redone by what the comparison is about, on the dev leave-outs only (conf/comparison/dev_tuning.yaml)."""

    table_file: ClassVar[str] = "dev_tuning_table.md"
    figure_file: ClassVar[str] = "dev_tuning_generalization.png"
    title: ClassVar[str] = "dev tuning: mean generalization over "
    incomplete: ClassVar[str] = "not all run"

    trials: ClassVar[tuple[tuple[str, ...], ...]] = DEV_TRIALS

    def note(self, trials: str, sizes: str) -> str:
        return (f"Cells: generalization sentence accuracy (free-running, %, seed {TRIAL_SEED}, {sizes} episodes per "
                f"set) on {trials} → their mean, which picks the kept learning rate (the YAML's on a tie). Dev "
                "leave-outs only: no test leave-out is read.")

    #: Generalization per (architecture, rate, condition, dev leave-out, seed), every seed run.
    seeds: dict[tuple[str, float, str, str, int], float] = field(default_factory=dict)

    def over_seeds(self, arch: str, lr: float, condition: str) -> dict[tuple[str, int], float]:
        """``{(dev leave-out, seed): generalization}`` of one row on one condition."""
        return {(lo, seed): v for (a, r, c, lo, seed), v in sorted(self.seeds.items())
                if (a, r, c) == (arch, lr, condition)}

    def seeded(self) -> list[tuple[str, float, str]]:
        """(architecture, rate, condition) with runs of more than one seed."""
        rows = sorted({key[:3] for key in self.seeds}, key=lambda k: (k[2], k[0] != BASELINE, k[0], k[1]))
        return [row for row in rows if len({seed for _, seed in self.over_seeds(*row)}) > 1]

    def seeds_markdown(self) -> list[str]:
        """Each row with several seeds: its dev trials over the seeds, and each pair of rows of a
        condition compared over the (leave-out, seed) runs both made; empty without any."""
        rows = self.seeded()
        if not rows:
            return []
        leave_outs = list(dict.fromkeys(trial[1] for trial in self.trials))
        lines = ["", "| architecture | condition | " + " | ".join(leave_outs) + " | every run |",
                 "|" + "---|" * (len(leave_outs) + 3)]
        for arch, lr, condition in rows:
            runs = self.over_seeds(arch, lr, condition)
            per: dict[str, list[float]] = {}
            for (lo, _), v in runs.items():
                per.setdefault(lo, []).append(v)
            cells = [mean_std_text(per[lo]) if lo in per else "–" for lo in leave_outs]
            lines.append(f"| {arch} (lr {lr:g}) | {condition_label(condition)} | " + " | ".join(cells)
                         + f" | {mean_std_text(list(runs.values()))} |")
        lines += ["", "Cells: generalization sentence accuracy (free-running, %) on each dev leave-out, mean ± std "
                      "(n seeds), and over every run of the row. Dev leave-outs only."]
        compared = paired_comparisons([(f"{arch} (lr {lr:g})", condition_label(condition),
                                        self.over_seeds(arch, lr, condition)) for arch, lr, condition in rows])
        return lines + (["", *compared] if compared else [])

    def markdown(self) -> str:
        provenance = self.commits.markdown()
        seeds = "\n".join(self.seeds_markdown())
        return super().markdown() + (f"{seeds}\n" if seeds else "") + (f"\n{provenance}" if provenance else "")


def build_dev_tuning_table(trials: Iterable[str | Path]) -> DevTuningTable:
    """The dev tuning's runs under ``trials``; each is read through
    ``leave_outs.dev_generalization``, so a run on a test leave-out raises ``ProtocolError``.
    Seed ``TRIAL_SEED``'s runs are the trials; other seeds' are tabulated beside them (never
    choose); runs of other conditions are passed over; a trial run twice, and runs of one
    architecture that differ in more than the learning rate, condition, leave-out and seed, are refused."""
    runs = dev_trials(trials, lambda run: (architecture_of(run), learning_rate(run)), (TRIAL_KEY,), "trial",
                      "experiments/architectures/dev_tuning/small", group_of=architecture_of, every_seed=True)
    seeds = {(architecture_of(t.run), learning_rate(t.run), t.condition, t.leave_out, t.seed): t.generalization
             for t in runs}
    generalization = {key[:4]: v for key, v in seeds.items() if key[4] == TRIAL_SEED}
    return DevTuningTable(generalization, tuple(sorted({t.episodes for t in runs})), Commits.of([t.run for t in runs]),
                          seeds)

"""The architecture comparison's table, rebuilt from the runs' results.json: rows architectures,
columns the comparison's conditions, cells generalization (mean ± std over seeds) with val and
constant beside; each architecture's parameter count and training time; a Welch test of every
cell against the study's LSTM; figures of generalization and of its per-slot accuracy.

The statistical rule: a difference to the LSTM is called real when Welch's two-sided t-test
over the seeds' generalization accuracies gives p < 0.05 (with three seeds a side this needs a
large, consistent difference; a cell with fewer than two seeds on either side is not tested).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from omegaconf import OmegaConf

from mmlang.data.conditions import COMPARISON_CONDITIONS, condition_label, in_study_order
from mmlang.files import PROJECT_ROOT
from mmlang.language import SLOTS
from mmlang.provenance import Commits
from mmlang.records import BASELINE, architecture_of, differing_keys, load_runs, normalized_config, result_files
from mmlang.reporting.repeats import SIGNIFICANCE, Spread, p_text, welch
from mmlang.reporting.report import TableAndFigure
from mmlang.reporting.study_table import CONDITION_KEYS, GENERALIZATION, MODE, seeds_of, visibility
from mmlang.visualize import accuracy_heatmap

#: The comparison's conditions (those conf/comparison/small.yaml sweeps), in the table's column
#: order: the study's.
CONDITIONS = in_study_order(COMPARISON_CONDITIONS)
#: Besides the condition and places, runs of one architecture may differ in the architecture's label.
ARCHITECTURE_KEYS = (*CONDITION_KEYS, "arch")
TABLE_FILE, CSV_FILE, SUMMARY_FILE = "architecture_table.md", "architecture_table.csv", "architecture_summary.md"
VALIDATION_FILE = "architecture_validation.md"
FIGURE_FILE, SLOTS_FIGURE_FILE = "architecture_generalization.png", "architecture_slots.png"


#: The learning rate every architecture's YAML trains with (conf/model/common/learner.yaml).
DEFAULT_LR = float(OmegaConf.load(PROJECT_ROOT / "conf" / "model" / "common" / "learner.yaml").optimizer.lr)


def learning_rate(run: dict[str, Any]) -> float:
    """The learning rate a run trained with (Adam's, ``model.optimizer.lr``)."""
    return float(run["config"]["model"]["optimizer"]["lr"])


def row_of(run: dict[str, Any]) -> str:
    """A run's row: its architecture, with its learning rate where the tuning kept another than
    the YAML's (``experiments/architectures/tuning/``), so that both settings have rows."""
    lr = learning_rate(run)
    return architecture_of(run) if lr == DEFAULT_LR else f"{architecture_of(run)} (lr {lr:g})"


@dataclass(frozen=True)
class ArchCell:
    """One (architecture, condition): spreads over its seeds."""

    seeds: tuple[int, ...]
    generalization: Spread
    val: Spread
    constant: Spread
    slots: dict[str, Spread]
    n_test: int


@dataclass(frozen=True)
class ArchitectureTable(TableAndFigure):
    cells: dict[tuple[str, str], ArchCell]
    parameters: dict[str, int | None]
    train_minutes: dict[str, Spread]
    commits: Commits = field(default_factory=Commits)  # what the runs in the cells were made with

    @property
    def architectures(self) -> list[str]:
        """The baseline first, then the others alphabetically."""
        return sorted({a for a, _ in self.cells}, key=lambda a: (a != BASELINE, a))

    def welch(self, arch: str, condition: str, spread: str = "generalization") -> tuple[float, float] | None:
        """(difference of means, two-sided p) of a cell's ``spread`` (``generalization`` or
        ``val``) against the baseline's, or None when not testable."""
        a, b = self.cells.get((arch, condition)), self.cells.get((BASELINE, condition))
        if arch == BASELINE or a is None or b is None:
            return None
        return welch(getattr(a, spread), getattr(b, spread))

    def _cell_text(self, arch: str, condition: str) -> str:
        cell = self.cells.get((arch, condition))
        if cell is None:
            return "missing"
        text = (f"**{cell.generalization.percent()}** (n={len(cell.seeds)}) · val {cell.val.percent()}"
                f" · const {cell.constant.percent()}")
        test = self.welch(arch, condition)
        if test is not None:
            diff, p = test
            text += f" · Δ {100 * diff:+.1f}, {p_text(p)}{' *' if p < SIGNIFICANCE else ''}"
        return text

    def markdown(self) -> str:
        header = ["architecture", "parameters", "train min/run", *(condition_label(c) for c in CONDITIONS)]
        lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
        for arch in self.architectures:
            params = self.parameters.get(arch)
            minutes = self.train_minutes.get(arch)
            row = [arch, f"{params:,}" if params else "n/a", f"{minutes.mean:.1f}" if minutes else "n/a",
                   *(self._cell_text(arch, c) for c in CONDITIONS)]
            lines.append("| " + " | ".join(row) + " |")
        sizes = sorted({c.n_test for c in self.cells.values()})
        lines += ["", f"Cells: generalization sentence accuracy, free-running, mean ± std over seeds (n), "
                      f"{'/'.join(map(str, sizes))} episodes per test set; val and constant beside. Δ: difference to "
                      f"the LSTM's mean in points, p: Welch's two-sided t-test over seeds; * p < {SIGNIFICANCE}."]
        provenance = self.commits.markdown()
        return "\n".join(lines) + "\n" + (f"\n{provenance}" if provenance else "")

    def summary_markdown(self) -> str:
        """The compact table the comparison's README shows: generalization mean ± std (n) and
        val per cell, bold with an arrow where Welch's test tells it from the LSTM."""
        header = ["architecture", "parameters", *(condition_label(c) for c in CONDITIONS)]
        lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
        for arch in self.architectures:
            cells = []
            for condition in CONDITIONS:
                cell = self.cells.get((arch, condition))
                if cell is None:
                    cells.append("–")
                    continue
                text = f"{cell.generalization.percent()} ({len(cell.seeds)}) val {100 * cell.val.mean:.0f}"
                test = self.welch(arch, condition)
                if test is not None and test[1] < SIGNIFICANCE:
                    text = f"**{text}** {'↑' if test[0] > 0 else '↓'}"
                cells.append(text)
            params = self.parameters.get(arch)
            lines.append(f"| {arch} | {f'{params:,}' if params else 'n/a'} | " + " | ".join(cells) + " |")
        return "\n".join(lines) + "\n"

    def validation_markdown(self) -> str:
        """Validation (what a choice of architecture may read) per cell, tested against the
        LSTM's, and each architecture's mean over the conditions it ran on all of."""
        header = ["architecture", *(condition_label(c) for c in CONDITIONS), "mean val"]
        lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
        for arch in self.architectures:
            cells = []
            for condition in CONDITIONS:
                cell = self.cells.get((arch, condition))
                test = self.welch(arch, condition, "val")
                cells.append("–" if cell is None else f"{cell.val.percent()} (n={len(cell.seeds)})" + (
                    "" if test is None else f" · Δ {100 * test[0]:+.1f}, {p_text(test[1])}{' *' if test[1] < SIGNIFICANCE else ''}"))
            vals = [self.cells[(arch, c)].val.mean for c in CONDITIONS if (arch, c) in self.cells]
            mean = f"{100 * sum(vals) / len(vals):.1f}" if len(vals) == len(CONDITIONS) else "–"
            lines.append(f"| {arch} | " + " | ".join(cells) + f" | {mean} |")
        lines += ["", "Cells: validation sentence accuracy (free-running, the final model), mean ± std over seeds (n); "
                      "Δ: difference to the LSTM's mean in points, p: Welch's two-sided t-test over seeds; "
                      f"* p < {SIGNIFICANCE}. Mean val: over the {len(CONDITIONS)} conditions, where all were run."]
        return "\n".join(lines) + "\n"

    def csv(self) -> str:
        rows = ["architecture,condition,seeds,generalization_mean,generalization_std,val_mean,constant_mean,"
                + ",".join(f"slot_{s}_mean" for s in SLOTS) + ",welch_p"]
        for (arch, condition), cell in sorted(self.cells.items()):
            test = self.welch(arch, condition)
            rows.append(",".join(map(str, [arch, condition, len(cell.seeds), cell.generalization.mean,
                                           cell.generalization.std, cell.val.mean, cell.constant.mean,
                                           *(cell.slots[s].mean if s in cell.slots else "" for s in SLOTS),
                                           "" if test is None else test[1]])))
        return "\n".join(rows) + "\n"

    def plot(self, path: str | Path) -> Path:
        """Generalization mean ± std (n) as architectures x conditions: a row per architecture
        (and per kept learning rate), however many there are."""
        cells = [[self.cells.get((a, c)) for c in CONDITIONS] for a in self.architectures]
        values = [[c.generalization.mean if c else math.nan for c in row] for row in cells]
        texts = [[f"{c.generalization.percent()} ({len(c.seeds)})" if c else "not run" for c in row] for row in cells]
        return accuracy_heatmap(path, self.architectures, [condition_label(c) for c in CONDITIONS], values, texts,
                                "generalization sentence accuracy (% mean ± std over seeds, (n))")

    def plot_slots(self, path: str | Path) -> Path:
        """Per-slot accuracy on the generalization set, (condition, slot) x architectures: which
        word each architecture still gets wrong."""
        rows = [f"{condition_label(c).removesuffix(' A4')} {slot}" for c in CONDITIONS for slot in SLOTS]
        values, texts = [], []
        for c in CONDITIONS:
            for slot in SLOTS:
                spreads = [self.cells[(a, c)].slots.get(slot) if (a, c) in self.cells else None for a in self.architectures]
                values.append([s.mean if s else math.nan for s in spreads])
                texts.append([f"{100 * s.mean:.0f}" if s else "" for s in spreads])
        return accuracy_heatmap(path, rows, self.architectures, values, texts,
                                "generalization set: slot accuracy (% mean over seeds)")

    def tables(self) -> dict[str, str]:
        return {TABLE_FILE: self.markdown(), CSV_FILE: self.csv(), SUMMARY_FILE: self.summary_markdown(),
                VALIDATION_FILE: self.validation_markdown()}

    def figures(self) -> dict[str, Callable[[Path], Path]]:
        return {FIGURE_FILE: self.plot, SLOTS_FIGURE_FILE: self.plot_slots}


def build_architecture_table(comparison: Iterable[str | Path], baseline: Iterable[str | Path] = ()) -> ArchitectureTable:
    """The table of every run under ``comparison`` (architectures' runs) and the baseline's runs
    of the comparison's conditions under ``baseline`` (the grid's results). Runs of one
    architecture must differ only in condition, seed and places; a seed given twice is refused."""
    files = result_files(comparison) + (result_files(baseline) if baseline else [])
    runs = load_runs(files)
    groups: dict[str, list[tuple[Path, dict[str, Any]]]] = {}
    for file, run in zip(files, runs):
        if run["config"]["data"]["condition"]["name"] in CONDITIONS and run["config"]["model"]["encoders"].get("joints"):
            groups.setdefault(row_of(run), []).append((file, run))
    cells, parameters, minutes = {}, {}, {}
    for arch, members in groups.items():
        first_file, first = members[0]
        for file, run in members[1:]:
            differ = differing_keys(first, run, ARCHITECTURE_KEYS)
            if differ:
                raise ValueError(f"{file} and {first_file} are both {arch!r} runs but their configs differ in "
                                 f"{differ[:5]}; an architecture's runs may differ only in condition and seed")
        parameters[arch] = first["parameters"]["trainable"] if "parameters" in first else trainable_parameters(first)
        minutes[arch] = Spread.of([r["seconds"]["training"] / 60 for _, r in members])
        for condition in CONDITIONS:
            of_condition = [(f, r) for f, r in members if r["config"]["data"]["condition"]["name"] == condition]
            if of_condition:
                cells[(arch, condition)] = _arch_cell(arch, condition, of_condition)
    in_cells = [run for members in groups.values() for _, run in members]  # each one is in a cell
    return ArchitectureTable(cells, parameters, minutes, Commits.of(in_cells))


def trainable_parameters(run: dict[str, Any]) -> int:
    """The trainable parameter count of a run's model, rebuilt from its config (for runs whose
    results.json predates the count)."""
    from hydra.utils import instantiate
    from omegaconf import OmegaConf

    from mmlang.models import parameter_counts

    model = instantiate(OmegaConf.create(normalized_config(run["config"])["model"]), _convert_="all")
    return parameter_counts(model)["trainable"]


def _arch_cell(arch: str, condition: str, members: Sequence[tuple[Path, dict[str, Any]]]) -> ArchCell:
    seen = seeds_of(members, f"{arch} on {condition}")
    v = visibility(condition)
    metrics = [run["metrics"] for _, run in members]

    def spread(set_name: str, key: str = "sentence_acc") -> Spread:
        return Spread.of([m[set_name][MODE][key] for m in metrics])

    generalization = GENERALIZATION.format(v=v)
    return ArchCell(tuple(sorted(seen)), spread(generalization), spread("val_final"),
                    spread(f"test_constant_{v}"), {s: spread(generalization, f"slot_acc/{s}") for s in SLOTS},
                    int(metrics[0][generalization][MODE]["n_sentences"]))

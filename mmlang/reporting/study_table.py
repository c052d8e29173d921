"""The study's results table, rebuilt from the runs' results.json: grouped by condition and
joint input, mean (sample std) over seeds, in the study's layout (V1/V2 x C1/C6 blocks, rows
train/val/constant/generalization, columns O4-X, O9-notX, O9-X each with A2 and A4, and the
no-joints block), as Markdown, CSV and LaTeX; one row per condition with the generalization
set's per-slot accuracy (which word fails); plus two figures: generalization with and without
joints, and generalization per held-out interaction.

Only runs of one grid are tabulated together: their configs may differ in the condition, the
joint input, the seed and where they ran, nothing else (``mmlang.records``).
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from mmlang.data import conditions as naming
from mmlang.data.conditions import STUDY_CONDITIONS, ConditionName, condition_label
from mmlang.language import SLOTS
from mmlang.provenance import Commits
from mmlang.records import differing_keys, load_runs, result_files, uses_joints
from mmlang.reporting.repeats import Spread, summarize
from mmlang.reporting.report import TableAndFigure
from mmlang.visualize import BarSeries, accuracy_heatmap, grouped_accuracy_bars

#: The language mode the study reports (the network's own words fed back).
MODE = "free_running"

#: The layout, from the study's naming scheme (``mmlang.data.conditions``): blocks by
#: visibility and colour table, columns by object set and actions.
VISIBILITIES = tuple(naming.VISIBILITIES)
COLOUR_TABLES = tuple(naming.COLOUR_TABLES)
#: The object columns: (code in condition names, label). Under C1, O4 is exclusive by construction.
OBJECT_COLUMNS = tuple(naming.OBJECT_SETS.items())
#: Table columns: (condition-name suffix, label), e.g. ("o9_notx_a4", "O9-notX A4").
COLUMNS = tuple((f"{code}_{a}", f"{label} {a_label}") for code, label in OBJECT_COLUMNS
                for a, a_label in naming.ACTION_SETS.items())
#: Table rows: (label, set name; {v} is the condition's visibility: V2 rows use the V2 test sets).
ROWS = (("train", "train_final"), ("val", "val_final"), ("constant", "test_constant_{v}"),
        ("generalization", "test_generalization_{v}"))
GENERALIZATION = "test_generalization_{v}"
#: Config keys in which the runs of one table may differ, besides those repeats may differ in.
CONDITION_KEYS = ("data.condition.name", "data.condition.actions", "data.condition.colours",
                  "data.condition.visible_objects", "model.encoders.joints")
#: What a cell of a condition without any finished run shows (never a zero).
MISSING = "missing"

TABLE_FILES = ("study_table.md", "study_table.csv", "study_table.tex", "conditions.md")
FIGURE_FILES = ("generalization_joints.png", "generalization_interactions.png")


@dataclass(frozen=True)
class Block:
    """The table's rows for one visibility and colour table, with or without joints."""

    visibility: str
    colours: str
    joints: bool

    @property
    def title(self) -> str:
        return (f"{naming.VISIBILITIES[self.visibility]} {naming.COLOUR_TABLES[self.colours]}"
                + ("" if self.joints else ", no joints"))

    def condition(self, column: str) -> str | None:
        """The condition in ``column`` (a ``COLUMNS`` suffix); None where the study has none."""
        name = f"{self.visibility}_{self.colours}_{column}"
        return name if name in STUDY_CONDITIONS else None


@dataclass(frozen=True)
class Cell:
    """One condition, with or without joints, summarised over its runs (seeds)."""

    seeds: tuple[int, ...]
    sets: dict[str, Spread]  # set name -> the table's metric over the runs
    interactions: dict[str, Spread]  # held-out sentence -> its sentence accuracy on the generalization set
    slots: dict[str, Spread]  # slot (action, colour, object) -> its accuracy on the generalization set
    sentences: dict[str, int]  # set name -> sentences evaluated (n_sentences)


@dataclass(frozen=True)
class StudyTable(TableAndFigure):
    """Every condition's cell, keyed by (condition, joints), and what the numbers are."""

    cells: dict[tuple[str, bool], Cell]
    metric: str
    held_out: tuple[str, ...]  # the generalization set's sentences
    commits: Commits = field(default_factory=Commits)  # what the runs were made with

    def blocks(self) -> list[Block]:
        """With joints: V1/V2 x C1/C6. Without: V1 (the study's ablation), and V2 if it was run."""
        without = [v for v in VISIBILITIES if v in naming.NO_JOINTS_VISIBILITIES
                   or any(not j and visibility(c) == v for c, j in self.cells)]
        return ([Block(v, c, True) for v in VISIBILITIES for c in COLOUR_TABLES]
                + [Block(v, c, False) for v in without for c in COLOUR_TABLES])

    def spread(self, condition: str, joints: bool, set_name: str) -> Spread | None:
        cell = self.cells.get((condition, joints))
        return cell.sets.get(set_name.format(v=visibility(condition))) if cell else None

    def rows(self) -> list[list[str]]:
        """The table as text: a header, then per block its four sets and its seed counts."""
        rows = [["block", "set", *(label for _, label in COLUMNS)]]
        for block in self.blocks():
            conditions = [block.condition(column) for column, _ in COLUMNS]
            for i, (label, set_name) in enumerate(ROWS):
                cells = [_mean_std(self.spread(c, block.joints, set_name)) if c else "" for c in conditions]
                rows.append([block.title if i == 0 else "", label, *cells])
            seeds = [str(len(self.cells[(c, block.joints)].seeds)) if (c, block.joints) in self.cells else "0" if c
                     else "" for c in conditions]
            rows.append(["", "seeds", *seeds])
        return rows

    def notes(self) -> list[str]:
        """What the numbers are, how many sentences each set has, and what empty cells mean."""
        sizes = ", ".join(f"{label} {self._sizes(set_name)}" for label, set_name in ROWS)
        return [f"Free-running {self.metric} in %: mean (sample std) over seeds; 'seeds' rows: runs per condition.",
                f"Sentences per set (n_sentences): {sizes}.",
                "Empty: not part of the study (C6-O9-X; under C6 the O4-X columns hold C6-O4, whose colours "
                f"are shared). {MISSING}: no finished run."]

    def _sizes(self, set_name: str) -> str:
        sizes = {n for (c, _), cell in self.cells.items() for s, n in cell.sentences.items()
                 if s == set_name.format(v=visibility(c))}
        return "/".join(map(str, sorted(sizes))) or "?"

    def markdown(self) -> str:
        header, *body = self.rows()
        lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
        lines += ["| " + " | ".join([f"**{row[0]}**" if row[0] else "", *row[1:]]) + " |" for row in body]
        provenance = self.commits.markdown()
        return "\n".join([*lines, "", *self.notes()]) + "\n" + (f"\n{provenance}" if provenance else "")

    def conditions_markdown(self) -> str:
        """One row per finished condition (study order, with joints first): seeds, the four sets
        as mean ± std, and the generalization set's slot accuracies, which say which word fails."""
        header = ["condition", "seeds", *(label for label, _ in ROWS), f"generalization {' / '.join(SLOTS)}"]
        lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
        for joints in (True, False):
            for condition in STUDY_CONDITIONS:
                cell = self.cells.get((condition, joints))
                if cell is None:
                    continue
                name = cell_label(condition, joints)
                sets = [_percent(self.spread(condition, joints, set_name)) for _, set_name in ROWS]
                slots = " / ".join(f"{100 * cell.slots[s].mean:.1f}" if s in cell.slots else "?" for s in SLOTS)
                lines.append("| " + " | ".join([name, str(len(cell.seeds)), *sets, slots]) + " |")
        notes = [f"Free-running {self.metric} in %, mean ± std over seeds; slots: mean accuracy of each word "
                 "on the generalization set (chance: 50 % action under A2, 25 % otherwise)."]
        return "\n".join([*lines, "", *notes]) + "\n"

    def csv(self) -> str:
        out = io.StringIO()
        csv.writer(out, lineterminator="\n").writerows(self.rows())
        return out.getvalue()

    def latex(self) -> str:
        """A booktabs tabular: object columns grouped over A2/A4, a rule between blocks."""
        actions, width = list(naming.ACTION_SETS.values()), len(COLUMNS) + 2
        span = len(actions)
        groups = " & ".join(rf"\multicolumn{{{span}}}{{c}}{{{label}}}" for _, label in OBJECT_COLUMNS)
        rules = " ".join(rf"\cmidrule(lr){{{3 + span * i}-{2 + span * (i + 1)}}}" for i in range(len(OBJECT_COLUMNS)))
        lines = [rf"\begin{{tabular}}{{ll{'c' * len(COLUMNS)}}}", r"\toprule", rf" & & {groups} \\", rules,
                 " & ".join(["block", "set", *actions * len(OBJECT_COLUMNS)]) + r" \\"]
        for row in self.rows()[1:]:
            if row[0]:
                lines.append(r"\midrule")
            lines.append(" & ".join(map(_latex, row)) + r" \\")
        lines += [r"\bottomrule", *(rf"\multicolumn{{{width}}}{{l}}{{\footnotesize {_latex(n)}}} \\" for n in self.notes()),
                  r"\end{tabular}"]
        return "\n".join(lines) + "\n"

    def plot_joints(self, path: str | Path) -> Path:
        """Generalization accuracy per condition, with and without joints (error bars: std)."""
        series = {}
        for joints, name in ((True, "with joints"), (False, "without joints")):
            expected = {b.condition(column) for b in self.blocks() if b.joints == joints for column, _ in COLUMNS}
            spreads = [self.spread(c, joints, GENERALIZATION) for c in STUDY_CONDITIONS]
            series[name] = BarSeries(
                [s.mean if s else math.nan for s in spreads],
                [s.percent() if s else MISSING if c in expected else "" for c, s in zip(STUDY_CONDITIONS, spreads)],
                [0.0 if s is None or math.isnan(s.std) else s.std for s in spreads])
        labels = ["{} {}\n{}".format(*condition_label(condition).split(" ", 2)) for condition in STUDY_CONDITIONS]
        return grouped_accuracy_bars(path, labels, series, f"generalization {self.metric} (mean ± std)")

    def plot_interactions(self, path: str | Path) -> Path:
        """Sentence accuracy on each held-out interaction, per condition (mean ± std)."""
        rows, values, texts = [], [], []
        for block in self.blocks():
            for column, _ in COLUMNS:
                condition = block.condition(column)
                if condition is None:
                    continue
                cell = self.cells.get((condition, block.joints))
                spreads = [cell.interactions.get(s) if cell else None for s in self.held_out]
                rows.append(cell_label(condition, block.joints))
                values.append([s.mean if s else math.nan for s in spreads])
                texts.append([s.percent() if s else MISSING for s in spreads])
        return accuracy_heatmap(path, rows, list(self.held_out), values, texts,
                                "generalization test set: sentence accuracy per held-out interaction (% mean ± std)")

    def tables(self) -> dict[str, str]:
        return dict(zip(TABLE_FILES, (self.markdown(), self.csv(), self.latex(), self.conditions_markdown())))

    def figures(self) -> dict[str, Callable[[Path], Path]]:
        return dict(zip(FIGURE_FILES, (self.plot_joints, self.plot_interactions)))


def cell_label(condition: str, joints: bool) -> str:
    """A table cell's row name: the condition's label, marked where the joints were left out."""
    return condition_label(condition) + ("" if joints else ", no joints")


def study_order(key: tuple[str, bool]) -> tuple[bool, int]:
    """Sort key of a (condition, joints) cell: with joints first, then the study's condition order."""
    return not key[1], STUDY_CONDITIONS.index(key[0])


def visibility(condition: str) -> str:
    """``v1`` or ``v2``: the first code of a condition's name."""
    return ConditionName.parse(condition).visibility


def build_table(paths: Iterable[str | Path], metric: str = "sentence_acc") -> StudyTable:
    """The table of every run under ``paths``; refuses runs of different grids (another scale,
    model or schedule), runs of conditions outside the study, and a seed given twice."""
    files = result_files(paths)
    return table_of(files, load_runs(files), metric)


def table_of(files: list[Path], runs: list[dict[str, Any]], metric: str = "sentence_acc") -> StudyTable:
    """The table of ``runs`` (read from ``files``), refused as ``build_table`` says."""
    for file, run in zip(files[1:], runs[1:]):
        differ = differing_keys(runs[0], run, CONDITION_KEYS)
        if differ:
            raise ValueError(f"{file} is not a run of the same grid as {files[0]}: their configs differ in "
                             f"{differ[:5]}; one table holds runs that differ only in condition, joint input, seed "
                             "and places (pass one scale's runs, e.g. experiments/results/small)")
    groups: dict[tuple[str, bool], list[tuple[Path, dict[str, Any]]]] = {}
    for file, run in zip(files, runs):
        condition = run["config"]["data"]["condition"]["name"]
        if condition not in STUDY_CONDITIONS:
            raise ValueError(f"{file}: condition {condition!r} is not one of the study's ({', '.join(STUDY_CONDITIONS)})")
        groups.setdefault((condition, uses_joints(run["config"])), []).append((file, run))
    held_out = tuple(" ".join(i) for i in runs[0]["config"]["data"]["condition"]["held_out"])
    cells = {key: _cell(key, members, metric, held_out) for key, members in groups.items()}
    return StudyTable(cells, metric, held_out, Commits.of(runs))


def _cell(key: tuple[str, bool], members: list[tuple[Path, dict[str, Any]]], metric: str,
          held_out: tuple[str, ...]) -> Cell:
    condition, joints = key
    by_seed = seeds_of(members, f"{condition} ({'with' if joints else 'without'} joints)",
                       " (e.g. experiments/results/small or outputs/grid/small, not both)")
    runs = [run for _, run in members]
    sets = {s: modes[MODE] for s, modes in summarize(runs, metric).items() if MODE in modes}
    generalization = [r["metrics"].get(GENERALIZATION.format(v=visibility(condition)), {}).get(MODE, {}) for r in runs]

    def over_runs(names: dict[str, str]) -> dict[str, Spread]:
        """``{name: Spread}`` of the generalization set's metric ``names[name]``, where runs have it."""
        values = {name: [m[key] for m in generalization if key in m] for name, key in names.items()}
        return {name: Spread.of(v) for name, v in values.items() if v}

    interactions = over_runs({s: "interaction_acc/" + s.replace(" ", "_") for s in held_out})
    slots = over_runs({s: f"slot_acc/{s}" for s in SLOTS})
    sentences = {s: int(runs[0]["metrics"][s][MODE]["n_sentences"]) for s in sets
                 if "n_sentences" in runs[0]["metrics"][s][MODE]}
    return Cell(tuple(sorted(by_seed)), sets, interactions, slots, sentences)


def seeds_of(members: Iterable[tuple[Path, dict[str, Any]]], what: str, hint: str = "") -> dict[int, Path]:
    """``{seed: results.json}`` of one cell's runs; the same seed given twice is refused, naming
    both files, ``what`` the cell is and ``hint`` on how to pass each run once."""
    by_seed: dict[int, Path] = {}
    for file, run in members:
        seed = run["config"]["seed"]
        if seed in by_seed:
            raise ValueError(f"{file} and {by_seed[seed]} are both seed {seed} of {what}: pass each run once{hint}")
        by_seed[seed] = file
    return by_seed


def _mean_std(spread: Spread | None) -> str:
    """The study's cell format in percent: ``mean (std)``; the mean alone for a single run."""
    if spread is None:
        return MISSING
    if math.isnan(spread.std):
        return f"{100 * spread.mean:.1f}"
    return f"{100 * spread.mean:.1f} ({100 * spread.std:.1f})"


def _percent(spread: Spread | None) -> str:
    return spread.percent() if spread else MISSING


def _latex(text: str) -> str:
    for char in "&%_#":
        text = text.replace(char, "\\" + char)
    return text

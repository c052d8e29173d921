"""The routing search (conf/comparison/dev_routing.yaml): which modalities each word slot of the
modular read-out reads, *selected* on the dev leave-outs' generalization, not named by hand.

Every candidate routes all slots alike (conf/routing/: vision, joints, or both). The slots are
separate cores that share only the timing core, so a slot's route is judged by its own word:
each slot keeps the candidate under which its word accuracy on the dev generalization sets,
averaged over the dev-tuning conditions and both dev leave-outs, is highest (on a tie, the
candidate that reads every modality: no restriction without evidence). Every accuracy is read
through ``leave_outs.dev_generalization``, so a test leave-out's run stops the search.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

from mmlang.data.conditions import DEV_TUNING_CONDITIONS, condition_label
from mmlang.data.leave_outs import DEV_GRID_LEAVE_OUTS, dev_generalization, leave_out_of
from mmlang.language import SLOTS
from mmlang.provenance import Commits
from mmlang.records import differing_keys, load_runs, result_files
from mmlang.reporting.leave_outs import LEAVE_OUT_KEYS
from mmlang.reporting.report import TableAndFigure
from mmlang.reporting.study_table import CONDITION_KEYS, GENERALIZATION, MODE, visibility
from mmlang.visualize import accuracy_heatmap

#: What a candidate may change in a run's config, beside condition and leave-out.
ROUTING_KEYS = ("routing", "model.prior")
#: The seed every candidate runs.
SEARCH_SEED = 0
#: A row of the table: the whole sentence, beside each slot's word.
SENTENCE = "sentence"


def route_of(run: dict[str, Any]) -> tuple[str, ...]:
    """The modalities every slot of a candidate reads (sorted); refuses a run whose slots are
    routed differently, which is no candidate of this search."""
    prior = run["config"]["model"].get("prior") or {}
    routes = {slot: tuple(sorted(prior.get(slot, ()))) for slot in SLOTS}
    if len(set(routes.values())) != 1 or not routes[SLOTS[0]]:
        raise ValueError(f"model.prior {prior} routes the slots differently (or not at all); a routing candidate "
                         f"gives every slot of {SLOTS} the same modalities")
    return routes[SLOTS[0]]


@dataclass(frozen=True)
class DevRoutingTable(TableAndFigure):
    """Dev generalization per (candidate route, row, condition, dev leave-out); a row is a slot
    (its word's accuracy) or ``SENTENCE``."""

    values: dict[tuple[tuple[str, ...], str, str, str], float]
    episodes: tuple[int, ...]  # the sizes of the sets the accuracies are measured on
    commits: Commits = field(default_factory=Commits)

    table_file: ClassVar[str] = "dev_routing_table.md"
    figure_file: ClassVar[str] = "dev_routing_generalization.png"
    trials: ClassVar[tuple[tuple[str, str], ...]] = tuple((c, name) for c in DEV_TUNING_CONDITIONS
                                                          for name in DEV_GRID_LEAVE_OUTS)

    @property
    def routes(self) -> list[tuple[str, ...]]:
        """The candidates, the unrestricted one (most modalities) last."""
        return sorted({key[0] for key in self.values}, key=lambda r: (len(r), r))

    def score(self, route: tuple[str, ...], row: str) -> float | None:
        """Mean over the trials; None until every one has run."""
        values = [self.values.get((route, row, *trial)) for trial in self.trials]
        return None if None in values else sum(values) / len(values)

    def chosen(self, slot: str) -> tuple[str, ...] | None:
        """The route the slot keeps; None until every candidate has run every trial."""
        scores = {route: self.score(route, slot) for route in self.routes}
        if not scores or None in scores.values():
            return None
        best = max(scores.values())
        return [route for route in self.routes if scores[route] == best][-1]  # a tie: the widest

    def selection(self) -> dict[str, list[str]] | None:
        """``model.prior`` of the selected model (``{slot: [modalities]}``); None until complete."""
        chosen = {slot: self.chosen(slot) for slot in SLOTS}
        return None if None in chosen.values() else {slot: list(route) for slot, route in chosen.items()}

    @staticmethod
    def label(route: tuple[str, ...]) -> str:
        return " + ".join(route)

    def markdown(self) -> str:
        header = ["word", *(f"reads {self.label(r)}" for r in self.routes), "kept"]
        lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
        for row in (*SLOTS, SENTENCE):
            cells = []
            for route in self.routes:
                parts = [f"{100 * v:.1f}" if (v := self.values.get((route, row, *trial))) is not None else "–"
                         for trial in self.trials]
                score = self.score(route, row)
                cells.append(" / ".join(parts) + (f" → **{100 * score:.1f}**" if score is not None else ""))
            kept = "" if row == SENTENCE else (self.label(c) if (c := self.chosen(row)) else "not all run")
            lines.append(f"| {row} | " + " | ".join(cells) + f" | {kept} |")
        trials = " / ".join(f"{condition_label(c)} on {name}" for c, name in self.trials)
        lines += ["", f"Cells: generalization accuracy of the slot's word (and of the whole sentence; free-running, "
                      f"%, seed {SEARCH_SEED}, {'/'.join(map(str, self.episodes))} episodes per set) on {trials} → "
                      "their mean. Each slot keeps the route whose mean is highest (the widest on a tie). Dev "
                      "leave-outs only: no test leave-out is read."]
        selection = self.selection()
        if selection:
            lines += ["", "Selected routing (conf/arch/slots_selected_attention.yaml): "
                      + "; ".join(f"{slot} reads {self.label(tuple(r))}" for slot, r in selection.items()) + "."]
        provenance = self.commits.markdown()
        return "\n".join(lines) + "\n" + (f"\n{provenance}" if provenance else "")

    def plot(self, path: str | Path) -> Path:
        rows = [*SLOTS, SENTENCE]
        values = [[self.score(r, row) if self.score(r, row) is not None else math.nan for r in self.routes]
                  for row in rows]
        texts = [[f"{100 * v:.1f}{' kept' if row != SENTENCE and r == self.chosen(row) else ''}"
                  if not math.isnan(v) else "not all run" for r, v in zip(self.routes, line)]
                 for row, line in zip(rows, values)]
        return accuracy_heatmap(path, rows, [f"reads {self.label(r)}" for r in self.routes], values, texts,
                                "routing search: mean dev generalization per word")


def build_dev_routing_table(runs: Iterable[str | Path]) -> DevRoutingTable:
    """The routing search's runs under ``runs``, each read through ``dev_generalization`` (a run on
    a test leave-out raises ``ProtocolError``). Runs of other seeds or conditions are passed
    over; a candidate run twice, and runs that differ in more than route, condition and
    leave-out, are refused."""
    files = result_files(runs)
    values: dict[tuple[tuple[str, ...], str, str, str], float] = {}
    seen: dict[tuple[tuple[str, ...], str, str], Path] = {}
    first: tuple[Path, dict[str, Any]] | None = None
    sizes: set[int] = set()
    tabulated = []
    for file, run in zip(files, load_runs(files)):
        condition = run["config"]["data"]["condition"]["name"]
        if run["config"]["seed"] != SEARCH_SEED or condition not in DEV_TUNING_CONDITIONS:
            continue
        sentence = dev_generalization(run)  # the protocol's one door: a test leave-out's run stops here
        route, name = route_of(run), leave_out_of(run)
        if (route, condition, name) in seen:
            raise ValueError(f"{file} and {seen[route, condition, name]} are both the candidate "
                             f"{(route, condition, name)}: pass each run once")
        first = first or (file, run)
        first_file, reference = first
        differ = differing_keys(reference, run, (*ROUTING_KEYS, *CONDITION_KEYS, *LEAVE_OUT_KEYS))
        if differ:
            raise ValueError(f"{file} differs from {first_file} in {differ[:5]}; candidates may differ only in "
                             "their route, condition and leave-out")
        seen[route, condition, name] = file
        values[route, SENTENCE, condition, name] = sentence
        for slot in SLOTS:
            values[route, slot, condition, name] = dev_generalization(run, metric=f"slot_acc/{slot}")
        sizes.add(int(run["metrics"][GENERALIZATION.format(v=visibility(condition))][MODE]["n_sentences"]))
        tabulated.append(run)
    if not values:
        raise ValueError(f"no routing candidate (seed {SEARCH_SEED} of {', '.join(DEV_TUNING_CONDITIONS)}) among the "
                         "runs given: pass experiments/architectures/dev_routing/small")
    return DevRoutingTable(values, tuple(sorted(sizes)), Commits.of(tabulated))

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

from mmlang.data.conditions import condition_label
from mmlang.data.leave_outs import dev_generalization
from mmlang.language import SLOTS
from mmlang.provenance import Commits
from mmlang.reporting.report import TableAndFigure
from mmlang.reporting.tuning import DEV_TRIALS, TRIAL_SEED, dev_trials, trial_cell, trial_mean
from mmlang.visualize import accuracy_heatmap

#: What a candidate may change in a run's config, beside condition and leave-out.
ROUTING_KEYS = ("routing", "model.prior")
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
    trials: ClassVar[tuple[tuple[str, str], ...]] = DEV_TRIALS

    @property
    def routes(self) -> list[tuple[str, ...]]:
        """The candidates, the unrestricted one (most modalities) last."""
        return sorted({key[0] for key in self.values}, key=lambda r: (len(r), r))

    def trial_values(self, route: tuple[str, ...], row: str) -> list[float | None]:
        return [self.values.get((route, row, *trial)) for trial in self.trials]

    def score(self, route: tuple[str, ...], row: str) -> float | None:
        """Mean over the trials; None until every one has run."""
        return trial_mean(self.trial_values(route, row))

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
            cells = [trial_cell(self.trial_values(route, row)) for route in self.routes]
            kept = "" if row == SENTENCE else (self.label(c) if (c := self.chosen(row)) else "not all run")
            lines.append(f"| {row} | " + " | ".join(cells) + f" | {kept} |")
        trials = " / ".join(f"{condition_label(c)} on {name}" for c, name in self.trials)
        lines += ["", f"Cells: generalization accuracy of the slot's word (and of the whole sentence; free-running, "
                      f"%, seed {TRIAL_SEED}, {'/'.join(map(str, self.episodes))} episodes per set) on {trials} → "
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
    values: dict[tuple[tuple[str, ...], str, str, str], float] = {}
    trials = dev_trials(runs, lambda run: (route_of(run),), ROUTING_KEYS, "candidate",
                        "experiments/architectures/dev_routing/small")
    for trial in trials:
        route = route_of(trial.run)
        values[route, SENTENCE, trial.condition, trial.leave_out] = trial.generalization
        for slot in SLOTS:
            values[route, slot, trial.condition, trial.leave_out] = dev_generalization(trial.run,
                                                                                      metric=f"slot_acc/{slot}")
    return DevRoutingTable(values, tuple(sorted({t.episodes for t in trials})), Commits.of([t.run for t in trials]))

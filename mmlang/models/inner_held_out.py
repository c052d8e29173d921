"""Routes learned on combinations the network has not been trained on: the modular read-out
(``slots``) whose gates are fit by held-out combinations of its own training set, not by the
training loss.

On the trained combinations of C1-O4 vision names the action as well as the joints do, so no
training loss and no validation set (trained combinations only) can tell the two routes apart;
only an unseen combination can. This model makes some of its own: for the first
``route_fraction`` of the epochs it holds out a few of the training set's sentences (each of
their words still heard in the others), and

- the timing and slot cores learn on the other sentences only, each slot of each episode
  reading a route (a non-empty set of the gated modalities) drawn uniformly, so that every
  route is trained and none is starved: per-slot modality dropout;
- the gates learn on the held-out sentences only, through a mixture over the routes: each
  slot's word is ``sum_r pi_slot(r) p_r(word)`` with the cores' predictions under each route
  held fixed, so a route's weight grows where it names a combination its core never saw.
  ``pi_slot`` is the product of the slot's gates' open probabilities (sigmoid of their
  log-odds), renormalized over the non-empty routes.

Then each slot keeps its most probable route, and the cores go on learning on every training
sentence through the kept routes. What it assumes: that a sentence's words compose, so the
route that names held-out training combinations is the one that will name held-out test
combinations. It reads no dev or test leave-out and names no slot's modality.
"""

from __future__ import annotations

import itertools
import logging
import math
from collections.abc import Sequence
from typing import Any

import torch
from tensordict import TensorDictBase
from torch import Tensor
from torch.nn import functional as F

from mmlang.keys import MASK, WORD
from mmlang.language import SLOT_OF_WORD, SLOTS, VOCABULARY
from mmlang.models.learner import Batch
from mmlang.models.slots import SlotModularNetwork

log = logging.getLogger(__name__)


def sentences_of(words: Tensor, mask: Tensor) -> Tensor:
    """Each episode's sentence as ``[B, slots]`` word ids (``SLOTS`` order; -1 for a slot its
    sentence lacks), read from the target words of its valid frames."""
    slot_of = torch.tensor(SLOT_OF_WORD, device=words.device)[words]
    return torch.stack([torch.where((slot_of == k) & mask, words, -1).amax(dim=1) for k in range(len(SLOTS))], dim=1)


def hold_out_sentences(sentences: Sequence[tuple[int, ...]], fraction: float, generator: torch.Generator
                       ) -> set[tuple[int, ...]]:
    """About ``fraction`` of the distinct ``sentences``, drawn in a random order and kept only
    while every word of a held-out sentence is still in a sentence that is not held out (so each
    held-out one is a new combination of heard words)."""
    distinct = sorted(set(sentences))
    wanted = math.ceil(fraction * len(distinct))
    held: set[tuple[int, ...]] = set()
    for index in torch.randperm(len(distinct), generator=generator).tolist():
        if len(held) == wanted:
            break
        candidate = distinct[index]
        kept = [s for s in distinct if s not in held and s != candidate]
        if all(word < 0 or any(s[k] == word for s in kept) for k, word in enumerate(candidate)):
            held.add(candidate)
    return held


class InnerHeldOutRouting(SlotModularNetwork):
    """``SlotModularNetwork`` whose gates learn from held-out training sentences (module docstring).

    Args:
        route_lr: the gates' own learning rate (a parameter group of the optimizer): they learn
            from the few held-out episodes of each batch, in part of the epochs.
        route_fraction: the share of ``trainer.max_epochs`` (rounded up) in which routes are
            chosen; after it, each slot reads its kept route.
        held_out_fraction: the share of the training set's distinct sentences held out then.
        seed: seeds the held-out draw and the routes drawn for the cores (``None``:
            ``torch.initial_seed()`` at fit start, as the curriculum's).
        **slots: ``SlotModularNetwork``'s arguments; ``penalty_weight`` must be 0 (no L0
            penalty: the held-out sentences decide), and the gates' temperature is unused.
    """

    def __init__(self, route_lr: float, route_fraction: float, held_out_fraction: float, seed: int | None,
                 **slots: Any) -> None:
        super().__init__(**slots)
        if not 0 < route_fraction < 1 or not 0 < held_out_fraction < 1:
            raise ValueError(f"route_fraction={route_fraction}, held_out_fraction={held_out_fraction}: each must lie "
                             "strictly between 0 and 1 (some epochs and sentences for each side)")
        if self.penalty_weight != 0:
            raise ValueError(f"penalty_weight={self.penalty_weight}: InnerHeldOutRouting's gates learn from held-out "
                             "sentences, not from an L0 penalty; set it to 0")
        empty = [slot for slot, row in zip(SLOTS, self.fixed_gates.tolist()) if not math.isnan(row[0]) and not any(row)]
        if empty:
            raise ValueError(f"prior gives {empty} no modality: InnerHeldOutRouting's routes read at least one of "
                             f"{self.gated}")
        self.route_lr, self.route_fraction, self.held_out_fraction, self.seed = (route_lr, route_fraction,
                                                                                held_out_fraction, seed)
        #: Every non-empty set of the gated encoders, as 0/1 gate rows ``[routes, gated]``.
        routes = [r for r in itertools.product((0.0, 1.0), repeat=len(self.gated)) if any(r)]
        self.register_buffer("routes", torch.tensor(routes), persistent=False)
        self.register_buffer("word_slot_index", torch.tensor([max(s, 0) for s in SLOT_OF_WORD]), persistent=False)
        self.held_out: set[tuple[int, ...]] = set()
        self.route_epochs = 0
        self._generator: torch.Generator | None = None
        self._episode_gates: Tensor | None = None  # [B, slots, gated] while the cores learn

    # ----------------------------------------------------------------- routes

    def route_log_weights(self) -> Tensor:
        """``log pi`` ``[slots, routes]``: the gates' open probabilities multiplied per route,
        renormalized over the non-empty routes; a slot fixed by ``prior`` has its route only."""
        alpha = self.gates.log_alpha
        log_open, log_closed = F.logsigmoid(alpha), F.logsigmoid(-alpha)
        log_w = log_open @ self.routes.T + log_closed @ (1 - self.routes).T
        fixed = self.fixed_gates[:, None, :]
        is_fixed_route = (self.routes[None] == fixed).all(dim=-1)
        log_w = torch.where(self.fixed_gates.isnan().any(dim=-1, keepdim=True), log_w,
                            torch.where(is_fixed_route, 0.0, -math.inf))
        return F.log_softmax(log_w, dim=-1)

    def kept_routes(self) -> Tensor:
        """The gates ``[slots, gated]`` of each slot's most probable route."""
        return self.routes[self.route_log_weights().argmax(dim=-1)]

    def gate_values(self) -> Tensor:
        return self.kept_routes() if self._episode_gates is None else self._episode_gates

    @property
    def choosing_routes(self) -> bool:
        return self.current_epoch < self.route_epochs

    # ----------------------------------------------------------------- training

    @property
    def generator(self) -> torch.Generator:
        if self._generator is None:
            self._generator = torch.Generator().manual_seed(torch.initial_seed() if self.seed is None else self.seed)
        return self._generator

    def on_fit_start(self) -> None:
        """Hold out sentences of the training set (the DataModule's ``train`` split)."""
        datamodule = self.trainer.datamodule
        if datamodule is None or not hasattr(datamodule, "dataset"):
            raise ValueError("InnerHeldOutRouting holds out sentences of the training set: fit it with a DataModule "
                             "that serves dataset('train') (mmlang.data.StudyDataModule)")
        max_epochs = self.trainer.max_epochs
        if max_epochs is None or max_epochs < 1:
            raise ValueError(f"trainer.max_epochs={max_epochs}: InnerHeldOutRouting chooses routes in the first "
                             f"route_fraction={self.route_fraction} of the epochs, so it needs a number of epochs")
        train = datamodule.dataset("train").td
        sentences = [tuple(s) for s in sentences_of(train[WORD], train[MASK]).tolist()]
        self.route_epochs = math.ceil(self.route_fraction * max_epochs)
        if not self.held_out:  # a resumed run has it from its checkpoint
            self.held_out = hold_out_sentences(sentences, self.held_out_fraction, self.generator)
        if not self.held_out:
            raise ValueError(f"no sentence of the {len(set(sentences))} in the training set can be held out with each "
                             "of its words still heard in the others: InnerHeldOutRouting needs more combinations")
        log.info("routes chosen in epochs 0-%d on %d held-out training sentences: %s", self.route_epochs - 1,
                 len(self.held_out), "; ".join(" ".join(VOCABULARY[w] for w in s if w >= 0) for s in sorted(self.held_out)))

    def training_step(self, batch: Batch, batch_idx: int) -> Tensor:
        if not self.choosing_routes:
            return super().training_step(batch, batch_idx)
        sentences = sentences_of(batch[WORD], batch[MASK]).tolist()
        held = torch.tensor([tuple(s) in self.held_out for s in sentences], device=self.device)
        route_loss = self.route_loss(_episodes(batch, held)) if bool(held.any()) else None
        if route_loss is not None:
            self.log("train/route_loss", route_loss, on_step=True, on_epoch=True, batch_size=int(held.sum()),
                     sync_dist=True)
        if bool(held.all()):
            return route_loss
        trained = _episodes(batch, ~held)
        drawn = torch.randint(len(self.routes), (int((~held).sum()), len(SLOTS)), generator=self.generator)
        gates = self.routes[drawn.to(self.device)]
        self._episode_gates = torch.where(self.fixed_gates.isnan(), gates, self.fixed_gates)
        try:
            loss = super().training_step(trained, batch_idx)
        finally:
            self._episode_gates = None
        return loss if route_loss is None else loss + route_loss

    def route_loss(self, held: Batch) -> Tensor:
        """Cross-entropy of the held-out episodes' words under each slot's mixture over routes;
        only the gates learn from it (the cores' predictions are taken without gradient)."""
        mask, words = held[MASK], held[WORD]
        per_route = []
        with torch.no_grad():
            for route in self.routes:
                self._episode_gates = route.expand(mask.shape[0], len(SLOTS), -1)
                try:
                    per_route.append(F.log_softmax(self(held, "teacher_forced"), dim=-1))
                finally:
                    self._episode_gates = None
        log_pi = self.route_log_weights()[self.word_slot_index]  # [words, routes]; n/a: same under every route
        mixed = torch.logsumexp(torch.stack(per_route, dim=-1) + log_pi, dim=-1)
        return F.nll_loss(mixed[mask], words[mask])

    def parameter_groups(self) -> list[dict[str, Any]]:
        """The gates in a group of their own, at ``route_lr``."""
        gates = self.gates.log_alpha
        return [{"params": [p for p in self.parameters() if p.requires_grad and p is not gates]},
                {"params": [gates], "lr": self.route_lr}]

    def on_train_epoch_end(self) -> None:
        super().on_train_epoch_end()
        weights = self.route_log_weights().exp()
        for k, slot in enumerate(SLOTS):
            for r, route in enumerate(self.routes.tolist()):
                name = "+".join(n for n, g in zip(self.gated, route) if g)
                self.log(f"routes/{slot}/{name}", weights[k, r], sync_dist=True)  # equal on every process

    def on_save_checkpoint(self, checkpoint: dict[str, Any]) -> None:
        super().on_save_checkpoint(checkpoint)
        checkpoint["inner_held_out"] = {"generator": self.generator.get_state(), "held_out": sorted(self.held_out)}

    def on_load_checkpoint(self, checkpoint: dict[str, Any]) -> None:
        super().on_load_checkpoint(checkpoint)
        if "inner_held_out" in checkpoint:
            self.generator.set_state(checkpoint["inner_held_out"]["generator"])
            self.held_out = {tuple(s) for s in checkpoint["inner_held_out"]["held_out"]}


def _episodes(batch: Batch, index: Tensor) -> Batch:
    """The episodes of ``batch`` at boolean ``index``."""
    return batch[index] if isinstance(batch, TensorDictBase) else {key: value[index] for key, value in batch.items()}

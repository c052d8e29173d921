"""Routes learned on combinations the network has not been trained on: the modular read-out
(``slots``) whose routes are chosen by held-out combinations of its own training set, not by the
training loss.

On the trained combinations of C1-O4 vision names the action as well as the joints do, so no
training loss and no validation set (trained combinations only) can tell the two routes apart;
only an unseen combination can. This model makes some of its own: for the first
``route_fraction`` of the epochs it holds out a few of the training set's sentences (each of
their words still heard in the others), and

- the timing and slot cores learn on the other sentences only, each slot of each episode
  reading a route (a non-empty set of the gated modalities) drawn uniformly, so that every
  route is trained and none is starved: per-slot modality dropout;
- in the last of those epochs, each held-out episode is also read under every route (without
  gradient), and each slot's word log-likelihood is summed per route;
- at that epoch's end each slot keeps the route under which its word is most likely on the
  held-out sentences (the widest where two are equal), and reads it from then on while the cores
  learn on every training sentence. Until then every slot reads everything.
- with ``cover_words``, the held-out sentences say as many words of each slot as their number
  allows (three of V1-C1-O4-A4's twelve say three actions), so every kind of word is tried on a
  new combination: a uniform draw may hold out only pick-ups and put-downs, which vision names
  for unseen objects too, and leave the action's routes nearly tied;
- with ``folds`` > 1, the route epochs are that many rounds, each from the fit's initial
  parameters and a new optimizer, each holding out one part of a partition of the training
  set's sentences (each part's words heard in the others): every training sentence is scored
  once, and the choice reads the scores of all rounds;
- with ``validation_margin``, a route may be kept only if, in the validation set's episodes
  (trained combinations) of the last route epoch, its slot's words are at most that many nats per
  word frame less likely under it than under the slot's best route there: a route that cannot
  name the combinations the network was trained on is vetoed, however its held-out sentences
  scored (the held-out sentences are few, and on V1-C1-O9-notX-A4 one draw's object slot kept the
  joints, which name no object of a trained combination either). Validation holds trained
  combinations only, so the veto reads no leave-out;
- with ``refit_below`` (and ``restart``), each slot's fit is checked once the network has trained
  ``refit_after`` of the epochs after the restart through its kept routes: a slot that names
  fewer than ``refit_below`` of its words in that epoch's training episodes (free-running, as
  the metrics read a sentence, in eval mode, so nothing random is drawn; teacher-forced, each
  word's first frame would hand the slot the rest of it) gives up its route for the next best
  by the held-out sentences (the vetoes still holding), and the network starts again from its
  initial parameters for the remaining epochs. A route that cannot fit the training set names nothing new either;
  it reads only the training set. Where every slot fits, the network is bit for bit the one
  without the check;
- with ``restart``, the network then starts its training again: its parameters back to their
  values at the fit's start, a new optimizer and learning-rate schedule, and the remaining epochs
  on every sentence through the kept routes. The routes are found by a first training, the
  network is trained by a second, as if the routes had been given (but they were not: nothing
  is named); the first training's cores, fitted through random routes on three quarters of the
  sentences, are not carried into the second.

What it assumes: that a sentence's words compose, so the route that names held-out training
combinations is the one that will name held-out test combinations. It reads no dev or test
leave-out and names no slot's modality; the choice is the model's own, made from its training
set (the routing search, ``comparison=dev_routing``, makes the same kind of choice on dev
leave-outs instead).
"""

from __future__ import annotations

import itertools
import logging
import math
from collections import Counter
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
from mmlang.seeding import SeededDraws

log = logging.getLogger(__name__)


def sentences_of(words: Tensor, mask: Tensor) -> Tensor:
    """Each episode's sentence as ``[B, slots]`` word ids (``SLOTS`` order; -1 for a slot its
    sentence lacks), read from the target words of its valid frames."""
    slot_of = torch.tensor(SLOT_OF_WORD, device=words.device)[words]
    return torch.stack([torch.where((slot_of == k) & mask, words, -1).amax(dim=1) for k in range(len(SLOTS))], dim=1)


def _heard(sentence: tuple[int, ...], others: Sequence[tuple[int, ...]]) -> bool:
    """Whether each word of ``sentence`` is, in its slot, in one of ``others``."""
    return all(word < 0 or any(s[k] == word for s in others) for k, word in enumerate(sentence))


def partition_sentences(sentences: Sequence[tuple[int, ...]], folds: int, generator: torch.Generator,
                        tries: int = 100) -> list[set[tuple[int, ...]]]:
    """The distinct ``sentences`` dealt in a random order into ``folds`` parts of (nearly) equal
    size, such that every word of a part is heard outside it; a sentence with a word no other
    sentence says is dealt to none (it is never held out). Redealt up to ``tries`` times, ``[]``
    where no deal succeeds."""
    distinct = sorted(set(sentences))
    dealt = [s for s in distinct if _heard(s, [o for o in distinct if o != s])]
    for _ in range(tries):
        order = torch.randperm(len(dealt), generator=generator).tolist()
        parts = [{dealt[i] for i in order[k::folds]} for k in range(folds)]
        if all(parts) and all(_heard(s, [o for o in distinct if o not in part]) for part in parts for s in part):
            return parts
    return []


def hold_out_sentences(sentences: Sequence[tuple[int, ...]], fraction: float, generator: torch.Generator,
                       cover_words: bool = False) -> set[tuple[int, ...]]:
    """About ``fraction`` of the distinct ``sentences``, drawn in a random order and kept only
    while every word of a held-out sentence is still in a sentence that is not held out (so each
    held-out one is a new combination of heard words).

    With ``cover_words``, each next one is the first in that order that adds the most words (in
    their slots) the held-out ones do not say yet: three held-out sentences of four actions say
    three actions, where a uniform draw may say two of the same kind and leave a route untested.
    """
    distinct = sorted(set(sentences))
    wanted = math.ceil(fraction * len(distinct))
    # how many sentences not held out say each (slot, word): a sentence may go while each of its words has another
    saying = Counter((k, w) for s in distinct for k, w in enumerate(s) if w >= 0)
    held: list[tuple[int, ...]] = []
    candidates = [distinct[i] for i in torch.randperm(len(distinct), generator=generator).tolist()]
    while len(held) < wanted:
        allowed = [c for c in candidates if all(w < 0 or saying[k, w] > 1 for k, w in enumerate(c))]
        if not allowed:
            break
        said = {(k, w) for h in held for k, w in enumerate(h)}
        new_words = [sum(w >= 0 and (k, w) not in said for k, w in enumerate(c)) if cover_words else 0 for c in allowed]
        chosen = allowed[new_words.index(max(new_words))]
        held.append(chosen)
        saying.subtract((k, w) for k, w in enumerate(chosen) if w >= 0)
        # a uniform draw passes each sentence once, in order; a covering one may come back to any left
        candidates = [c for c in candidates if c != chosen] if cover_words else candidates[candidates.index(chosen) + 1:]
    return set(held)


class InnerHeldOutRouting(SlotModularNetwork):
    """``SlotModularNetwork`` whose routes are chosen on held-out training sentences (module docstring).

    Args:
        route_fraction: the share of ``trainer.max_epochs`` (rounded up) before the routes are
            chosen; after it, each slot reads its kept route.
        held_out_fraction: the share of the training set's distinct sentences held out until then
            (with ``folds`` = 1).
        folds: 1, or the number of rounds of route epochs, each holding out one part of a
            partition of the sentences (they replace the ``held_out_fraction`` draw; ``restart``
            is required: every round and the final training start from the initial parameters).
        cover_words: draw the held-out sentences to say as many words of each slot as they can
            (``hold_out_sentences``), not uniformly.
        seed: seeds the held-out draw and the routes drawn for the cores (``None``:
            ``torch.initial_seed()`` at fit start, as the curriculum's).
        restart: after the choice, train again from the fit's initial parameters (above).
        validation_margin: ``None``, or the most nats per word frame by which a kept route may
            name the validation episodes' words less well than the slot's best route (above).
        refit_below: ``None``, or the training accuracy a slot's words need at the fit check
            (above; needs ``restart``).
        refit_after: the share of the epochs after the restart (rounded up) trained before the
            fit check.
        **slots: ``SlotModularNetwork``'s arguments, with ``gates: null`` (no learned gates).
    """

    def __init__(self, route_fraction: float, held_out_fraction: float, seed: int | None, restart: bool = False,
                 folds: int = 1, cover_words: bool = False, validation_margin: float | None = None,
                 refit_below: float | None = None, refit_after: float = 1 / 3, **slots: Any) -> None:
        super().__init__(**slots)
        if not 0 < route_fraction < 1 or not 0 < held_out_fraction < 1:
            raise ValueError(f"route_fraction={route_fraction}, held_out_fraction={held_out_fraction}: each must lie "
                             "strictly between 0 and 1 (some epochs and sentences for each side)")
        if folds < 1 or (folds > 1 and not restart):
            raise ValueError(f"folds={folds}, restart={restart}: folds is 1, or a number of rounds that each start from "
                             "the initial parameters, which needs restart=true so that the final training does too")
        if cover_words and folds > 1:
            raise ValueError(f"cover_words=true with folds={folds}: cover_words draws the held_out_fraction's "
                             "sentences, folds > 1 partitions them instead; give one or the other")
        if validation_margin is not None and not validation_margin >= 0:
            raise ValueError(f"validation_margin={validation_margin}: give null (no veto) or a number of nats per word "
                             "frame >= 0 (0 keeps only the routes that name the validation set best)")
        if refit_below is not None and (not 0 < refit_below <= 1 or not 0 < refit_after < 1 or not restart):
            raise ValueError(f"refit_below={refit_below}, refit_after={refit_after}, restart={restart}: the fit check "
                             "needs an accuracy in (0, 1], a share of the epochs after the restart strictly between "
                             "0 and 1, and restart=true (a slot that does not fit starts the training again)")
        if self.gates is not None:
            raise ValueError("InnerHeldOutRouting chooses its routes on held-out sentences: give it gates=null "
                             "(no hard-concrete gates to learn)")
        empty = [slot for slot, row in zip(SLOTS, self.fixed_gates.tolist()) if not math.isnan(row[0]) and not any(row)]
        if empty:
            raise ValueError(f"prior gives {empty} no modality: InnerHeldOutRouting's routes read at least one of "
                             f"{self.gated}")
        self.route_fraction, self.held_out_fraction, self.restart, self.folds = (route_fraction, held_out_fraction,
                                                                                restart, folds)
        self.cover_words, self.validation_margin = cover_words, validation_margin
        self.refit_below, self.refit_after = refit_below, refit_after
        #: With ``restart``: the parameters at the fit's start, kept (and checkpointed) until the restart.
        self._initial: dict[str, Tensor] | None = None
        #: Every non-empty set of the gated encoders as 0/1 gate rows ``[routes, gated]``, widest first.
        routes = sorted((r for r in itertools.product((0.0, 1.0), repeat=len(self.gated)) if any(r)), key=lambda r: -sum(r))
        self.register_buffer("routes", torch.tensor(routes), persistent=False)
        #: Each slot's route (an index into ``routes``; 0, every modality, until chosen). Saved in checkpoints.
        self.register_buffer("kept", torch.zeros(len(SLOTS), dtype=torch.long))
        self.register_buffer("slot_of_word", torch.tensor(SLOT_OF_WORD), persistent=False)
        #: The held-out sentences of each round (one set with ``folds`` = 1). Saved in checkpoints.
        self.held_out_sets: list[set[tuple[int, ...]]] = []
        self.route_epochs = self.round_epochs = 0
        self.draws = SeededDraws(seed)
        self._episode_gates: Tensor | None = None  # [B, slots, gated] while the cores learn
        #: Summed log-likelihood of each slot's words under each route ``[slots, routes]``, and their frames.
        self._scores = torch.zeros(len(SLOTS), len(routes), dtype=torch.float64)
        self._frames = torch.zeros(len(SLOTS), dtype=torch.float64)
        #: The same of the validation episodes (with ``validation_margin``).
        self._val_scores, self._val_frames = torch.zeros_like(self._scores), torch.zeros_like(self._frames)
        #: ``{slot: {route: held-out log-likelihood per word frame}}`` of the last choice.
        self.route_scores: dict[str, dict[str, float]] = {}
        #: ``{slot: {route: validation log-likelihood per word frame}}`` of the last choice (with ``validation_margin``).
        self.validation_scores: dict[str, dict[str, float]] = {}
        #: Routes a slot may no longer keep ``[slots, routes]``: vetoed by validation or by the fit check
        #: (saved with the checkpoint's other choice state, not in the state dict).
        self.register_buffer("vetoed", torch.zeros(len(SLOTS), len(routes), dtype=torch.bool), persistent=False)
        #: The fit check's words named and said per slot in its epoch's training episodes.
        self._fit_named, self._fit_said = torch.zeros_like(self._frames), torch.zeros_like(self._frames)
        #: ``{slot: training accuracy}`` at the fit check, and ``{slot: [old route, new route]}`` it changed.
        self.fit: dict[str, float] = {}
        self.refitted: dict[str, list[str]] = {}
        self.check_epoch = -1  # the fit check's epoch (-1: none)

    # ----------------------------------------------------------------- routes

    def kept_routes(self) -> Tensor:
        """The gates ``[slots, gated]`` each slot reads outside the cores' route draws."""
        return torch.where(self.fixed_gates.isnan(), self.routes[self.kept], self.fixed_gates)

    def gate_values(self) -> Tensor:
        return self.kept_routes() if self._episode_gates is None else self._episode_gates

    @property
    def choosing_routes(self) -> bool:
        return self.current_epoch < self.route_epochs

    @property
    def held_out(self) -> set[tuple[int, ...]]:
        """The sentences the current round holds out (its last round's after the route epochs)."""
        if not self.held_out_sets:
            return set()
        return self.held_out_sets[min(self.current_epoch // max(self.round_epochs, 1), len(self.held_out_sets) - 1)]

    def route_name(self, gates: Sequence[float]) -> str:
        """``vision+joints``, ``joints``, ...: the gated encoders a gate row opens."""
        return "+".join(n for n, g in zip(self.gated, gates) if g)

    def route_names(self) -> list[str]:
        return [self.route_name(route) for route in self.routes.tolist()]

    @torch.no_grad()
    def score_routes(self, episodes: Batch, scores: Tensor | None = None, frames: Tensor | None = None) -> None:
        """Add the episodes' word log-likelihood per slot and route (teacher-forced, every slot
        asked) to ``scores`` ``[slots, routes]`` and their word frames to ``frames`` ``[slots]``
        (the held-out sentences' by default)."""
        scores, frames = (self._scores, self._frames) if scores is None else (scores, frames)
        mask, words = episodes[MASK], episodes[WORD]
        slot_of = self.slot_of_word[words]
        for r, route in enumerate(self.routes):
            self._episode_gates = route.expand(mask.shape[0], len(SLOTS), -1)
            try:
                log_p = F.log_softmax(self(episodes, "teacher_forced"), dim=-1).gather(-1, words[..., None])[..., 0]
            finally:
                self._episode_gates = None
            for k in range(len(SLOTS)):
                said = mask & (slot_of == k)
                scores[k, r] += float(log_p[said].double().sum())
                if r == 0:
                    frames[k] += float(said.sum())

    def _summed(self, *counts: Tensor) -> tuple[Tensor, ...]:
        """``counts`` summed over the processes of a distributed fit (as they are outside one), on the CPU."""
        reduce = self.trainer.strategy.reduce if self._trainer is not None else (lambda t, reduce_op: t)
        return tuple(reduce(t.to(self.device), reduce_op="sum").cpu() for t in counts)

    def choose_routes(self) -> None:
        """Each slot keeps the route its words are most likely under on the held-out sentences (the
        widest on a tie), among the routes the validation veto leaves (``validation_margin``); a
        slot whose words no held-out episode said keeps every modality."""
        scores, frames, val_scores, val_frames = self._summed(self._scores, self._frames, self._val_scores,
                                                              self._val_frames)
        names = self.route_names()
        self.route_scores, self.validation_scores = {}, {}
        self.vetoed.zero_()
        for k, slot in enumerate(SLOTS):
            if frames[k] == 0:
                log.warning("no held-out episode said a %s word in the route epochs: it keeps reading %s", slot, names[0])
                continue
            mean = scores[k] / frames[k]
            self.route_scores[slot] = dict(zip(names, mean.tolist()))
            if self.validation_margin is not None:
                if val_frames[k] == 0:
                    raise RuntimeError(f"validation_margin={self.validation_margin} vetoes routes by the validation "
                                       f"episodes of the last route epoch, but none said a {slot} word: run "
                                       "validation in that epoch (trainer.check_val_every_n_epoch=1, "
                                       "limit_val_batches > 0)")
                val_mean = val_scores[k] / val_frames[k]
                self.validation_scores[slot] = dict(zip(names, val_mean.tolist()))
                allowed = val_mean >= val_mean.max() - self.validation_margin
                self.vetoed[k] |= ~allowed.to(self.vetoed.device)
                vetoed = [n for n, a in zip(names, allowed.tolist()) if not a]
                if vetoed:
                    log.info("%s: validation vetoes %s (validation log-likelihood per word frame: %s)", slot,
                             ", ".join(vetoed), ", ".join(f"{n} {v:.3f}" for n, v in zip(names, val_mean.tolist())))
            self.kept[k] = self._best_route(k)
            log.info("%s keeps %s (held-out log-likelihood per word frame: %s)", slot, names[int(self.kept[k])],
                     ", ".join(f"{n} {v:.3f}" for n, v in zip(names, mean.tolist())))
        for t in (self._scores, self._frames, self._val_scores, self._val_frames):
            t.zero_()

    def _best_route(self, k: int) -> int:
        """Slot ``k``'s route with the highest held-out score among those not vetoed (the widest on
        a tie: routes are widest first)."""
        mean = torch.tensor([self.route_scores[SLOTS[k]][n] for n in self.route_names()], dtype=torch.float64)
        return int(mean.masked_fill(self.vetoed[k].cpu(), -math.inf).argmax())

    def choices(self) -> dict[str, Any]:
        """Each slot's route, the held-out sentences, and each route's held-out (and, with the
        veto, validation) log-likelihood per word frame (the choice's evidence, from the fit that
        chose it)."""
        def said(sentences: set[tuple[int, ...]]) -> list[str]:
            return [" ".join(VOCABULARY[w] for w in s if w >= 0) for s in sorted(sentences)]

        folds = {"held_out_folds": [said(part) for part in self.held_out_sets]} if self.folds > 1 else {}
        return {"routes": {slot: self.route_name(gates) for slot, gates in zip(SLOTS, self.kept_routes().tolist())},
                "held_out": said(set().union(*self.held_out_sets)), **folds, "route_scores": self.route_scores,
                **({"validation_scores": self.validation_scores} if self.validation_margin is not None else {}),
                **({"fit": self.fit, "refitted": self.refitted} if self.refit_below is not None else {})}

    # ----------------------------------------------------------------- training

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
        self.round_epochs = math.ceil(self.route_fraction * max_epochs / self.folds)
        self.route_epochs = self.round_epochs * self.folds
        if not self.held_out_sets:  # a resumed run has them from its checkpoint
            train = datamodule.dataset("train").td
            sentences = [tuple(s) for s in sentences_of(train[WORD], train[MASK]).tolist()]
            held = hold_out_sentences(sentences, self.held_out_fraction, self.draws.generator, self.cover_words)
            self.held_out_sets = ([held] if held else []) if self.folds == 1 else partition_sentences(
                sentences, self.folds, self.draws.generator)
            if not self.held_out_sets:
                raise ValueError(f"the {len(set(sentences))} sentences of the training set cannot be held out "
                                 f"({'held_out_fraction=' + str(self.held_out_fraction) if self.folds == 1 else f'folds={self.folds}'}) "
                                 "with each of their words still heard in the others: InnerHeldOutRouting needs more "
                                 "combinations")
        log.info("routes chosen after epochs 0-%d (%d round(s) of %d) on %d held-out training sentences: %s",
                 self.route_epochs - 1, self.folds, self.round_epochs, sum(map(len, self.held_out_sets)),
                 "; ".join(self.choices()["held_out"]))
        if self.restart and self.route_epochs >= max_epochs:
            raise ValueError(f"trainer.max_epochs={max_epochs} with route_fraction={self.route_fraction} leaves no "
                             "epoch for the restarted training: raise max_epochs or lower route_fraction")
        if self.refit_below is not None:
            self.check_epoch = self.route_epochs + math.ceil(self.refit_after * (max_epochs - self.route_epochs)) - 1
            if self.check_epoch >= max_epochs - 1:
                raise ValueError(f"trainer.max_epochs={max_epochs} with refit_after={self.refit_after} leaves no epoch "
                                 "after the fit check: raise max_epochs or lower refit_after")
        if self.restart and self.trainer.ckpt_path is None:  # a fresh fit; a resumed one has them from its checkpoint
            self._initial = {name: p.detach().clone() for name, p in self.named_parameters()}

    def on_train_epoch_start(self) -> None:
        epoch = self.current_epoch
        if self._initial is None:
            return
        if 0 < epoch <= self.route_epochs and epoch % self.round_epochs == 0:
            last = epoch == self.route_epochs
            self.restart_training(f"the kept routes {self.choices()['routes']}" if last else
                                  f"round {epoch // self.round_epochs + 1} of {self.folds}",
                                  keep_initial=not last or self.refit_below is not None)
        elif self.refit_below is not None and epoch == self.check_epoch + 1:
            if self.refitted:
                self.restart_training(f"the routes after the fit check {self.choices()['routes']}", keep_initial=False)
            self._initial = None  # every slot fits, or the refit has begun: no later restart

    def restart_training(self, what: str, keep_initial: bool) -> None:
        """The fit's initial parameters again (the kept routes stay: they are buffers), and a new
        optimizer and schedule, before ``what`` (a round of route epochs, the first epoch through
        the kept routes, or the first after the fit check); the initial parameters are kept for a
        later restart only with ``keep_initial``."""
        with torch.no_grad():
            for name, parameter in self.named_parameters():
                parameter.copy_(self._initial[name])
        if not keep_initial:
            self._initial = None
        self.trainer.strategy.setup_optimizers(self.trainer)
        log.info("restarted at epoch %d: initial parameters, a new optimizer and schedule; %s", self.current_epoch, what)

    def training_step(self, batch: Batch, batch_idx: int) -> Tensor | None:
        if not self.choosing_routes:
            loss = super().training_step(batch, batch_idx)
            if self.current_epoch == self.check_epoch:
                self.count_fit(batch)
            return loss
        sentences = sentences_of(batch[WORD], batch[MASK]).tolist()
        held = torch.tensor([tuple(s) in self.held_out for s in sentences], device=self.device)
        if (self.current_epoch + 1) % self.round_epochs == 0 and bool(held.any()):  # a round's last epoch
            self.score_routes(_episodes(batch, held))
        if bool(held.all()):
            return None  # nothing to learn from here: Lightning skips the step
        drawn = torch.randint(len(self.routes), (int((~held).sum()), len(SLOTS)), generator=self.draws.generator)
        self._episode_gates = torch.where(self.fixed_gates.isnan(), self.routes[drawn.to(self.device)], self.fixed_gates)
        try:
            return super().training_step(_episodes(batch, ~held), batch_idx)
        finally:
            self._episode_gates = None

    def validation_step(self, batch: Batch, batch_idx: int) -> None:
        super().validation_step(batch, batch_idx)
        last_route_epoch = self.current_epoch == self.route_epochs - 1
        if self.validation_margin is not None and last_route_epoch and not self.trainer.sanity_checking:
            self.score_routes(batch, self._val_scores, self._val_frames)  # in eval mode: no random draw

    @torch.no_grad()
    def count_fit(self, batch: Batch) -> None:
        """Add the word frames each slot names in ``batch`` (free-running, every slot asked, in eval
        mode: nothing random drawn) and the word frames it says to the fit check's counts."""
        modes = {module: module.training for module in self.modules()}
        self.eval()
        try:
            named = self.predict_sentences(batch) == batch[WORD]
        finally:
            for module, training in modes.items():
                module.train(training)
        slot_of = self.slot_of_word[batch[WORD]]
        for k in range(len(SLOTS)):
            said = batch[MASK] & (slot_of == k)
            self._fit_named[k] += float((named & said).sum())
            self._fit_said[k] += float(said.sum())

    def check_fit(self) -> None:
        """Each slot whose words the check epoch's training episodes named less often than
        ``refit_below`` gives up its route for its next best (``refitted``; a slot with no route
        left keeps its own)."""
        named, said = self._summed(self._fit_named, self._fit_said)
        names = self.route_names()
        self.fit, self.refitted = {}, {}
        for k, slot in enumerate(SLOTS):
            if said[k] == 0 or slot not in self.route_scores:
                continue
            self.fit[slot] = float(named[k] / said[k])
            if self.fit[slot] >= self.refit_below or not math.isnan(float(self.fixed_gates[k, 0])):
                continue
            old = int(self.kept[k])
            self.vetoed[k, old] = True
            if bool(self.vetoed[k].all()):
                log.warning("%s names %.3f of its training words through %s, below %s, and has no route left: it "
                            "keeps it", slot, self.fit[slot], names[old], self.refit_below)
                continue
            self.kept[k] = self._best_route(k)
            self.refitted[slot] = [names[old], names[int(self.kept[k])]]
            log.info("%s names %.3f of its training words through %s, below %s: it reads %s from a new start", slot,
                     self.fit[slot], names[old], self.refit_below, names[int(self.kept[k])])
        self._fit_named.zero_()
        self._fit_said.zero_()

    def on_train_epoch_end(self) -> None:
        if self.current_epoch == self.route_epochs - 1:
            self.choose_routes()
        if self.current_epoch == self.check_epoch:
            self.check_fit()
        super().on_train_epoch_end()

    def on_save_checkpoint(self, checkpoint: dict[str, Any]) -> None:
        super().on_save_checkpoint(checkpoint)
        checkpoint["inner_held_out"] = {**self.draws.state_dict(),
                                        "held_out_sets": [sorted(part) for part in self.held_out_sets],
                                        "route_scores": self.route_scores, "initial": self._initial,
                                        "scores": self._scores.clone(), "frames": self._frames.clone(),
                                        "val_scores": self._val_scores.clone(), "val_frames": self._val_frames.clone(),
                                        "validation_scores": self.validation_scores,
                                        "fit_named": self._fit_named.clone(), "fit_said": self._fit_said.clone(),
                                        "fit": self.fit, "refitted": self.refitted, "vetoed": self.vetoed.clone()}

    def on_load_checkpoint(self, checkpoint: dict[str, Any]) -> None:
        super().on_load_checkpoint(checkpoint)
        if "inner_held_out" in checkpoint:
            state = checkpoint["inner_held_out"]
            self.draws.load_state_dict(state)
            self.held_out_sets = [{tuple(s) for s in part} for part in state["held_out_sets"]]
            self.route_scores, self._initial = state["route_scores"], state["initial"]
            self._scores, self._frames = state["scores"].clone(), state["frames"].clone()
            if "val_scores" in state:
                self._val_scores, self._val_frames = state["val_scores"].clone(), state["val_frames"].clone()
                self.validation_scores = state["validation_scores"]
            if "fit_named" in state:
                self._fit_named, self._fit_said = state["fit_named"].clone(), state["fit_said"].clone()
                self.fit, self.refitted = state["fit"], state["refitted"]
                self.vetoed.copy_(state["vetoed"])


def _episodes(batch: Batch, index: Tensor) -> Batch:
    """The episodes of ``batch`` at boolean ``index``."""
    return batch[index] if isinstance(batch, TensorDictBase) else {key: value[index] for key, value in batch.items()}

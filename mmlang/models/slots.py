"""A modular read-out: each word slot has its own core and learns which modalities it reads.

In C1-O4 the study's network names the action it saw with an object in training: one core
reads every modality for every word, so the action word can be bought from the object's
appearance. Here the sentence is factorized by construction:

    p(word at t) = p(slot speaking at t) * p(word | that slot)

A *timing* core, reading every modality, decides only which slot speaks (or n/a); it never
chooses a word. Each slot (action, colour, object) has a core of its own whose input is each
gated modality times its gate, plus the always-read inputs (the language input: the previous
word and the mask neurons, which every slot needs to know where the sentence is). The gates are
hard-concrete (L0) gates (Louizos et al., ICLR 2018): stochastic in training, exactly 0 or 1 for
most settings, with a penalty on the expected number of open gates, so a slot that can do
without a modality learns to close it; the network cannot compensate a small gate by larger
weights, as it could a scaled input.

A named prior (``prior: {action: [joints], ...}``) fixes a slot's gates instead of learning
them: hand-built knowledge, reported as such beside the learned models.

``gate_cost: width`` charges each open gate by its modality's width (features into the slot's
core, relative to the gated modalities' mean), a description-length prior: of two modalities
that explain a slot equally well on the training data, the narrower one is cheaper to keep. It
names no slot or modality; which gates stay open is still learned.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import torch
from torch import Tensor, nn
from torch.nn import functional as F

from mmlang.language import NA, SLOT_OF_WORD, SLOTS, VOCABULARY
from mmlang.models.cores import RecurrentCore
from mmlang.models.encoders import Encoder
from mmlang.models.learner import LanguageLearner

#: Word ids of each slot, in vocabulary order.
SLOT_WORDS: tuple[tuple[int, ...], ...] = tuple(tuple(w for w, s in enumerate(SLOT_OF_WORD) if s == k) for k in range(len(SLOTS)))


class HardConcreteGates(nn.Module):
    """``[slots, modalities]`` gates in [0, 1]: a stretched, clipped concrete distribution with
    log-odds ``log_alpha`` and temperature ``temperature``. Training samples them (so a gate
    near 0 really drops its input); evaluation uses their deterministic value. ``expected_open()``
    is the probability that each gate is non-zero, the L0 penalty's term."""

    STRETCH = (-0.1, 1.1)

    def __init__(self, slots: int, modalities: int, init_open: float, temperature: float) -> None:
        super().__init__()
        if not 0 < init_open < 1:
            raise ValueError(f"init_open={init_open} must be a probability strictly between 0 and 1")
        self.temperature = temperature
        self.log_alpha = nn.Parameter(torch.full((slots, modalities), math.log(init_open / (1 - init_open))))

    def forward(self) -> Tensor:
        low, high = self.STRETCH
        if self.training:
            u = torch.rand_like(self.log_alpha).clamp(1e-6, 1 - 1e-6)
            s = torch.sigmoid((u.log() - (-u).log1p() + self.log_alpha) / self.temperature)
        else:
            s = torch.sigmoid(self.log_alpha)
        return (s * (high - low) + low).clamp(0, 1)

    def expected_open(self) -> Tensor:
        low, high = self.STRETCH
        return torch.sigmoid(self.log_alpha - self.temperature * math.log(-low / high))


class SlotModularNetwork(LanguageLearner):
    """Timing core + one core per word slot over gated modalities (module docstring).

    Args:
        encoders: as ``LanguageLearner``.
        always_read: encoders every slot reads ungated (the language input).
        slot_core: builds each slot's core (and the timing core) from ``in_features=``.
        gates: ``{init_open, temperature}`` of the hard-concrete gates; ``None`` for a subclass
            that sets its gates otherwise (``gate_values``).
        penalty_weight: weight of the expected number of open gates in the training loss.
        gate_cost: ``gate`` (each open gate costs 1) or ``width`` (its encoder's output width
            over the mean width of the gated encoders; module docstring).
        prior: ``{slot: [encoder names]}`` fixes that slot's gates open for exactly these
            encoders (the others closed); an empty dict learns every slot's gates.
        **shared: the other ``LanguageLearner`` arguments.
    """

    def __init__(self, encoders: Mapping[str, Encoder] | Sequence[Encoder], always_read: Sequence[str],
                 slot_core: Callable[..., RecurrentCore], gates: Mapping[str, float] | None, penalty_weight: float,
                 prior: Mapping[str, Sequence[str]], gate_cost: str = "gate", **shared: Any) -> None:
        super().__init__(encoders, **shared)
        unknown = [n for n in always_read if n not in self.encoders]
        if unknown:
            raise ValueError(f"always_read names {unknown}, not encoders of this model ({', '.join(self.encoders)})")
        self.always_read = list(always_read)
        self.gated = [n for n in self.encoders if n not in self.always_read]
        if not self.gated:
            raise ValueError("SlotModularNetwork needs at least one gated encoder (one not in always_read)")
        self.gates = HardConcreteGates(len(SLOTS), len(self.gated), **gates) if gates is not None else None
        self.penalty_weight = penalty_weight
        widths = torch.tensor([float(self.encoders[n].out_features) for n in self.gated])
        costs = {"gate": torch.ones_like(widths), "width": widths / widths.mean()}
        if gate_cost not in costs:
            raise ValueError(f"gate_cost={gate_cost!r}: choose one of {', '.join(costs)}")
        self.register_buffer("gate_costs", costs[gate_cost].expand(len(SLOTS), -1).clone(), persistent=False)
        fixed = torch.full((len(SLOTS), len(self.gated)), float("nan"))  # nan: learned
        for slot, names in prior.items():
            if slot not in SLOTS or any(n not in self.gated for n in names):
                raise ValueError(f"prior {slot}: {list(names)}: slots are {SLOTS}, gated encoders {self.gated}")
            fixed[SLOTS.index(slot)] = torch.tensor([float(n in names) for n in self.gated])
        self.register_buffer("fixed_gates", fixed, persistent=False)
        width = sum(self.encoders[n].out_features for n in self.encoders)
        self.timing_core = slot_core(in_features=width)
        self.timing_head = nn.Linear(self.timing_core.out_features, 1 + len(SLOTS))
        self.slot_cores = nn.ModuleList(slot_core(in_features=width) for _ in SLOTS)
        self.slot_heads = nn.ModuleList(nn.Linear(c.out_features, len(words)) for c, words in zip(self.slot_cores, SLOT_WORDS))
        self.register_buffer("word_slot", torch.tensor([s + 1 for s in SLOT_OF_WORD]), persistent=False)  # 0: n/a
        self._last_gates: Tensor | None = None

    def gate_values(self) -> Tensor:
        """The gates ``[slots, gated encoders]`` as used now (sampled in training); a subclass
        may give each episode its own, ``[B, slots, gated encoders]``."""
        learned = self.gates()
        return torch.where(self.fixed_gates.isnan(), learned, self.fixed_gates)

    def readout(self, encoded: Mapping[str, Tensor], state: Any) -> tuple[Tensor, Any]:
        gates = self.gate_values()
        self._last_gates = gates.detach()
        everything = torch.cat([encoded[n] for n in self.encoders], dim=-1)
        timing_state, slot_states = (None, [None] * len(SLOTS)) if state is None else state
        timing, timing_state = self.timing_core(everything, timing_state)
        log_p = torch.empty(*everything.shape[:2], len(VOCABULARY), device=everything.device, dtype=everything.dtype)
        slot_log_p = F.log_softmax(self.timing_head(timing), dim=-1)  # [B, t, n/a + 3 slots]
        log_p[..., NA] = slot_log_p[..., 0]
        new_states = []
        for k, (core, head, words) in enumerate(zip(self.slot_cores, self.slot_heads, SLOT_WORDS)):
            inputs = [encoded[n] * _per_frame(gates[..., k, self.gated.index(n)]) if n in self.gated else encoded[n]
                      for n in self.encoders]
            y, slot_state = core(torch.cat(inputs, dim=-1), slot_states[k])
            new_states.append(slot_state)
            log_p[..., list(words)] = slot_log_p[..., k + 1 : k + 2] + F.log_softmax(head(y), dim=-1)
        return log_p, (timing_state, new_states)

    def penalty(self) -> Tensor | None:
        learned = self.fixed_gates.isnan()
        if self.gates is None or self.penalty_weight == 0 or not bool(learned.any()):
            return None
        return self.penalty_weight * (self.gates.expected_open() * self.gate_costs)[learned].sum()

    def state_modules(self) -> dict[str, nn.Module]:
        """The timing core and each slot's core (``timing``, ``action``, ``colour``, ``object``)."""
        return {"timing": self.timing_core, **dict(zip(SLOTS, self.slot_cores))}

    def readable_internals(self) -> dict[str, Tensor]:
        internals = super().readable_internals()
        if self._last_gates is not None:
            internals["gates"] = self._last_gates
        return internals

    def on_train_epoch_end(self) -> None:
        """Log each gate (evaluation value): which modalities each slot reads."""
        was_training = self.training
        self.eval()
        gates = self.gate_values()
        self.train(was_training)
        for k, slot in enumerate(SLOTS):
            for m, name in enumerate(self.gated):
                self.log(f"gates/{slot}/{name}", gates[k, m], sync_dist=True)  # equal on every process


def _per_frame(gate: Tensor) -> Tensor:
    """A gate (one value, or one per episode ``[B]``) shaped to scale ``[B, t, features]``."""
    return gate if gate.dim() == 0 else gate.view(-1, 1, 1)

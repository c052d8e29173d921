"""Recording a trained network's state frame by frame, free-running, and the phases of an episode.

The state is what the modules of ``LanguageLearner.state_modules()`` output (the fusion
network's core: the LSTM's hidden state; a slot network's timing and slot cores; an
encoder-decoder's frame encoder), caught by forward hooks, so the recorded pass is the
evaluation's own: free-running calls the core once per frame and the pieces are joined along
time. Per-frame attention weights (``readable_internals()`` entries named by an encoder, e.g. a
``SpatialAttentionEncoder``'s ``[B, T, heads, cells]``) are caught the same way after each call
of their encoder; the other internals (a slot network's gates, one value per pass) are kept as
they are after the pass.

The phases of an episode follow the teacher's word timing (``batch[WORD]``): ``motion`` is every
frame before the first word; ``before_<slot>`` is the single frame just before that slot's word
starts (the state from which the network has to say it); ``at_<slot>`` is every frame of that
slot's word. The interaction's words label every frame; no model ever reads them.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any, Iterator

import torch
from torch import Tensor, nn

from mmlang.keys import INTERACTION, MASK, WORD
from mmlang.language import NA, SLOT_OF_WORD, SLOTS
from mmlang.models import LanguageLearner

#: Phase names in episode order.
PHASES: tuple[str, ...] = ("motion", *(f"{when}_{slot}" for slot in SLOTS for when in ("before", "at")))


@dataclass(frozen=True)
class Recording:
    """One set's free-running pass, flattened to its episodes' valid frames (``N`` rows).

    ``offset`` is a frame's position relative to its episode's first word (-1: the last motion
    frame), which aligns episodes of different lengths on the sentence."""

    states: dict[str, Tensor]  # state module name -> [N, features]
    attention: dict[str, Tensor]  # encoder name -> [N, heads, cells]
    constants: dict[str, Tensor]  # internals with one value per pass (gates), after the last batch
    episode: Tensor  # [N] episode index within the set
    frame: Tensor  # [N] frame index within the episode
    offset: Tensor  # [N] frame index minus the episode's first word frame
    phase: dict[str, Tensor] = field(repr=False)  # phase name -> [N] bool
    word: Tensor = field(repr=False)  # [N] the teacher's word at the frame
    predicted: Tensor = field(repr=False)  # [N] the network's word at the frame (free-running)
    interaction: Tensor = field(repr=False)  # [episodes, 3] word ids: action, colour, object

    @property
    def labels(self) -> Tensor:
        """``[N, 3]``: each frame's episode's interaction (action, colour, object word ids)."""
        return self.interaction[self.episode]


def phase_masks(words: Tensor, mask: Tensor) -> dict[str, Tensor]:
    """``{phase: [B, T] bool}`` for a batch's teacher words ``[B, T]`` and valid-frame mask (module
    docstring). An episode without a slot's word has no frame in that slot's phases."""
    slot = torch.tensor(SLOT_OF_WORD, device=words.device)[words.clamp(min=0)]  # -1: n/a
    frames = torch.arange(words.shape[1], device=words.device).expand_as(words)
    spoken = (words != NA) & mask
    phases = {"motion": mask & (frames < first_word_frame(words, mask)[:, None])}
    for k, name in enumerate(SLOTS):
        at = spoken & (slot == k)
        start = torch.where(at, frames, words.shape[1]).min(dim=1, keepdim=True).values
        phases[f"before_{name}"] = mask & (frames == start - 1) & at.any(dim=1, keepdim=True)
        phases[f"at_{name}"] = at
    return phases


def first_word_frame(words: Tensor, mask: Tensor) -> Tensor:
    """``[B]`` each episode's first frame with a word (its length when it has none)."""
    frames = torch.arange(words.shape[1], device=words.device).expand_as(words)
    return torch.where((words != NA) & mask, frames, words.shape[1]).min(dim=1).values


class _Hooks:
    """Forward hooks that gather the state modules' outputs and the encoders' per-frame
    attention of every call, joined along time at the end of each batch."""

    def __init__(self, model: LanguageLearner) -> None:
        self.model = model
        self.pieces: dict[str, list[Tensor]] = {}
        self.attention: dict[str, list[Tensor]] = {}

    def _state(self, name: str) -> Any:
        def hook(module: nn.Module, inputs: Any, output: Any) -> None:
            self.pieces.setdefault(name, []).append((output[0] if isinstance(output, tuple) else output).detach())
        return hook

    def _attention(self, name: str) -> Any:
        def hook(module: nn.Module, inputs: Any, output: Any) -> None:
            internals = self.model.readable_internals()
            if name in internals:
                self.attention.setdefault(name, []).append(internals[name])
        return hook

    @contextmanager
    def attached(self) -> Iterator[None]:
        modules = self.model.state_modules()
        if not modules:
            raise ValueError(f"{type(self.model).__name__}.state_modules() names no module: it exposes no "
                             "per-frame state to record (LanguageLearner.state_modules)")
        handles = [m.register_forward_hook(self._state(n)) for n, m in modules.items()]
        handles += [e.register_forward_hook(self._attention(n)) for n, e in self.model.encoders.items()]
        try:
            yield
        finally:
            for handle in handles:
                handle.remove()

    def take(self) -> tuple[dict[str, Tensor], dict[str, Tensor]]:
        """This batch's ``[B, T, ...]`` states and attention; empties the buffers."""
        states = {n: torch.cat(p, dim=1) for n, p in self.pieces.items()}
        attention = {n: torch.cat(p, dim=1) for n, p in self.attention.items()}
        self.pieces, self.attention = {}, {}
        return states, attention


@torch.no_grad()
def record(model: LanguageLearner, batches: Iterable[Mapping[str, Tensor]]) -> Recording:
    """The model's free-running state at every valid frame of ``batches`` (the model is put in
    eval mode, as evaluation runs it)."""
    model.eval()
    hooks = _Hooks(model)
    rows: dict[str, list[Tensor]] = {}
    interactions, constants, episodes = [], {}, 0
    with hooks.attached():
        for batch in batches:
            batch = {k: v.to(model.device) for k, v in batch.items()}
            mask, words = batch[MASK], batch[WORD]
            predicted = model(batch, "free_running").argmax(dim=-1)
            states, attention = hooks.take()
            frames = torch.arange(mask.shape[1], device=mask.device).expand_as(mask)
            episode = torch.arange(mask.shape[0], device=mask.device)[:, None].expand_as(mask) + episodes
            per_frame = {"episode": episode, "frame": frames,
                         "offset": frames - first_word_frame(words, mask)[:, None], "word": words,
                         "predicted": predicted,
                         **{f"phase/{p}": m for p, m in phase_masks(words, mask).items()},
                         **{f"state/{n}": s for n, s in states.items()},
                         **{f"attention/{n}": a for n, a in attention.items()}}
            for key, value in per_frame.items():
                rows.setdefault(key, []).append(value[mask].cpu())
            interactions.append(batch[INTERACTION].cpu())
            internals = model.readable_internals()
            constants = {n: v.cpu() for n, v in internals.items() if n not in attention}
            episodes += mask.shape[0]
    if not interactions:
        raise ValueError("record() was given no batches")
    joined = {k: torch.cat(v) for k, v in rows.items()}
    return Recording(states={k.removeprefix("state/"): v.float() for k, v in joined.items() if k.startswith("state/")},
                     attention={k.removeprefix("attention/"): v.float() for k, v in joined.items()
                                if k.startswith("attention/")},
                     constants=constants, episode=joined["episode"], frame=joined["frame"], offset=joined["offset"],
                     phase={p: joined[f"phase/{p}"] for p in PHASES}, word=joined["word"],
                     predicted=joined["predicted"], interaction=torch.cat(interactions))

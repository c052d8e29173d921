"""Whole-episode modality dropout: in training, an episode's vision or joint stream is now and
then zeroed for all its frames, so that each route must name the sentence on its own.

Aimed at composition (C1-O4): on the trained combinations vision predicts the action as well as
the joints do, so a network that always has both may never learn the joints' route, which is
the one that transfers to unseen combinations. Dropping one stream at a time keeps the other's
route from being starved. It acts on encoder outputs (the streams the fusion reads), never on
evaluation, and knows nothing of which word a stream should serve.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import torch
from torch import Tensor

from mmlang.seeding import SeededDraws


class ModalityDropout(SeededDraws):
    """Per episode, drops at most one of the named encoders' outputs: encoder ``m`` with
    probability ``probs[m]``, none with ``1 - sum(probs)`` (two streams are never dropped at
    once, which would leave an episode with nothing to describe), drawn by the generator of
    ``SeededDraws``."""

    def __init__(self, probs: Mapping[str, float], seed: int | None) -> None:
        bad = {name: p for name, p in probs.items() if not 0 <= float(p) < 1}
        if not probs or bad or sum(map(float, probs.values())) > 1 + 1e-9:
            raise ValueError(f"modality_dropout.probs={dict(probs)}: give each dropped encoder a probability in "
                             "[0, 1), at most 1 in sum (at most one stream is dropped per episode)")
        super().__init__(seed)
        self.names = tuple(probs)
        self.probs = torch.tensor([1 - sum(map(float, probs.values())), *map(float, probs.values())])

    def check(self, encoders: Sequence[str], feedback: Sequence[str]) -> None:
        """Refuse names that are not the model's encoders, or that carry the fed-back words."""
        unknown = [n for n in self.names if n not in encoders or n in feedback]
        if unknown:
            raise ValueError(f"modality_dropout names {unknown}: choose among the model's perception encoders "
                             f"({', '.join(n for n in encoders if n not in feedback)}); the language stream carries "
                             "the words and mask neurons and is not dropped")

    def draw(self, batch_size: int, device: torch.device | str | None = None) -> dict[str, Tensor]:
        """``{encoder: keep [batch_size] bool}``: False where that episode's stream is dropped."""
        dropped = torch.multinomial(self.probs, batch_size, replacement=True, generator=self.generator)
        return {name: (dropped != k + 1).to(device) for k, name in enumerate(self.names)}

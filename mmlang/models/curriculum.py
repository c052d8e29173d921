"""The study's curriculum: per sentence, a random subset of word slots is asked for.

Each of the three mask neurons stands for one word slot. Masks are held as bool tensors
``[..., 3]`` in ``mmlang.language.SLOTS`` order (action, colour, object), the order words are
spoken and the index ``SLOT_OF_WORD`` gives; the language encoder feeds them to the network in
the study's neuron order ``MASK_NEURON_SLOTS`` (object, colour, action).
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
from torch import Tensor

from mmlang.language import NA, SLOT_OF_WORD, SLOTS
from mmlang.seeding import SeededDraws

MASK_NEURON_SLOTS: tuple[str, ...] = ("object", "colour", "action")
#: For each mask neuron, the index of its slot in ``SLOTS``.
MASK_NEURON_INDEX: tuple[int, ...] = tuple(SLOTS.index(slot) for slot in MASK_NEURON_SLOTS)


def all_slots(batch_size: int, device: torch.device | str | None = None) -> Tensor:
    """The evaluation mask: every slot active, ``[batch_size, 3]``."""
    return torch.ones(batch_size, len(SLOTS), dtype=torch.bool, device=device)


def mask_words(words: Tensor, slot_mask: Tensor) -> Tensor:
    """Replace the words of inactive slots by n/a, on every frame.

    ``words`` ``[B, T]`` word ids, ``slot_mask`` ``[B, 3]`` (``SLOTS`` order). n/a stays n/a.
    """
    slot_of = torch.tensor(SLOT_OF_WORD, device=words.device)[words]  # -1 for n/a
    active = slot_mask.gather(1, slot_of.clamp(min=0))
    return torch.where((slot_of < 0) | active, words, NA)


class SlotCurriculum(SeededDraws):
    """Draws one mask configuration per sentence: how many slots are active, then which.

    The number of active slots k is drawn with ``active_probs`` (for k = 1, 2, 3; the study's
    15/45/40 % are in ``conf/model/fusion.yaml``, their one source); the k slots
    are uniform among the subsets of that size, drawn by the generator of ``SeededDraws``.
    """

    def __init__(self, active_probs: Sequence[float], seed: int | None) -> None:
        probs = torch.tensor([float(p) for p in active_probs])
        if probs.shape != (len(SLOTS),) or (probs < 0).any() or abs(float(probs.sum()) - 1) > 1e-6:
            raise ValueError(f"active_probs must be {len(SLOTS)} probabilities summing to 1, got {list(active_probs)}")
        super().__init__(seed)
        self.active_probs = probs

    def draw(self, batch_size: int, device: torch.device | str | None = None) -> Tensor:
        """A mask ``[batch_size, 3]`` (``SLOTS`` order) for a batch of sentences."""
        n_active = torch.multinomial(self.active_probs, batch_size, replacement=True, generator=self.generator) + 1
        # A uniform random permutation per row; the slots holding its k smallest values are active.
        permutation = torch.rand(batch_size, len(SLOTS), generator=self.generator).argsort(dim=1)
        return (permutation < n_active.unsqueeze(1)).to(device)

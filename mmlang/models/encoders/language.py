"""The language input: the word heard at the previous frame plus the curriculum's mask neurons."""

from __future__ import annotations

import torch
from torch import Tensor
from torch.nn import functional as F

from mmlang.keys import SLOT_MASK, WORD_INPUT
from mmlang.language import VOCABULARY
from mmlang.models.curriculum import MASK_NEURON_INDEX
from mmlang.models.encoders.base import Encoder

#: The word input that stands for none: an all-zero one-hot (``mmlang.keys.WORD_INPUT``).
NO_WORD = -1


class LanguageEncoder(Encoder):
    """One-hot of the fed-back word (21) followed by the 3 mask neurons: 24 values per frame.

    The mask neurons come in the study's neuron order (object, colour, action), see
    ``mmlang.models.curriculum.MASK_NEURON_SLOTS``.
    """

    def __init__(self) -> None:
        super().__init__(in_keys=(WORD_INPUT, SLOT_MASK), out_features=len(VOCABULARY) + len(MASK_NEURON_INDEX))

    def forward(self, word_input: Tensor, slot_mask: Tensor) -> Tensor:
        one_hot = F.one_hot(word_input.clamp(min=0), len(VOCABULARY)) * (word_input != NO_WORD).unsqueeze(-1)
        neurons = slot_mask[..., list(MASK_NEURON_INDEX)]
        return torch.cat([one_hot.float(), neurons.float()], dim=-1)

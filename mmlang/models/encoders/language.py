"""The language input: the word heard at the previous frame plus the curriculum's mask neurons."""

from __future__ import annotations

import torch
from torch import Tensor
from torch.nn import functional as F

from mmlang.language import VOCABULARY
from mmlang.models.curriculum import MASK_NEURON_INDEX
from mmlang.models.encoders.base import Encoder

#: Batch keys the fusion network writes for this encoder (they are not in the data set):
#: the word id fed back at each frame ([B, T] int64; ``NO_WORD`` gives an all-zero one-hot),
#: and which slots are active ([B, T, 3] bool, in ``mmlang.language.SLOTS`` order).
WORD_INPUT_KEY = "word_input"
SLOT_MASK_KEY = "slot_mask"
NO_WORD = -1


class LanguageEncoder(Encoder):
    """One-hot of the fed-back word (21) followed by the 3 mask neurons: 24 values per frame.

    The mask neurons come in the study's neuron order (object, colour, action), see
    ``mmlang.models.curriculum.MASK_NEURON_SLOTS``.
    """

    def __init__(self) -> None:
        super().__init__(in_keys=(WORD_INPUT_KEY, SLOT_MASK_KEY), out_features=len(VOCABULARY) + len(MASK_NEURON_INDEX))

    def forward(self, word_input: Tensor, slot_mask: Tensor) -> Tensor:
        one_hot = F.one_hot(word_input.clamp(min=0), len(VOCABULARY)) * (word_input != NO_WORD).unsqueeze(-1)
        neurons = slot_mask[..., list(MASK_NEURON_INDEX)]
        return torch.cat([one_hot.float(), neurons.float()], dim=-1)

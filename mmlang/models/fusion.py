"""The study's network (``FusionNetwork``): encoders -> concatenation -> recurrent core ->
words, on the machinery every architecture shares (``mmlang.models.learner``)."""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any

import torch
from torch import Tensor, nn

from mmlang.language import VOCABULARY
from mmlang.models.cores import RecurrentCore
from mmlang.models.encoders import Encoder
from mmlang.models.learner import LanguageLearner


class FusionNetwork(LanguageLearner):
    """The study's network: every encoder's output concatenated, one recurrent core (the
    study's LSTM, or any of ``conf/model/core/``), a linear head to the 21 words.

    Args:
        core: builds the core from ``in_features=`` (a ``RecurrentCore`` subclass or a partial);
            its input size is the sum of the encoders' ``out_features``, in their order.
        **shared: the ``LanguageLearner`` arguments.
    """

    def __init__(self, encoders: Mapping[str, Encoder] | Sequence[Encoder], core: Callable[..., RecurrentCore],
                 **shared: Any) -> None:
        super().__init__(encoders, **shared)
        self.in_features = sum(e.out_features for e in self.encoders.values())
        self.core = core(in_features=self.in_features)
        self.head = nn.Linear(self.core.out_features, len(VOCABULARY))

    def readout(self, encoded: Mapping[str, Tensor], state: Any) -> tuple[Tensor, Any]:
        y, state = self.core(torch.cat(list(encoded.values()), dim=-1), state)
        return self.head(y), state

    def state_modules(self) -> dict[str, nn.Module]:
        """The core: its output (an LSTM's hidden state) is all the head reads."""
        return {"core": self.core}

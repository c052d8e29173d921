"""Recurrent cores of the fusion network, and the contract a custom core keeps.

A core maps the concatenated encoder outputs ``[B, T, in_features]`` to ``[B, T, out_features]``
causally, carrying a state. Free-running evaluation feeds the network's own previous word back,
so it calls the core one frame at a time: ``core(x[:, t:t+1], state)`` for t = 0, 1, ... must
give the same outputs as ``core(x)`` on the whole sequence. The state is opaque to the caller
(``None`` starts a sequence): an LSTM's (h, c), a Transformer's cache of past inputs, ...

To plug in another core, subclass ``RecurrentCore`` in any module and point the config's
``model.core._target_`` at it; the fusion network passes ``in_features=`` at construction
(the config node is ``_partial_: true``).
"""

from __future__ import annotations

from typing import Any

from torch import Tensor, nn


class RecurrentCore(nn.Module):
    """Base class: declares ``in_features`` and ``out_features``; subclasses implement ``forward``."""

    def __init__(self, in_features: int, out_features: int) -> None:
        super().__init__()
        self.in_features = in_features
        self.out_features = out_features

    def forward(self, x: Tensor, state: Any = None) -> tuple[Tensor, Any]:
        """``x`` ``[B, T, in_features]`` and the state after the previous frames (``None`` at the
        start) -> outputs ``[B, T, out_features]`` and the state after the last frame."""
        raise NotImplementedError


class LSTMCore(RecurrentCore):
    """The study's core: LSTM layers of ``hidden_size`` units (one layer of 256 in the study),
    ``dropout`` between layers."""

    def __init__(self, in_features: int, hidden_size: int, num_layers: int, dropout: float) -> None:
        super().__init__(in_features, hidden_size)
        self.lstm = nn.LSTM(in_features, hidden_size, num_layers=num_layers, dropout=dropout, batch_first=True)

    def forward(self, x: Tensor, state: tuple[Tensor, Tensor] | None = None) -> tuple[Tensor, tuple[Tensor, Tensor]]:
        return self.lstm(x, state)

"""A researcher's own core, outside mmlang: a GRU in place of the study's LSTM.

    PYTHONPATH=experiments/plugins python train.py model.core._target_=gru_core.GRUCore
"""

from torch import Tensor, nn

from mmlang.models import RecurrentCore


class GRUCore(RecurrentCore):
    """One GRU layer; its state is the hidden tensor, so frame-by-frame calls chain."""

    def __init__(self, in_features: int, hidden_size: int = 256, num_layers: int = 1) -> None:
        super().__init__(in_features, hidden_size)
        self.gru = nn.GRU(in_features, hidden_size, num_layers=num_layers, batch_first=True)

    def forward(self, x: Tensor, state: Tensor | None = None) -> tuple[Tensor, Tensor]:
        return self.gru(x, state)

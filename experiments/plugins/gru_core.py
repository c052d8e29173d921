"""A researcher's own core, outside mmlang: a GRU in place of the study's LSTM.

    PYTHONPATH=experiments/plugins python train.py model.core._target_=gru_core.GRUCore
"""

from torch import Tensor, nn

from mmlang.models import RecurrentCore


class GRUCore(RecurrentCore):
    """GRU layers; the state is the hidden tensor, so frame-by-frame calls chain. Takes the same
    settings as the LSTM core (``model.core`` in conf/model/fusion_lstm.yaml)."""

    def __init__(self, in_features: int, hidden_size: int, num_layers: int, dropout: float) -> None:
        super().__init__(in_features, hidden_size)
        self.gru = nn.GRU(in_features, hidden_size, num_layers=num_layers, dropout=dropout, batch_first=True)

    def forward(self, x: Tensor, state: Tensor | None = None) -> tuple[Tensor, Tensor]:
        return self.gru(x, state)

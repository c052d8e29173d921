"""A researcher's own core, outside mmlang: no memory at all, a baseline for what recurrence adds.

    PYTHONPATH=experiments/plugins python train.py model.core._target_=feedforward_core.FeedForwardCore
"""

from torch import Tensor, nn

from mmlang.models import RecurrentCore


class FeedForwardCore(RecurrentCore):
    """The same MLP on every frame: the output at t sees frame t's input only (and, free-running,
    the word fed back), so there is no state to carry. Takes the LSTM core's settings
    (conf/model/core/lstm.yaml): ``num_layers`` layers of ``hidden_size``, ``dropout`` after each."""

    def __init__(self, in_features: int, hidden_size: int, num_layers: int, dropout: float) -> None:
        super().__init__(in_features, hidden_size)
        sizes = [in_features] + [hidden_size] * num_layers
        self.mlp = nn.Sequential(*(m for a, b in zip(sizes, sizes[1:]) for m in (nn.Linear(a, b), nn.ReLU(), nn.Dropout(dropout))))

    def forward(self, x: Tensor, state: None = None) -> tuple[Tensor, None]:
        return self.mlp(x), None

"""A researcher's own vision encoder, outside mmlang: image gradients into a small CNN.

    PYTHONPATH=experiments/plugins python train.py \
        hydra.searchpath=[file://experiments/plugins/conf] model/encoders/vision=edge

(its config, ``experiments/plugins/conf/model/encoders/vision/edge.yaml``, replaces the conv
encoder's whole entry, so none of the conv encoder's arguments are left over)
"""

import torch
from torch import Tensor, nn

from mmlang.models.encoders import Encoder


class EdgeEncoder(Encoder):
    """Reads ``pixels`` [B, T, H, W, 3] uint8, gives 32 values per frame."""

    def __init__(self, out_features: int = 32, dropout: float = 0.5) -> None:
        super().__init__(in_keys=("pixels",), out_features=out_features)
        self.net = nn.Sequential(
            nn.Conv2d(6, 16, 5, stride=2), nn.ReLU(), nn.Conv2d(16, 32, 3, stride=2), nn.ReLU(),
            nn.AdaptiveAvgPool2d((3, 4)), nn.Flatten(), nn.Linear(32 * 12, out_features), nn.Dropout(dropout))

    def forward(self, pixels: Tensor) -> Tensor:
        b, t = pixels.shape[:2]
        x = pixels.flatten(0, 1).permute(0, 3, 1, 2).float() / 255
        edges = torch.cat([x.diff(dim=2, prepend=x[:, :, :1]), x.diff(dim=3, prepend=x[:, :, :, :1])], dim=1)
        return self.net(edges).reshape(b, t, -1)

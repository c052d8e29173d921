"""Frozen pretrained vision: an ImageNet backbone (``backbones.py``) computes per-frame features
once per data set, a small head learns on them.

The study's vision was a frozen ImageNet VGG-16. Frozen features are the same every epoch, so
they are computed once per data set (``mmlang.data.features``, run by the DataModule's
``prepare_data``) and training touches only the head, the recurrent core and the word layer.
``FrozenFeaturesEncoder`` is what every encoder of such features shares (``FrozenVisionEncoder``
here, the study's Linear head; ``SpatialAttentionEncoder`` in ``attention.py``).
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
from torch import Tensor, nn

from mmlang.keys import PIXELS
from mmlang.models.encoders.backbones import FrozenBackbone
from mmlang.models.encoders.base import Encoder


class FrozenFeaturesEncoder(Encoder):
    """An encoder of a frozen ``backbone``'s features, read from the batch before ``extra_keys``.

    ``cached=True`` (the configs' choice) reads the precomputed ``features_key`` of each data set,
    which the DataModule computes once with ``cached_features()``; ``cached=False`` runs the
    backbone on ``pixels`` every step (on a GPU, or to check the cache).
    """

    def __init__(self, backbone: FrozenBackbone, out_features: int, cached: bool, features_key: str,
                 extra_keys: Sequence[str] = (), pixels_key: str = PIXELS) -> None:
        super().__init__(in_keys=(features_key if cached else pixels_key, *extra_keys), out_features=out_features)
        self.backbone, self.cached, self.features_key = backbone, cached, features_key

    def cached_features(self) -> dict[str, FrozenBackbone]:
        return {self.features_key: self.backbone} if self.cached else {}

    def features(self, x: Tensor, dtype: torch.dtype) -> Tensor:
        """The backbone's features ``[..., feature_size]`` as ``dtype`` (caches hold float16):
        ``x`` itself when cached, else the backbone run on the pixels ``x``."""
        return (x if self.cached else self.backbone(x)).to(dtype)


class FrozenVisionEncoder(FrozenFeaturesEncoder):
    """Frozen ``backbone`` features -> Linear to ``out_features`` -> dropout (the study's head)."""

    def __init__(self, backbone: FrozenBackbone, out_features: int, dropout: float, cached: bool, features_key: str,
                 pixels_key: str = PIXELS) -> None:
        super().__init__(backbone, out_features, cached, features_key, pixels_key=pixels_key)
        self.head = nn.Sequential(nn.Linear(backbone.feature_size, out_features), nn.Dropout(dropout))

    def forward(self, x: Tensor) -> Tensor:
        return self.head(self.features(x, self.head[0].weight.dtype))

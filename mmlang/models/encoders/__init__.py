"""Encoders of the fusion network's modalities, all keeping the ``Encoder`` contract."""

from mmlang.models.encoders.attention import SpatialAttentionEncoder
from mmlang.models.encoders.backbones import (
    EfficientNetLite0Features,
    FrozenBackbone,
    ResNet18Features,
    Segment,
    VGG16Features,
)
from mmlang.models.encoders.base import Encoder
from mmlang.models.encoders.frozen import FrozenFeaturesEncoder, FrozenVisionEncoder
from mmlang.models.encoders.images import WeightsUnavailableError
from mmlang.models.encoders.joints import JointEncoder
from mmlang.models.encoders.language import NO_WORD, LanguageEncoder
from mmlang.models.encoders.vision import ConvEncoder

__all__ = [
    "NO_WORD",
    "ConvEncoder",
    "EfficientNetLite0Features",
    "Encoder",
    "FrozenBackbone",
    "FrozenFeaturesEncoder",
    "FrozenVisionEncoder",
    "JointEncoder",
    "LanguageEncoder",
    "ResNet18Features",
    "Segment",
    "SpatialAttentionEncoder",
    "VGG16Features",
    "WeightsUnavailableError",
]

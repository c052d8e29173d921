"""Encoders of the fusion network's modalities, all keeping the ``Encoder`` contract."""

from mmlang.models.encoders.base import Encoder
from mmlang.models.encoders.frozen import (
    EfficientNetLite0Features,
    FrozenBackbone,
    FrozenVisionEncoder,
    ResNet18Features,
    VGG16Features,
)
from mmlang.models.encoders.joints import JointEncoder
from mmlang.models.encoders.language import NO_WORD, LanguageEncoder
from mmlang.models.encoders.vision import ConvEncoder, WeightsUnavailableError

__all__ = [
    "NO_WORD",
    "ConvEncoder",
    "EfficientNetLite0Features",
    "Encoder",
    "FrozenBackbone",
    "FrozenVisionEncoder",
    "JointEncoder",
    "LanguageEncoder",
    "ResNet18Features",
    "VGG16Features",
    "WeightsUnavailableError",
]

"""Encoders of the fusion network's modalities, all keeping the ``Encoder`` contract."""

from mmlang.models.encoders.base import Encoder
from mmlang.models.encoders.frozen import (
    EfficientNetLite0Features,
    FrozenBackbone,
    FrozenVisionEncoder,
    ResNet18Features,
    VGG16Features,
)
from mmlang.models.encoders.joints import JOINT_RANGES_DEG, JointEncoder
from mmlang.models.encoders.language import NO_WORD, SLOT_MASK_KEY, WORD_INPUT_KEY, LanguageEncoder
from mmlang.models.encoders.vision import ConvEncoder, WeightsUnavailableError

__all__ = [
    "JOINT_RANGES_DEG",
    "NO_WORD",
    "SLOT_MASK_KEY",
    "WORD_INPUT_KEY",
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

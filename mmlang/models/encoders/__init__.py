"""Encoders of the fusion network's modalities, all keeping the ``Encoder`` contract."""

from mmlang.models.encoders.base import Encoder
from mmlang.models.encoders.joints import JOINT_RANGES_DEG, JointEncoder
from mmlang.models.encoders.language import NO_WORD, SLOT_MASK_KEY, WORD_INPUT_KEY, LanguageEncoder
from mmlang.models.encoders.vision import (
    ConvEncoder,
    VGG16Backbone,
    VGG16Encoder,
    WeightsUnavailableError,
    cache_complete,
    cache_vgg16_features,
    load_vgg16_features_state,
)

__all__ = [
    "JOINT_RANGES_DEG",
    "NO_WORD",
    "SLOT_MASK_KEY",
    "WORD_INPUT_KEY",
    "ConvEncoder",
    "Encoder",
    "JointEncoder",
    "LanguageEncoder",
    "VGG16Backbone",
    "VGG16Encoder",
    "WeightsUnavailableError",
    "cache_complete",
    "cache_vgg16_features",
    "load_vgg16_features_state",
]

"""The networks: modality encoders, recurrent cores, the slot curriculum, and the architectures
(LightningModules: the study's ``FusionNetwork``, ``SlotModularNetwork``, ...)."""

from mmlang.models.cores import GRUCore, LSTMCore, RecurrentCore, TransformerCore
from mmlang.models.curriculum import MASK_NEURON_SLOTS, SlotCurriculum, all_slots, mask_words
from mmlang.models.encoder_decoder import EncoderDecoderNetwork
from mmlang.models.fusion import FusionNetwork
from mmlang.models.inner_held_out import InnerHeldOutRouting
from mmlang.models.learner import MODES, LanguageLearner, parameter_counts
from mmlang.models.modality_dropout import ModalityDropout
from mmlang.models.slots import SlotModularNetwork

__all__ = [
    "MASK_NEURON_SLOTS",
    "MODES",
    "EncoderDecoderNetwork",
    "FusionNetwork",
    "GRUCore",
    "InnerHeldOutRouting",
    "LSTMCore",
    "LanguageLearner",
    "ModalityDropout",
    "RecurrentCore",
    "SlotModularNetwork",
    "SlotCurriculum",
    "TransformerCore",
    "all_slots",
    "mask_words",
    "parameter_counts",
]

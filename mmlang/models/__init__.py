"""The fusion network: modality encoders, recurrent cores, the slot curriculum, the LightningModule."""

from mmlang.models.cores import LSTMCore, RecurrentCore
from mmlang.models.curriculum import MASK_NEURON_SLOTS, SlotCurriculum, all_slots, mask_words
from mmlang.models.fusion import MODES, FusionLSTM

__all__ = [
    "MASK_NEURON_SLOTS",
    "MODES",
    "FusionLSTM",
    "LSTMCore",
    "RecurrentCore",
    "SlotCurriculum",
    "all_slots",
    "mask_words",
]

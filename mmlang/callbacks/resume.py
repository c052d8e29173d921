"""What a checkpoint must carry besides the weights so that a resumed run ends with the same
numbers as one that was never interrupted: the random number generators' states.

Lightning restores weights, optimizer, scheduler, loop counters and callback states, but not
the generators that shuffle the training episodes (``RandomSampler`` draws from torch's global
generator when an epoch's loader is iterated) and drive dropout. This callback stores them
whenever a checkpoint is written (after an epoch's validation) and puts them back as soon as the
checkpoint is loaded. Nothing draws from them between those points and the next epoch's first
batch, in the uninterrupted run or in the resumed one (Lightning isolates the sanity check's
random state), so both shuffle and drop out alike from there on.
"""

from __future__ import annotations

import random
from typing import Any

import lightning as L
import numpy as np
import torch


class RandomStateResume(L.Callback):
    """Saves torch's, numpy's and Python's random states in every checkpoint and restores them
    when one is loaded. Added by ``mmlang.training.build``."""

    def state_dict(self) -> dict[str, Any]:
        """Tensors, ints and tuples only: Lightning loads checkpoints with ``weights_only=True``."""
        kind, keys, position, has_gauss, gauss = np.random.get_state()
        return {"torch": torch.get_rng_state(), "python": random.getstate(),
                "numpy": {"keys": torch.from_numpy(keys.astype(np.int64)), "position": int(position),
                          "has_gauss": int(has_gauss), "gauss": float(gauss)}}

    def load_state_dict(self, state_dict: dict[str, Any]) -> None:
        torch.set_rng_state(state_dict["torch"])
        random.setstate(state_dict["python"])
        saved = state_dict["numpy"]
        np.random.set_state(("MT19937", saved["keys"].numpy().astype(np.uint32), saved["position"],
                             saved["has_gauss"], saved["gauss"]))


class ConfigInCheckpoint(L.Callback):
    """Stores the run's resolved model config in every checkpoint, so a checkpoint loaded with
    another model config is refused with the overrides that fix it, not torch's size mismatch.
    Added by ``mmlang.training.build``."""

    KEY = "mmlang_model_config"

    def __init__(self, model_config: dict[str, Any]) -> None:
        self.model_config = model_config

    def on_save_checkpoint(self, trainer: L.Trainer, pl_module: L.LightningModule, checkpoint: dict[str, Any]) -> None:
        checkpoint[self.KEY] = self.model_config

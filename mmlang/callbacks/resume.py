"""What a checkpoint must carry besides the weights so that a resumed run ends with the same
numbers as one that was never interrupted: the random number generators' states, and the
learning-rate schedule as it stands once its epoch is over.

Lightning restores weights, optimizer, scheduler, loop counters and callback states, but not
the generators that shuffle the training episodes (``RandomSampler`` draws from torch's global
generator when an epoch's loader is iterated) and drive dropout. This callback stores them
whenever a checkpoint is written (after an epoch's validation) and puts them back as soon as the
checkpoint is loaded. Nothing draws from them between those points and the next epoch's first
batch, in the uninterrupted run or in the resumed one (Lightning isolates the sanity check's
random state), so both shuffle and drop out alike from there on.
"""

from __future__ import annotations

import copy
import io
import random
from types import SimpleNamespace
from typing import Any

import lightning as L
import numpy as np
import torch
from lightning.pytorch.plugins.io import TorchCheckpointIO
from lightning.pytorch.trainer.states import TrainerFn

from mmlang.files import write_atomic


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


class EpochEndSchedule(L.Callback):
    """Writes every ``ReduceLROnPlateau`` into a checkpoint as it stands after its step for the
    checkpoint's epoch. Lightning saves checkpoints in the epoch's validation and steps plateau
    schedulers only after that, at the very end of the epoch; a resumed run does not take that
    step again, so it would trail an uninterrupted one by one step of its schedule (its learning
    rate cut an epoch late, or never). The step is taken here on a copy, with the monitored value
    the real step will read, and the copy's state (and its learning rates in the optimizer's
    state) goes into the checkpoint; the running scheduler is left alone. Added by
    ``mmlang.training.build``."""

    def on_save_checkpoint(self, trainer: L.Trainer, pl_module: L.LightningModule, checkpoint: dict[str, Any]) -> None:
        if "lr_schedulers" not in checkpoint or not self._step_pending(trainer):  # weights-only, or no step due
            return
        for index, config in enumerate(trainer.lr_scheduler_configs):
            value = trainer.callback_metrics.get(config.monitor) if config.monitor else None
            if (not config.reduce_on_plateau or config.interval != "epoch" or value is None
                    or (trainer.current_epoch + 1) % config.frequency != 0):
                continue
            stepped, groups = _stepped_copy(config.scheduler, float(value))
            checkpoint["lr_schedulers"][index] = stepped.state_dict()
            saved_groups = checkpoint["optimizer_states"][trainer.optimizers.index(config.scheduler.optimizer)]["param_groups"]
            for saved, group in zip(saved_groups, groups):
                saved["lr"] = group["lr"]

    @staticmethod
    def _step_pending(trainer: L.Trainer) -> bool:
        """Whether this save falls between the end of an epoch's last batch and the plateau step
        that Lightning takes when it completes the epoch (its fit loop's ``on_advance_end``)."""
        loop = trainer.fit_loop
        progress = loop.epoch_progress.current
        return (trainer.state.fn == TrainerFn.FITTING and not loop.restarting and loop.epoch_loop.batch_progress.is_last_batch
                and progress.started > progress.completed)


def _stepped_copy(scheduler: Any, value: float) -> tuple[Any, list[dict[str, Any]]]:
    """A copy of ``scheduler`` stepped on ``value``, and the copy's parameter groups (their
    learning rates after the step); ``scheduler`` and its optimizer are not touched."""
    groups = [{k: v for k, v in group.items() if k != "params"} for group in scheduler.optimizer.param_groups]
    stepped = copy.copy(scheduler)
    stepped.__dict__ = copy.deepcopy({k: v for k, v in scheduler.__dict__.items() if k != "optimizer"})
    stepped.optimizer = SimpleNamespace(param_groups=groups)
    stepped.step(value)
    return stepped, groups


class ConfigInCheckpoint(L.Callback):
    """Stores the run's resolved model config in every checkpoint, so a checkpoint loaded with
    another model config is refused with the overrides that fix it, not torch's size mismatch.
    Added by ``mmlang.training.build``."""

    KEY = "mmlang_model_config"

    def __init__(self, model_config: dict[str, Any]) -> None:
        self.model_config = model_config

    def on_save_checkpoint(self, trainer: L.Trainer, pl_module: L.LightningModule, checkpoint: dict[str, Any]) -> None:
        checkpoint[self.KEY] = self.model_config


class AtomicCheckpointIO(TorchCheckpointIO):
    """Checkpoints written as every other file a run keeps (``mmlang.files.write_atomic``): into
    a temporary file in the checkpoint's own folder, then renamed over the old one. Lightning's
    own writes through a temporary file in ``$TMPDIR`` and moves it, which on another filesystem
    is a copy that a full disk tears. Passed to the trainer by ``mmlang.training.build``."""

    def save_checkpoint(self, checkpoint: dict[str, Any], path: Any, storage_options: Any | None = None) -> None:
        if storage_options is not None:
            raise TypeError(f"{type(self).__name__} writes local files and takes no storage_options, got {storage_options!r}")
        buffer = io.BytesIO()  # serialized first: a failed write is then an OSError, not torch's zip-writer error
        torch.save(checkpoint, buffer)
        write_atomic(path, buffer.getvalue())

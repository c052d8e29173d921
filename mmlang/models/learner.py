"""What every network shares, as a LightningModule (``LanguageLearner``: encoders, curriculum,
language modes, evaluation). Each architecture subclasses it in its own module of
``mmlang/models/`` (the study's ``FusionNetwork`` in ``fusion.py``) and says only how the
encoded frame becomes words (``readout``).

Language modes (how the word input is fed, named in every metric key):

- ``teacher_forced``: the (masked) target word of frame t-1; training always uses it.
- ``free_running``: the network's own previous prediction (argmax at t-1), so the answer is
  never given; the evaluation default. Runs the core frame by frame.
- ``no_language``: an all-zero word one-hot (mask neurons still given).

The word input at t = 0 is n/a (all zero in ``no_language``). Evaluation (validation and
test) activates all three slots. Metric keys are ``<set>/<mode>/<metric>``, e.g.
``val/free_running/sentence_acc`` or ``test_generalization_v1/free_running/slot_acc/colour``.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping, Sequence
from functools import partial
from typing import Any

import lightning as L
import torch
from tensordict import TensorDictBase
from torch import Tensor, nn
from torch.nn import functional as F
from torch.optim import Optimizer

from mmlang.keys import INTERACTION, MASK, SLOT_MASK, TARGET_KEYS, WORD, WORD_INPUT
from mmlang.language import NA
from mmlang.metrics import LanguageMetrics, decode_sentences, frame_accuracy
from mmlang.models.curriculum import SlotCurriculum, all_slots, mask_words
from mmlang.models.encoders import NO_WORD, Encoder
from mmlang.models.modality_dropout import ModalityDropout

MODES: tuple[str, ...] = ("free_running", "teacher_forced", "no_language")

Batch = TensorDictBase | Mapping[str, Tensor]


class LanguageLearner(L.LightningModule):
    """What every architecture shares: modality encoders, the study's slot curriculum in
    training, cross-entropy over valid frames, the three language modes, evaluation and metrics.

    A subclass decides how the encoded frames become word logits: ``readout(encoded, state)``
    maps ``{encoder name: [B, t, features]}`` and the state after the previous frames to logits
    ``[B, t, 21]`` and the new state, causally, so that free-running can call it frame by frame
    (the contract of ``mmlang.models.cores``). It may add a training penalty (``penalty()``) and
    expose what it chose to read (``readable_internals()``: attention weights, gates) and its
    per-frame state (``state_modules()``, for ``mmlang.analysis``).

    Every hyperparameter comes from the model's YAML in ``conf/model/`` (no defaults here: the
    YAML is their one source, and results.json records it whole).

    Args:
        encoders: ``Encoder`` modules by name (a list is named "0", "1", ...). ``None`` entries
            are dropped, so a config removes a modality with ``encoders: {joints: null}``.
        curriculum: the training mask draws (the study's: 15/45/40 % for 1/2/3 slots).
        modality_dropout: which encoders' outputs training drops for whole episodes, and how
            often (``None``: none, the study's training).
        optimizer: builds the optimizer from the trainable parameters.
        scheduler: builds the LR scheduler from the optimizer (``None``: none); it is stepped
            each epoch on ``monitor``.
        val_modes / test_modes: language modes evaluated on validation / test sets.
        test_set_names: the test dataloaders' names, in order; ``None`` reads
            ``trainer.datamodule.test_set_names``.
    """

    def __init__(
        self,
        encoders: Mapping[str, Encoder] | Sequence[Encoder],
        curriculum: SlotCurriculum,
        modality_dropout: ModalityDropout | None,
        optimizer: Callable[[Iterable[nn.Parameter]], Optimizer],
        scheduler: Callable[[Optimizer], Any] | None,
        monitor: str,
        val_modes: Sequence[str],
        test_modes: Sequence[str],
        test_set_names: Sequence[str] | None,
    ) -> None:
        super().__init__()
        # Plain values only (components and partials are rebuilt from the config, and Lightning
        # loads checkpoints with weights_only=True); every subclass's __init__ args would be collected.
        self.save_hyperparameters({"monitor": monitor, "val_modes": list(val_modes), "test_modes": list(test_modes),
                                   "test_set_names": None if test_set_names is None else list(test_set_names)})
        named = dict(encoders) if isinstance(encoders, Mapping) else {str(i): e for i, e in enumerate(encoders)}
        named = {name: e for name, e in named.items() if e is not None}  # ``joints: null`` removes one
        if not named:
            raise ValueError(f"{type(self).__name__} needs at least one encoder")
        self.encoders = nn.ModuleDict(named)
        self.curriculum = curriculum
        self.modality_dropout = modality_dropout
        #: The current training batch's ``{encoder: keep [B]}`` (empty outside a training step).
        self._kept: dict[str, Tensor] = {}
        self.optimizer_factory, self.scheduler_factory, self.monitor = optimizer, scheduler, monitor
        self.val_modes, self.test_modes = _check_modes(val_modes), _check_modes(test_modes)
        if monitor not in self.epoch_metrics():
            raise ValueError(f"monitor={monitor!r} is not a metric this model logs each epoch (model.monitor); "
                             f"choose one of {', '.join(self.epoch_metrics())}")
        self.test_set_names = list(test_set_names) if test_set_names is not None else None
        #: Encoders fed with the network's own words: stepped frame by frame when free-running.
        self.feedback_encoders = [n for n, e in named.items() if WORD_INPUT in e.in_keys]
        if modality_dropout is not None:
            modality_dropout.check(list(named), self.feedback_encoders)
        #: Computed metrics of the last evaluation of each set: ``results[set][mode][metric]``
        #: (scalars, ``interaction_acc/...`` and the ``confusion`` matrix). Filled at the end of
        #: each validation/test epoch, so callbacks read it in ``on_validation_end``/``on_test_end``.
        self.results: dict[str, dict[str, dict[str, Tensor]]] = {}
        self._metrics: dict[tuple[str, str], LanguageMetrics] = {}
        #: The test dataloaders' names, in order, resolved once per test run (``on_test_start``):
        #: the model's ``test_set_names`` if given, else the DataModule's.
        self.test_loader_names: list[str] = []

    def epoch_metrics(self) -> list[str]:
        """Names of the metrics logged once per epoch: what ``monitor`` (the LR scheduler's and
        the best checkpoint's) may name."""
        train = [f"train/teacher_forced/{name}_epoch" for name in ("loss", "frame_acc")]
        return [*train, *(f"val/{mode}/{name}" for mode in self.val_modes for name in ("loss", *LanguageMetrics.SCALARS))]

    @property
    def batch_keys(self) -> list[str]:
        """The data set keys a batch must carry for this model (a loader may load only these)."""
        provided = {WORD_INPUT, SLOT_MASK}
        keys = [k for e in self.encoders.values() for k in e.in_keys if k not in provided]
        return list(dict.fromkeys([*keys, *TARGET_KEYS]))

    def cached_features(self) -> dict[str, Any]:
        """Every encoder's per-data-set features, by batch key, for the DataModule to cache
        (``StudyDataModule(features=...)``); e.g. a frozen backbone's."""
        return {key: extractor for e in self.encoders.values() for key, extractor in e.cached_features().items()}

    # ----------------------------------------------------------------- forward passes

    def forward(self, batch: Batch, mode: str = "teacher_forced", slot_mask: Tensor | None = None) -> Tensor:
        """Word logits ``[B, T, 21]`` in language ``mode``; ``slot_mask`` ``[B, 3]`` (``SLOTS``
        order) defaults to all slots active. Only ``teacher_forced`` reads ``batch[WORD]``."""
        batch_size, frames = batch[MASK].shape
        if slot_mask is None:
            slot_mask = all_slots(batch_size, self.device)
        if mode == "free_running" and self.feedback_encoders:
            return self._free_running(batch, slot_mask)
        if mode == "teacher_forced":
            heard = mask_words(batch[WORD], slot_mask)
            word_input = torch.cat([torch.full_like(heard[:, :1], NA), heard[:, :-1]], dim=1)
        elif mode in MODES:  # no_language, or free_running with nothing to feed back
            word_input = torch.full((batch_size, frames), NO_WORD, dtype=torch.long, device=self.device)
        else:
            raise ValueError(f"unknown language mode {mode!r}; valid: {', '.join(MODES)}")
        extra = {WORD_INPUT: word_input, SLOT_MASK: slot_mask.unsqueeze(1).expand(-1, frames, -1)}
        return self.readout({name: self._encode(name, batch, extra) for name in self.encoders}, None)[0]

    def _free_running(self, batch: Batch, slot_mask: Tensor) -> Tensor:
        """Frame by frame, feeding back the previous frame's predicted word (n/a at t = 0)."""
        batch_size, frames = batch[MASK].shape
        static = {n: self._encode(n, batch, {}) for n in self.encoders if n not in self.feedback_encoders}
        word = torch.full((batch_size, 1), NA, dtype=torch.long, device=self.device)
        state, steps = None, []
        for t in range(frames):
            extra = {WORD_INPUT: word, SLOT_MASK: slot_mask.unsqueeze(1)}
            encoded = {n: static[n][:, t : t + 1] if n in static else self._encode(n, batch, extra, slice(t, t + 1))
                       for n in self.encoders}
            logits, state = self.readout(encoded, state)
            steps.append(logits)
            word = logits.argmax(dim=-1)
        return torch.cat(steps, dim=1)

    def readout(self, encoded: Mapping[str, Tensor], state: Any) -> tuple[Tensor, Any]:
        """Encoded frames ``{encoder: [B, t, features]}`` and the state after the frames before
        them (``None`` at the start) -> word logits ``[B, t, 21]`` and the state after them."""
        raise NotImplementedError

    def penalty(self) -> Tensor | None:
        """A term added to the training loss (a regularizer of the architecture's own), or None."""
        return None

    def choices(self) -> dict[str, Any]:
        """What the network chose in training that a reader of results.json should see (plain
        values; e.g. the route each word slot kept); empty when it makes no such choice."""
        return {}

    def state_modules(self) -> dict[str, nn.Module]:
        """The modules whose output is the network's state frame by frame, by name: each
        returns ``[B, t, features]`` (or a tuple starting with it) for the ``t`` frames it is
        called on, once per frame when free-running. ``mmlang.analysis`` records them with
        forward hooks, so reading the state changes no computation; empty when the model has none."""
        return {}

    def readable_internals(self) -> dict[str, Tensor]:
        """What the last forward pass chose to read, for analysis (attention weights over the
        image, gates): tensors by name, ``[B, T, ...]``; empty when the model has none."""
        return {name: e.last_attention for name, e in self.encoders.items() if getattr(e, "last_attention", None) is not None}

    def _encode(self, name: str, batch: Batch, extra: Mapping[str, Tensor], frames: slice = slice(None)) -> Tensor:
        """Run one encoder on its inputs: module-made ``extra`` keys, else batch entries at
        ``frames``; zeroed for the episodes whose stream this training step drops."""
        encoder = self.encoders[name]
        out = encoder(*[extra[k] if k in extra else batch[k][:, frames] for k in encoder.in_keys])
        if name in self._kept:
            out = out * self._kept[name].view(-1, *(1,) * (out.dim() - 1)).to(out.dtype)
        return out

    @torch.no_grad()
    def predict_sentences(self, batch: Batch, mode: str = "free_running", slot_mask: Tensor | None = None) -> Tensor:
        """Predicted word id per frame ``[B, T]`` (decode with ``mmlang.metrics.decode_sentences``
        and ``batch[MASK]``). Call it in eval mode, as the evaluation hooks are."""
        return self(batch, mode, slot_mask).argmax(dim=-1)

    # ----------------------------------------------------------------- Lightning hooks

    def training_step(self, batch: Batch, batch_idx: int) -> Tensor:
        mask = batch[MASK]
        slot_mask = self.curriculum.draw(mask.shape[0], self.device)
        target = mask_words(batch[WORD], slot_mask)
        if self.modality_dropout is not None:
            self._kept = self.modality_dropout.draw(mask.shape[0], self.device)
        try:
            logits = self(batch, "teacher_forced", slot_mask)
        finally:
            self._kept = {}
        loss = F.cross_entropy(logits[mask], target[mask])
        # Under DDP each process logs its own batches' values: averaged over the processes.
        log = partial(self.log, on_step=True, on_epoch=True, batch_size=mask.shape[0], sync_dist=True)
        log("train/teacher_forced/loss", loss, prog_bar=True)
        penalty = self.penalty()
        if penalty is not None:
            log("train/penalty", penalty)
            loss = loss + penalty
        log("train/teacher_forced/frame_acc", frame_accuracy(logits.argmax(dim=-1), target, mask))
        return loss

    def validation_step(self, batch: Batch, batch_idx: int) -> None:
        self._evaluate(batch, "val", self.val_modes)

    def on_validation_epoch_end(self) -> None:
        self._finish_evaluation(log_interactions=False)

    def on_test_start(self) -> None:
        names = self.test_set_names
        if names is None and self.trainer.datamodule is not None:
            names = getattr(self.trainer.datamodule, "test_set_names", None)
        n_loaders = len(self.trainer.num_test_batches)
        if names is None and n_loaders == 1:
            names = ["test"]
        if names is None or len(names) != n_loaders:
            raise ValueError(
                f"{n_loaders} test dataloaders need as many names: set DataModule.test_set_names "
                f"or FusionNetwork(test_set_names=...) (got {names})"
            )
        self.test_loader_names = list(names)

    def test_step(self, batch: Batch, batch_idx: int, dataloader_idx: int = 0) -> None:
        self._evaluate(batch, self.test_loader_names[dataloader_idx], self.test_modes)

    def on_test_epoch_end(self) -> None:
        self._finish_evaluation(log_interactions=True)

    def predict_step(self, batch: Batch, batch_idx: int, dataloader_idx: int = 0) -> dict[str, Tensor]:
        """Free-running predictions: frame-wise ``pred``, decoded ``words`` (PAD-filled), ``lengths``."""
        pred = self.predict_sentences(batch)
        words, lengths = decode_sentences(pred, batch[MASK])
        return {"pred": pred, "words": words, "lengths": lengths}

    def configure_optimizers(self) -> Any:
        optimizer = self.optimizer_factory([p for p in self.parameters() if p.requires_grad])
        if self.scheduler_factory is None:
            return optimizer
        scheduler = {"scheduler": self.scheduler_factory(optimizer), "monitor": self.monitor, "interval": "epoch"}
        return {"optimizer": optimizer, "lr_scheduler": scheduler}

    def on_save_checkpoint(self, checkpoint: dict[str, Any]) -> None:
        checkpoint["curriculum"] = self.curriculum.state_dict()
        if self.modality_dropout is not None:
            checkpoint["modality_dropout"] = self.modality_dropout.state_dict()

    def on_load_checkpoint(self, checkpoint: dict[str, Any]) -> None:
        if "curriculum" in checkpoint:
            self.curriculum.load_state_dict(checkpoint["curriculum"])
        if self.modality_dropout is not None and "modality_dropout" in checkpoint:
            self.modality_dropout.load_state_dict(checkpoint["modality_dropout"])

    # ----------------------------------------------------------------- evaluation

    def _evaluate(self, batch: Batch, set_name: str, modes: Sequence[str]) -> None:
        """All slots active, so the target is the teacher's word itself."""
        mask, target = batch[MASK], batch[WORD]
        interaction = batch[INTERACTION] if INTERACTION in batch.keys() else None
        for mode in modes:
            logits = self(batch, mode)
            loss = F.cross_entropy(logits[mask], target[mask])
            self.log(f"{set_name}/{mode}/loss", loss, batch_size=mask.shape[0], add_dataloader_idx=False, sync_dist=True)
            key = (set_name, mode)
            if key not in self._metrics:
                self._metrics[key] = LanguageMetrics().to(self.device)
            self._metrics[key].update(logits.argmax(dim=-1), target, mask, interaction)

    def _finish_evaluation(self, log_interactions: bool) -> None:
        """Compute (synced) metrics, log their scalars, keep everything in ``results``."""
        for (set_name, mode), metric in self._metrics.items():
            values = {k: v.cpu() for k, v in metric.compute().items()}
            self.results.setdefault(set_name, {})[mode] = values
            for name, value in values.items():
                if value.ndim == 0 and (log_interactions or not name.startswith("interaction_acc/")):
                    # The metric has already summed its counts over every process (torchmetrics'
                    # sync in compute), so the value is the same everywhere; sync_dist says so
                    # to Lightning (the mean of equal values) and keeps each process's monitor.
                    self.log(f"{set_name}/{mode}/{name}", value.float(), add_dataloader_idx=False,
                             prog_bar=name == "sentence_acc", sync_dist=True)
        self._metrics.clear()


def parameter_counts(module: nn.Module) -> dict[str, int]:
    """``{"trainable", "total"}`` parameter counts (a frozen backbone is in total only)."""
    return {"trainable": sum(p.numel() for p in module.parameters() if p.requires_grad),
            "total": sum(p.numel() for p in module.parameters())}


def _check_modes(modes: Sequence[str]) -> tuple[str, ...]:
    unknown = [m for m in modes if m not in MODES]
    if unknown:
        raise ValueError(f"unknown language modes {unknown}; valid: {', '.join(MODES)}")
    return tuple(str(m) for m in modes)

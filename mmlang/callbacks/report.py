"""The study's report: after the final evaluation, every metric of every set in results.json,
a printed table, confusion matrices and example sentences as pictures (and in wandb)."""

from __future__ import annotations

import math
import os
import time
from pathlib import Path
from typing import Any

import lightning as L
import torch
from lightning.pytorch.loggers import WandbLogger
from lightning.pytorch.trainer.states import TrainerFn

from mmlang.files import write_json_atomic
from mmlang.keys import MASK, WORD
from mmlang.language import VOCABULARY
from mmlang.memory import OwnedMemoryPeak, cpu_seconds, peak_resident_bytes
from mmlang.metrics import decode_sentences, sentence_text
from mmlang.models import parameter_counts
from mmlang.provenance import Commits, git_state, provenance
from mmlang.records import RESULTS_FILE
from mmlang.visualize import accuracy_bars, confusion_matrix_figure, stamp_figure

TABLE_METRICS = ("sentence_acc", "frame_acc", "word_frame_acc")


class StudyReport(L.Callback):
    """Writes the run's results when ``trainer.test`` ends: every metric of every set and mode,
    example sentences, and what the run was, so one results.json says what was run on what.

    ``run_config`` (the run's resolved config) is given when the callback is built
    (``mmlang.training.build``); everything else comes from the trainer: the datasets and the
    data phases' times from its DataModule, the training and evaluation times, the epochs
    trained and the checkpoint a training resumed from, measured here by the trainer's hooks.
    """

    def __init__(self, output_dir: str | Path, examples_per_set: int = 8, run_config: dict[str, Any] | None = None) -> None:
        self.output_dir = Path(output_dir)
        self.examples_per_set = examples_per_set
        self.run_config = run_config
        self.metrics: dict[str, dict[str, dict[str, Any]]] = {}
        self.seconds: dict[str, float] = {}
        self.resumed_from: dict[str, Any] | None = None
        self.evaluated_checkpoint: str | None = None
        self.code = git_state()  # the commit the run started from: the checkout may move on while it runs
        self.memory = OwnedMemoryPeak()  # from here: data preparation, training and evaluation
        self._clock = (time.perf_counter(), cpu_seconds())
        self._fitted = False
        self._started = 0.0

    def on_fit_start(self, trainer: L.Trainer, pl_module: L.LightningModule) -> None:
        self._fitted, self._started = True, time.perf_counter()

    def on_fit_end(self, trainer: L.Trainer, pl_module: L.LightningModule) -> None:
        self.seconds["training"] = time.perf_counter() - self._started

    def on_load_checkpoint(self, trainer: L.Trainer, pl_module: L.LightningModule, checkpoint: dict[str, Any]) -> None:
        """Called when ``trainer.fit`` continues from a checkpoint (after its state is read), and
        when a test loads one: only the first is a resume."""
        if trainer.state.fn != TrainerFn.FITTING:
            return
        self.resumed_from = {"checkpoint": str(trainer.ckpt_path), "epoch": int(checkpoint.get("epoch", 0)),
                             "global_step": int(checkpoint.get("global_step", 0))}

    def on_test_start(self, trainer: L.Trainer, pl_module: L.LightningModule) -> None:
        self._started = time.perf_counter()
        if not self._fitted and trainer.ckpt_path is not None:
            self.evaluated_checkpoint = str(trainer.ckpt_path)

    def on_test_end(self, trainer: L.Trainer, pl_module: L.LightningModule) -> None:
        self.seconds["evaluation"] = time.perf_counter() - self._started
        self.metrics = {s: {m: {k: _plain(v) for k, v in vals.items() if k != "confusion"} for m, vals in modes.items()}
                        for s, modes in pl_module.results.items()}
        if not trainer.is_global_zero:  # metrics are synced; under DDP one process writes them
            return
        self.output_dir.mkdir(parents=True, exist_ok=True)
        examples = self._examples(trainer, pl_module)
        payload = {"metrics": self.metrics, "examples": examples, **self._context(trainer, pl_module)}
        write_json_atomic(self.output_dir / RESULTS_FILE, payload, default=str)
        stamp = Commits.of([payload]).stamp()
        images = {f"confusion/{s}/{m}": stamp_figure(confusion_matrix_figure(
                      self.output_dir / "figures" / f"confusion_{s}_{m}.png", vals["confusion"], VOCABULARY,
                      f"{s} ({m}): frame-wise confusion, row-normalised"), stamp)
                  for s, modes in pl_module.results.items() for m, vals in modes.items()}
        images["sentence_accuracy"] = stamp_figure(self._summary_png(), stamp)
        print(self.table())
        for logger in trainer.loggers:
            if isinstance(logger, WandbLogger):
                import wandb

                logger.experiment.log({k: wandb.Image(str(p)) for k, p in images.items()})
                logger.log_table("examples", columns=list(examples[0]), data=[list(e.values()) for e in examples])

    def _context(self, trainer: L.Trainer, pl_module: L.LightningModule) -> dict[str, Any]:
        """What the run was: config, datasets, the frozen features it read (each extractor's
        fingerprint: weights, read-out, kernels, the cache's format), provenance, per-phase times, size, resume, and
        memory: the peak it owned (``peak_memory_gib``) and the peak resident size, mapped
        dataset pages included (``peak_resident_gib``; ``mmlang.memory``); and what the model
        chose in training, where it says (``choices``: ``LanguageLearner.choices``)."""
        datamodule = trainer.datamodule
        owned = self.memory.stop()
        specs = getattr(datamodule, "specs", {})
        data_seconds = getattr(datamodule, "seconds", {})
        return {
            "config": self.run_config,
            "datasets": {split: str(path) for split, path in datamodule.split_paths().items()} if specs else {},
            "features": {key: extractor.fingerprint for key, extractor in getattr(datamodule, "features", {}).items()},
            "provenance": provenance((spec.renderer for spec in specs.values()), self.code),
            "seconds": {"data": data_seconds.get("generation"), "features": data_seconds.get("features"), **self.seconds},
            "resumed_from": self.resumed_from,
            "evaluated_checkpoint": self.evaluated_checkpoint,
            "parameters": parameter_counts(pl_module),
            "epochs_trained": trainer.current_epoch if self._fitted else None,
            "peak_memory_gib": None if owned is None else owned / 2**30,
            "peak_resident_gib": peak_resident_bytes() / 2**30,
            "cpu": self._cpu_use(),
            **({"choices": choices} if (choices := getattr(pl_module, "choices", dict)()) else {}),
        }

    def _cpu_use(self) -> dict[str, Any]:
        """The CPU time this run and its finished child processes (generation workers) used since
        it started, its wall time, and the machine's load averages at the end: a run that used far
        less than cores x wall shared the machine, and its timings say so."""
        wall, cpu = time.perf_counter() - self._clock[0], cpu_seconds() - self._clock[1]
        return {"seconds": cpu, "wall_seconds": wall, "cores": os.cpu_count(),
                "load_average": dict(zip(("1 min", "5 min", "15 min"), os.getloadavg()))}

    def table(self) -> str:
        """Plain-text table: one row per set and language mode."""
        lines = [f"{'set':<26}{'mode':<16}" + "".join(f"{m:>16}" for m in TABLE_METRICS)]
        for s, modes in self.metrics.items():
            for m, vals in modes.items():
                lines.append(f"{s:<26}{m:<16}" + "".join(f"{_pct(vals.get(k)):>16}" for k in TABLE_METRICS))
        return "\n".join(lines)

    def _examples(self, trainer: L.Trainer, pl_module: L.LightningModule) -> list[dict[str, Any]]:
        """True vs free-running predicted sentences for the first episodes of each set."""
        rows = []
        names = pl_module.test_loader_names
        was_training = pl_module.training
        pl_module.eval()
        for name, loader in zip(names, trainer.test_dataloaders):
            batch = next(iter(loader)).to(pl_module.device)
            batch = batch[: self.examples_per_set]
            pred = pl_module.predict_sentences(batch)
            pred_words, pred_len = decode_sentences(pred, batch[MASK])
            true_words, true_len = decode_sentences(batch[WORD], batch[MASK])
            for i in range(batch.shape[0]):
                truth = sentence_text(true_words[i, : true_len[i]].tolist())
                said = sentence_text(pred_words[i, : pred_len[i]].tolist())
                rows.append({"set": name, "true": truth, "predicted": said, "correct": truth == said})
        pl_module.train(was_training)
        return rows

    def _summary_png(self) -> Path:
        labels = [f"{s}\n{m}" for s, modes in self.metrics.items() for m in modes]
        values = [vals.get("sentence_acc", math.nan) for modes in self.metrics.values() for vals in modes.values()]
        return accuracy_bars(self.output_dir / "figures" / "sentence_accuracy.png", labels, values,
                             [_pct(v) for v in values], "sentence-wise accuracy")


def _plain(value: torch.Tensor) -> Any:
    return value.item() if value.ndim == 0 else value.tolist()


def _pct(value: float | None) -> str:
    return "n/a" if value is None or math.isnan(value) else f"{100 * value:.1f}%"

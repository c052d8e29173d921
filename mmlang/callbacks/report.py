"""The study's report: after the final evaluation, every metric of every set in results.json,
a printed table, confusion matrices and example sentences as pictures (and in wandb)."""

from __future__ import annotations

import math
import time
from pathlib import Path
from typing import Any

import lightning as L
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import torch  # noqa: E402
from lightning.pytorch.loggers import WandbLogger  # noqa: E402

from mmlang.files import write_json_atomic  # noqa: E402
from mmlang.keys import MASK, WORD  # noqa: E402
from mmlang.language import VOCABULARY  # noqa: E402
from mmlang.metrics import decode_sentences, sentence_text  # noqa: E402
from mmlang.visualize import accuracy_bars  # noqa: E402

RESULTS_FILE = "results.json"
TABLE_METRICS = ("sentence_acc", "frame_acc", "word_frame_acc")


class StudyReport(L.Callback):
    """Writes the run's results when ``trainer.test`` ends.

    ``context`` (the run's config, dataset ids, timings) is set by the entry point and stored
    with the metrics, so one results.json says what was run on what.
    """

    def __init__(self, output_dir: str | Path, examples_per_set: int = 8) -> None:
        self.output_dir = Path(output_dir)
        self.examples_per_set = examples_per_set
        self.context: dict[str, Any] = {}
        self.metrics: dict[str, dict[str, dict[str, Any]]] = {}

    def on_test_start(self, trainer: L.Trainer, pl_module: L.LightningModule) -> None:
        self._started = time.perf_counter()

    def on_test_end(self, trainer: L.Trainer, pl_module: L.LightningModule) -> None:
        self.context.setdefault("seconds", {})["evaluation"] = time.perf_counter() - self._started
        self.metrics = {s: {m: {k: _plain(v) for k, v in vals.items() if k != "confusion"} for m, vals in modes.items()}
                        for s, modes in pl_module.results.items()}
        if not trainer.is_global_zero:  # metrics are synced; under DDP one process writes them
            return
        self.output_dir.mkdir(parents=True, exist_ok=True)
        examples = self._examples(trainer, pl_module)
        payload = {"metrics": self.metrics, "examples": examples, **self.context}
        write_json_atomic(self.output_dir / RESULTS_FILE, payload, default=str)
        images = {f"confusion/{s}/{m}": self._confusion_png(s, m, vals["confusion"])
                  for s, modes in pl_module.results.items() for m, vals in modes.items()}
        images["sentence_accuracy"] = self._summary_png()
        print(self.table())
        for logger in trainer.loggers:
            if isinstance(logger, WandbLogger):
                import wandb

                logger.experiment.log({k: wandb.Image(str(p)) for k, p in images.items()})
                logger.log_table("examples", columns=list(examples[0]), data=[list(e.values()) for e in examples])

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
        names = getattr(trainer.datamodule, "test_set_names", None) or pl_module.test_set_names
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

    def _confusion_png(self, set_name: str, mode: str, confusion: torch.Tensor) -> Path:
        path = self.output_dir / "figures" / f"confusion_{set_name}_{mode}.png"
        path.parent.mkdir(parents=True, exist_ok=True)
        counts = confusion.float()
        rates = counts / counts.sum(dim=1, keepdim=True).clamp(min=1)
        fig, ax = plt.subplots(figsize=(8, 7))
        im = ax.imshow(rates.numpy(), cmap="viridis", vmin=0, vmax=1)
        ax.set_xticks(range(len(VOCABULARY)), VOCABULARY, rotation=90, fontsize=7)
        ax.set_yticks(range(len(VOCABULARY)), VOCABULARY, fontsize=7)
        ax.set_xlabel("predicted word")
        ax.set_ylabel("target word")
        ax.set_title(f"{set_name} ({mode}): frame-wise confusion, row-normalised")
        fig.colorbar(im, ax=ax, fraction=0.046)
        fig.tight_layout()
        fig.savefig(path, dpi=90)
        plt.close(fig)
        return path

    def _summary_png(self) -> Path:
        labels = [f"{s}\n{m}" for s, modes in self.metrics.items() for m in modes]
        values = [vals.get("sentence_acc", math.nan) for modes in self.metrics.values() for vals in modes.values()]
        return accuracy_bars(self.output_dir / "figures" / "sentence_accuracy.png", labels, values,
                             [_pct(v) for v in values], "sentence-wise accuracy")


def _plain(value: torch.Tensor) -> Any:
    return value.item() if value.ndim == 0 else value.tolist()


def _pct(value: float | None) -> str:
    return "n/a" if value is None or math.isnan(value) else f"{100 * value:.1f}%"

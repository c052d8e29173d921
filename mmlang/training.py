"""The training entry point's work: build everything from a composed config, check it before
anything slow happens, generate missing data, train, and evaluate every set of the study."""

from __future__ import annotations

import logging
import resource
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import lightning as L
from hydra.errors import InstantiationException
from hydra.utils import instantiate
from omegaconf import DictConfig, OmegaConf

from mmlang.callbacks import StudyReport
from mmlang.data.datamodule import StudyDataModule
from mmlang.keys import TARGET_KEYS
from mmlang.models import FusionLSTM

log = logging.getLogger(__name__)


class ConfigError(ValueError):
    """A config that cannot work, found before data generation or training starts."""


def build(cfg: DictConfig) -> tuple[StudyDataModule, FusionLSTM, L.Trainer]:
    """Instantiate data, model and trainer; fails fast with a message that names the fix."""
    try:
        model = instantiate(cfg.model, _convert_="all")  # plain containers: checkpoints load weights-only
    except Exception as error:  # noqa: BLE001  (Hydra wraps the real cause)
        raise ConfigError(f"cannot build the model from cfg.model: {_root_cause(error)}. Check the "
                          "model/encoders choice and its arguments (python train.py --cfg job shows them).") from error
    if not isinstance(model, FusionLSTM):
        raise ConfigError(f"cfg.model must build a mmlang.models.FusionLSTM (or subclass), got {type(model).__name__}")
    datamodule = build_data(cfg, keys=[k for k in model.batch_keys if k not in TARGET_KEYS],
                            features=model.cached_features())
    callbacks = [instantiate(c) for c in (cfg.get("callbacks") or {}).values() if c is not None]
    loggers = [instantiate(c) for c in (cfg.get("logger") or {}).values() if c is not None]
    trainer = instantiate(cfg.trainer, callbacks=callbacks, logger=loggers or False)
    return datamodule, model, trainer


def build_data(cfg: DictConfig, keys: Sequence[str] = (), features: Mapping[str, Any] | None = None) -> StudyDataModule:
    """The DataModule of ``cfg.data``, serving ``keys`` and caching ``features`` (the model's);
    a config that cannot work fails here, before any generation, naming the cause."""
    try:
        return instantiate(cfg.data, _convert_="all", keys=list(keys), features=features)
    except Exception as error:  # noqa: BLE001
        raise ConfigError(f"cannot build the data from cfg.data: {_root_cause(error)}") from error


def _root_cause(error: BaseException) -> str:
    """The error Hydra's instantiation wrapped (whose message says what to fix)."""
    while isinstance(error, InstantiationException) and error.__cause__ is not None:
        error = error.__cause__
    return f"{type(error).__name__}: {error}"


def resolved_config(cfg: DictConfig) -> dict[str, Any]:
    """The run's config as plain data, without Hydra's own node (present in compose-API runs)."""
    return {k: OmegaConf.to_container(v, resolve=True) if OmegaConf.is_config(v) else v
            for k, v in cfg.items() if k != "hydra"}


def run(cfg: DictConfig) -> dict[str, Any]:
    """Everything ``python train.py`` does; returns the metrics written to results.json."""
    start = time.perf_counter()
    L.seed_everything(cfg.seed, workers=True)
    datamodule, model, trainer = build(cfg)
    datamodule.prepare_data()  # missing splits and feature caches (both resume)
    generated = time.perf_counter()
    if cfg.train:
        trainer.fit(model, datamodule=datamodule, ckpt_path=cfg.ckpt_path)
    elif cfg.ckpt_path is None:
        raise ConfigError("train=false evaluates a checkpoint: give ckpt_path=<file.ckpt>")
    trained = time.perf_counter()
    report = next((c for c in trainer.callbacks if isinstance(c, StudyReport)), None)
    if report is not None:
        report.context = {
            "config": resolved_config(cfg),
            "datasets": {split: str(path) for split, path in datamodule.split_paths().items()},
            "seconds": {"data": generated - start, "training": trained - generated},
            "peak_memory_gib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20,
        }
    ckpt = None if cfg.train else cfg.ckpt_path
    trainer.test(model, datamodule=datamodule, ckpt_path=ckpt, verbose=False)
    if report is not None:
        log.info("results: %s", Path(report.output_dir) / "results.json")
        return report.metrics
    return {}


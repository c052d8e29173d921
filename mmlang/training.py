"""The training entry point's work: build everything from a composed config, check it before
anything slow happens, generate missing data, train (or continue an interrupted training), and
evaluate every set of the study.

Resuming: every run writes ``checkpoints/last.ckpt`` after each epoch (callbacks.last_checkpoint).
Rerunning the same command in the same run dir (or a grid run) continues from it, and the
checkpoint carries the random states, so the results equal an uninterrupted run's."""

from __future__ import annotations

import contextlib
import logging
import math
import os
import re
import socket
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

import lightning as L
import torch
from filelock import FileLock, Timeout
from hydra.core.hydra_config import HydraConfig
from hydra.errors import InstantiationException
from hydra.utils import get_class, instantiate
from lightning.pytorch.utilities import rank_zero_only
from omegaconf import DictConfig, OmegaConf

from mmlang.callbacks import AtomicCheckpointIO, ConfigInCheckpoint, EpochEndSchedule, RandomStateResume, StudyReport
from mmlang.data.datamodule import StudyDataModule
from mmlang.data.pixels import restore_command
from mmlang.data.storage import check_space, existing_ancestor
from mmlang.files import PROJECT_ROOT, human_bytes, write_atomic
from mmlang.keys import TARGET_KEYS
from mmlang.models import LanguageLearner
from mmlang.records import config_differences

log = logging.getLogger(__name__)
#: A key missing from a config (distinct from a key whose value is None).
_ABSENT = object()


class ConfigError(ValueError):
    """A config that cannot work, found before data generation or training starts."""


def build(cfg: DictConfig) -> tuple[StudyDataModule, LanguageLearner, L.Trainer]:
    """Instantiate data, model and trainer; fails fast with a message that names the fix."""
    _check_epochs(cfg)
    _check_learning_rate(cfg)
    model = build_model(cfg)
    datamodule = build_data_for(cfg, model)
    config = resolved_config(cfg)
    callbacks = [_callback(c, config) for c in (cfg.get("callbacks") or {}).values() if c is not None]
    callbacks += [RandomStateResume(), EpochEndSchedule(), ConfigInCheckpoint(config["model"])]
    loggers = [instantiate(c) for c in (cfg.get("logger") or {}).values() if c is not None]
    trainer = instantiate(cfg.trainer, callbacks=callbacks, logger=loggers or False, plugins=[AtomicCheckpointIO()])
    return datamodule, model, trainer


def build_model(cfg: DictConfig) -> LanguageLearner:
    """The model of ``cfg.model``; a config that cannot build one fails naming the cause."""
    try:
        model = instantiate(cfg.model, _convert_="all")  # plain containers: checkpoints load weights-only
    except Exception as error:  # noqa: BLE001  (Hydra wraps the real cause)
        raise ConfigError(f"cannot build the model from cfg.model: {_root_cause(error)}. Check the "
                          "model/encoders choice and its arguments (python train.py --cfg job shows them).") from error
    if not isinstance(model, LanguageLearner):
        raise ConfigError(f"cfg.model must build a mmlang.models.LanguageLearner subclass (conf/model/), got {type(model).__name__}")
    return model


def _callback(node: DictConfig, config: dict[str, Any]) -> L.Callback:
    """A callback of ``cfg.callbacks``; the report is given the run's resolved config."""
    if issubclass(get_class(node._target_), StudyReport):
        return instantiate(node, _partial_=True)(run_config=config)  # plain data: not merged into a config
    return instantiate(node)


def build_data(cfg: DictConfig, keys: Sequence[str] = (), features: Mapping[str, Any] | None = None) -> StudyDataModule:
    """The DataModule of ``cfg.data``, serving ``keys`` and caching ``features`` (the model's);
    a config that cannot work fails here, before any generation, naming the cause."""
    try:
        datamodule = instantiate(cfg.data, _convert_="all", keys=list(keys), features=features)
    except Exception as error:  # noqa: BLE001
        raise ConfigError(f"cannot build the data from cfg.data: {_root_cause(error)}") from error
    if HydraConfig.initialized():
        datamodule.restore_command = restore_command(HydraConfig.get().overrides.task)
    return datamodule


def build_data_for(cfg: DictConfig, model: LanguageLearner) -> StudyDataModule:
    """The DataModule of ``cfg.data`` serving ``model``: the inputs it reads, the frozen features it caches."""
    return build_data(cfg, keys=[k for k in model.batch_keys if k not in TARGET_KEYS], features=model.cached_features())


def _root_cause(error: BaseException) -> str:
    """The error Hydra's instantiation wrapped (whose message says what to fix)."""
    while isinstance(error, InstantiationException) and error.__cause__ is not None:
        error = error.__cause__
    return f"{type(error).__name__}: {error}"


def resolved_config(cfg: DictConfig) -> dict[str, Any]:
    """The run's config as plain data, without Hydra's own node (present in compose-API runs)."""
    return {k: OmegaConf.to_container(v, resolve=True) if OmegaConf.is_config(v) else v
            for k, v in cfg.items() if k != "hydra"}


def _check_epochs(cfg: DictConfig) -> None:
    max_epochs = OmegaConf.select(cfg, "trainer.max_epochs")
    fast = OmegaConf.select(cfg, "trainer.fast_dev_run", default=False)
    if cfg.train and not fast and max_epochs is not None and (max_epochs == 0 or max_epochs < -1):
        raise ConfigError(f"trainer.max_epochs={max_epochs} trains nothing: give trainer.max_epochs>=1 "
                          "(or train=false ckpt_path=<file.ckpt> to evaluate a checkpoint)")


def _check_learning_rate(cfg: DictConfig) -> None:
    lr = OmegaConf.select(cfg, "model.optimizer.lr")
    if lr is not None and (isinstance(lr, bool) or not isinstance(lr, (int, float)) or not math.isfinite(lr) or lr <= 0):
        raise ConfigError(f"model.optimizer.lr={lr!r} cannot train: give a finite learning rate > 0 (e.g. 1e-3)")


#: What a checkpoint holds per trainable parameter, in parameter sizes: the weights and Adam's
#: two moments.
_CHECKPOINT_COPIES = 3
#: Checkpoint files on disk at once at most: best, last, and the one being written beside one.
_CHECKPOINT_FILES = 3


def check_disk(cfg: DictConfig, datamodule: StudyDataModule, model: L.LightningModule) -> None:
    """Refuse, before the first episode is made, a run whose data (splits and feature caches
    still to make) and checkpoints do not fit the free disk, each filesystem counted once."""
    state = sum(p.numel() * p.element_size() for p in model.parameters())
    needs = [(datamodule.disk_need(), datamodule.root, "its data (splits and feature caches still to make)")]
    if cfg.train:
        needs.append((_CHECKPOINT_FILES * _CHECKPOINT_COPIES * state, Path(cfg.paths.output_dir), "its checkpoints"))
    by_disk: dict[int, tuple[int, Path, list[str]]] = {}
    for need, target, what in needs:
        device = os.stat(existing_ancestor(target)).st_dev
        total, first, whats = by_disk.get(device, (0, target, []))
        by_disk[device] = (total + need, first, [*whats, f"{what}: {human_bytes(need)}"])
    for need, target, whats in by_disk.values():
        if need:
            check_space(need, target, f"this run ({'; '.join(whats)})",
                        "free space there, or point paths.data_dir / hydra.run.dir at a larger disk")


@contextlib.contextmanager
def run_folder_held(folder: Path) -> Iterator[None]:
    """Hold ``folder`` (a run's output folder) for this process: a second run given the same
    folder while this one lives is refused, naming the holder. The lock goes with its holder,
    so a killed run's folder is free for the rerun that resumes it. Under DDP only the first
    process holds it (the others share its folder)."""
    if rank_zero_only.rank != 0:
        yield
        return
    folder.mkdir(parents=True, exist_ok=True)
    lock, holder = FileLock(folder / ".run.lock"), folder / ".run.lock.holder"
    try:
        lock.acquire(timeout=0)
    except Timeout:
        who = holder.read_text() if holder.is_file() else "another process"
        raise ConfigError(f"run folder {folder} is in use by a live run ({who}); wait for it to end, or give this run "
                          "another folder (hydra.run.dir=...)") from None
    try:
        write_atomic(holder, f"pid {os.getpid()} on {socket.gethostname()}")
        yield
    finally:
        holder.unlink(missing_ok=True)
        lock.release()


def last_checkpoint(cfg: DictConfig) -> Path | None:
    """Where this run writes the state after each epoch (None without callbacks.last_checkpoint)."""
    node = OmegaConf.select(cfg, "callbacks.last_checkpoint")
    return None if node is None else Path(node.dirpath) / f"{node.filename}.ckpt"


def checkpoint_to_load(cfg: DictConfig) -> Path | None:
    """The checkpoint this run starts from: ``ckpt_path`` (which must exist), else, when
    training, the run dir's own ``last.ckpt`` left by an interrupted attempt; None for a fresh run."""
    given = None if OmegaConf.is_missing(cfg, "ckpt_path") else cfg.ckpt_path
    if given is not None:
        path = Path(given).expanduser()
        if not path.is_file():
            raise ConfigError(f"ckpt_path={given!r} is not a file; give the .ckpt of a run "
                              "(<run dir>/checkpoints/last.ckpt or best-epoch*.ckpt)")
        return path
    if not cfg.train:
        raise ConfigError("train=false (eval.py) evaluates a checkpoint: give ckpt_path=<file.ckpt>")
    own = last_checkpoint(cfg)
    return own if own is not None and own.is_file() else None


def read_checkpoint(path: Path) -> dict[str, Any]:
    """The Lightning checkpoint at ``path`` (on the CPU); refused, saying what to do, when it
    cannot be read or is not one."""
    try:
        checkpoint = torch.load(path, map_location="cpu", weights_only=False)
    except Exception as error:  # noqa: BLE001  (truncated, or not a checkpoint at all)
        raise ConfigError(f"{path} cannot be read as a checkpoint ({type(error).__name__}: {error}); "
                          "delete it (a rerun then starts that run afresh) or give another ckpt_path") from error
    if not isinstance(checkpoint, dict) or "state_dict" not in checkpoint:
        raise ConfigError(f"{path} is not a Lightning checkpoint (no state_dict); give the .ckpt a run wrote")
    return checkpoint


def check_checkpoint_fits(path: Path, model: L.LightningModule, model_config: dict[str, Any]) -> dict[str, Any]:
    """Load ``path`` and refuse it, naming the differing keys and the overrides that fix them,
    when its weights do not fit ``model`` (built from ``model_config``); returns the checkpoint."""
    checkpoint = read_checkpoint(path)
    theirs, ours = checkpoint["state_dict"], model.state_dict()
    wrong = sorted({*(set(theirs) ^ set(ours)), *(k for k in set(theirs) & set(ours) if theirs[k].shape != ours[k].shape)})
    if wrong:
        saved = checkpoint.get(ConfigInCheckpoint.KEY)
        differing = [] if saved is None else [key for key, _, _ in config_differences(saved, model_config)]
        fix = (" ".join(_override(f"model.{key}", _lookup(saved, key), _lookup(model_config, key) is not _ABSENT)
                        for key in differing) if differing else
               "the model overrides of the run that wrote it (its .hydra/overrides.yaml)")
        shapes = "; ".join(f"{k}: {_shape(theirs.get(k))} in the checkpoint, {_shape(ours.get(k))} here" for k in wrong[:4])
        raise ConfigError(f"{path} does not fit this config's model ({len(wrong)} differing weights, e.g. {shapes}). "
                          f"Build the checkpoint's model: add {fix}")
    return checkpoint


def _shape(tensor: torch.Tensor | None) -> str:
    return "absent" if tensor is None else str(list(tensor.shape))


def _override(key: str, value: Any, present: bool) -> str:
    """The command-line override that sets ``key`` to the checkpoint's ``value`` (``+`` adds a
    key this config lacks; ``~`` removes one the checkpoint's config lacked)."""
    if not present:
        return f"+{key}={_hydra_value(value)}"
    return f"~{key}" if value is _ABSENT else f"{key}={_hydra_value(value)}"


def _hydra_value(value: Any) -> str:
    """A value in Hydra's override grammar: ``null``, ``true``, ``[a,b]``, ``{k:v}``, quoted strings."""
    if value is None or value is _ABSENT:
        return "null"
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, dict):
        return "{" + ",".join(f"{k}:{_hydra_value(v)}" for k, v in value.items()) + "}"
    if isinstance(value, list):
        return "[" + ",".join(_hydra_value(v) for v in value) + "]"
    text = str(value)
    return text if re.fullmatch(r"[\w./-]+", text) else "'" + text.replace("'", "\\'") + "'"


def _lookup(config: dict[str, Any], dotted: str) -> Any:
    """The value at ``dotted`` in a nested dict, or ``_ABSENT``."""
    node: Any = config
    for key in dotted.split("."):
        if not isinstance(node, dict) or key not in node:
            return _ABSENT
        node = node[key]
    return node


def run(cfg: DictConfig) -> dict[str, Any]:
    """Everything ``python train.py`` does; returns the metrics written to results.json (by
    the ``StudyReport`` callback, which also records the run's config, times and provenance)."""
    L.seed_everything(cfg.seed, workers=True)
    datamodule, model, trainer = build(cfg)
    with run_folder_held(Path(cfg.paths.output_dir)):
        ckpt = checkpoint_to_load(cfg)
        if ckpt is not None:
            state = check_checkpoint_fits(ckpt, model, OmegaConf.to_container(cfg.model, resolve=True))
            if cfg.train:
                log.info("resuming from %s: %d epochs done (step %d); training continues from there",
                         ckpt, int(state.get("epoch", 0)) + 1, int(state.get("global_step", 0)))
        log.info("data: %s; run dir: %s (relative paths are anchored at %s)", datamodule.root, cfg.paths.output_dir,
                 PROJECT_ROOT)
        check_disk(cfg, datamodule, model)
        datamodule.prepare_data()  # missing splits and feature caches (both resume), timed by the DataModule
        if cfg.train:
            trainer.fit(model, datamodule=datamodule, ckpt_path=ckpt)
        trainer.test(model, datamodule=datamodule, ckpt_path=None if cfg.train else ckpt, verbose=False)
    report = next((c for c in trainer.callbacks if isinstance(c, StudyReport)), None)
    if report is None:
        return {}
    log.info("results: %s", report.output_dir / "results.json")
    return report.metrics

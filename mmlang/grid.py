"""The study's grid as resumable runs (``python train.py -m grid=small``, conf/grid/).

Each (scale, experiment, seed) has a fixed output folder. A run whose results.json exists
there, or in its committed copy under ``experiments/results/``, is skipped before any data
work; a run interrupted mid-training resumes from its last checkpoint (``mmlang.training.run``
does that for every run whose run dir holds one). Finished results are
copied to the committed place, so a fresh clone resumes where the grid stopped.
"""

from __future__ import annotations

import logging
import math
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from lightning.pytorch.utilities import rank_zero_only
from omegaconf import DictConfig

from mmlang.data.conditions import NO_JOINTS_PREFIX, TRAIN, VAL
from mmlang.files import anchored, read_json, write_atomic
from mmlang.records import RESULTS_FILE, differing_keys, uses_joints
from mmlang.training import ConfigError, build, resolved_config, run

log = logging.getLogger(__name__)


def grid_name(config: dict[str, Any]) -> str:
    """The experiment name a grid run must have: its condition, prefixed for no joints."""
    condition = config["data"]["condition"]["name"]
    return condition if uses_joints(config) else NO_JOINTS_PREFIX + condition


def monitored_value(metrics: dict[str, Any], monitor: str) -> float:
    """The monitored metric as the final model reached it, read from results.json's metrics.

    ``val/free_running/sentence_acc`` is ``metrics["val_final"]["free_running"]["sentence_acc"]``:
    the value the study reports, computed after training, and the same whether the run just
    trained or was skipped (the trainer's ``callback_metrics`` exist only in the first case).
    """
    stage, mode, metric = monitor.split("/", 2)
    set_name = f"{stage}_final" if stage in (TRAIN, VAL) else stage
    try:
        return float(metrics[set_name][mode][metric])
    except KeyError:
        raise KeyError(f"the monitored metric {monitor!r} is not in the run's results (sets: {list(metrics)}); "
                       f"it is read from {set_name}/{mode}/{metric}: keep callbacks.study_report, "
                       f"data.report_training_sets=true and {mode!r} in model.test_modes") from None


def finish_wandb() -> None:
    """End the wandb run of this job, if one was started, so the next job of a multirun gets
    its own instead of logging into this one."""
    wandb = sys.modules.get("wandb")  # not imported: no run was started
    if wandb is not None and wandb.run is not None:
        wandb.finish()


@dataclass(frozen=True)
class GridRun:
    """Where one grid run writes its results and where their committed copy lives."""

    results: Path  # <output dir>/results.json
    stored: Path  # <grid.results_dir>/<experiment>/seed_<k>/results.json

    @classmethod
    def of(cls, cfg: DictConfig) -> GridRun | None:
        """The grid run ``cfg`` describes, or None when ``cfg`` selects no grid."""
        if cfg.get("grid") is None:
            return None
        expected = grid_name(resolved_config(cfg))
        if cfg.experiment_name != expected:
            raise ConfigError(f"grid runs are named after their condition: experiment_name {cfg.experiment_name!r} "
                              f"should be {expected!r}; pick a grid experiment, e.g. experiment=grid/{expected}")
        return cls(Path(cfg.paths.output_dir) / RESULTS_FILE, anchored(cfg.grid.results_dir) / cfg.grid.run / RESULTS_FILE)

    def finished(self, cfg: DictConfig) -> dict[str, Any] | None:
        """The results of this run if it has finished (stored copy first), else None.

        Results made with another config are refused rather than reused: a changed grid
        (say, more epochs) must not be filled with old numbers.
        """
        for path in (self.stored, self.results):
            if path.is_file():
                finished = read_json(path, f"delete it and rerun the grid: run {cfg.grid.run} is then trained again "
                                     "(from its last.ckpt if one is left)", required=("metrics", "config"))
                differ = differing_keys(finished, {"config": resolved_config(cfg)})
                if differ:
                    raise ConfigError(f"{path} was made with another config (it differs in {differ[:5]}); "
                                      "delete it to rerun this run, or set grid.results_dir and "
                                      "hydra.sweep.dir elsewhere for a grid of this config")
                if path == self.results:
                    self.publish()
                log.info("grid: %s is finished (%s), skipped", cfg.grid.run, path)
                return finished
        return None

    @rank_zero_only
    def publish(self) -> None:
        """Copy the run's results.json to its committed place (whole or not at all)."""
        write_atomic(self.stored, self.results.read_text())


def train(cfg: DictConfig) -> float:
    """What ``python train.py`` does with a composed config; returns the monitored metric (as
    the final model reached it) for Hydra's sweepers.

    Outside a grid it runs (``mmlang.training.run``). A grid run that has finished is skipped;
    with ``grid.prepare_only`` only its data and feature caches are made; otherwise it runs
    (continuing from its last.ckpt if interrupted) and its results are published to the
    committed place. A failed grid run is logged and raised: Hydra goes on to the next run of
    the sweep and reports the failure at its end, and rerunning the sweep retries it.
    """
    grid_run = GridRun.of(cfg)
    if grid_run is not None:
        finished = grid_run.finished(cfg)
        if finished is not None:
            return monitored_value(finished["metrics"], cfg.model.monitor)
        if cfg.grid.prepare_only:
            datamodule, _, _ = build(cfg)
            datamodule.prepare_data()
            return math.nan  # nothing trained, nothing measured
    try:
        metrics = run(cfg)
    except Exception:
        if grid_run is not None:
            log.exception("grid: %s failed; the sweep goes on, and rerunning it retries this run", cfg.grid.run)
        raise
    finally:
        finish_wandb()
    if grid_run is not None:
        grid_run.publish()
    return monitored_value(metrics, cfg.model.monitor)

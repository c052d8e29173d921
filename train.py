"""Train and evaluate a language learner on one condition of the study.

    python train.py                                  # the default experiment (2 CPU cores: ~11 min, ~2 once its data exist)
    python train.py experiment=ablation_no_joints    # the same without joint input
    python train.py experiment=study data=v2_c6_o9_notx_a4 seed=1
    python train.py hydra.run.dir=<an interrupted run's dir>        # continues from its last.ckpt
    python train.py -m grid=small                    # the study's grid: 30 experiments x 3 seeds

Data are generated on first use (content-addressed under paths.data_dir) and shared by every
run that asks for the same condition and scale. Returns the monitored metric (model.monitor,
as the final model reached it), so Hydra sweepers such as Optuna can drive it.
"""

from __future__ import annotations

import logging
import math

import hydra
from omegaconf import DictConfig

from mmlang.grid import GridRun, finish_wandb, monitored_value
from mmlang.training import build, run

log = logging.getLogger(__name__)


@hydra.main(version_base="1.3", config_path="conf", config_name="train")
def main(cfg: DictConfig) -> float:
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
        if grid_run is not None:  # Hydra goes on to the next run and raises only at the sweep's end
            log.exception("grid: %s failed; the sweep goes on, and rerunning it retries this run", cfg.grid.run)
        raise
    finally:
        finish_wandb()
    if grid_run is not None:
        grid_run.publish()
    return monitored_value(metrics, cfg.model.monitor)


if __name__ == "__main__":
    main()

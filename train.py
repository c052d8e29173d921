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

import hydra
from omegaconf import DictConfig

from mmlang.entry import run_entry_point
from mmlang.grid import train


@hydra.main(version_base="1.3", config_path="conf", config_name="train")
def main(cfg: DictConfig) -> float:
    return train(cfg)


if __name__ == "__main__":
    run_entry_point(main)

"""Train and evaluate a language learner on one condition of the study.

    python train.py                                  # the default experiment (CPU, ~15 min)
    python train.py experiment=ablation_no_joints    # the same without joint input
    python train.py experiment=study data=v2_c6_o9_notx_a4 seed=1
    python train.py ckpt_path=outputs/.../checkpoints/last.ckpt   # resume

Data are generated on first use (content-addressed under paths.data_dir) and shared by every
run that asks for the same condition and scale.
"""

from __future__ import annotations

import hydra
from omegaconf import DictConfig

from mmlang.training import run


@hydra.main(version_base="1.3", config_path="conf", config_name="train")
def main(cfg: DictConfig) -> dict:
    return run(cfg)


if __name__ == "__main__":
    main()

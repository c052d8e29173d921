"""Linear probes, factorization scores and pictures of a trained network's free-running state
(mmlang/analysis/, docs/analysis.md), for a checkpoint of any architecture train.py trains.

    python tools/analyze.py ckpt_path=outputs/default/<run>/checkpoints/last.ckpt
    python tools/analyze.py ckpt_path=<ckpt> "analysis.sets=[train,val,test_generalization_v1]"
    python tools/analyze.py ckpt_path=<ckpt> analysis.data=config data=v2_c6_o4_a4

Writes analysis.json and figures/ (PCA of the states, probe accuracy over an episode's frames,
the attention on the frames for models with attention over the image) into the run's output
folder (outputs/analyze/<time>/).
"""

from __future__ import annotations

import hydra
from omegaconf import DictConfig

from mmlang.analysis import analyze
from mmlang.entry import run_entry_point


@hydra.main(version_base="1.3", config_path="../conf", config_name="analyze")
def main(cfg: DictConfig) -> None:
    analyze(cfg)


if __name__ == "__main__":
    run_entry_point(main)

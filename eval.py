"""Evaluate a trained checkpoint on the sets of any condition (free-running by default).

    python eval.py ckpt_path=outputs/default/<run>/checkpoints/last.ckpt
    python eval.py ckpt_path=<ckpt> data=v2_c6_o4_a4 data.test_sets=[test_generalization_v2]
    python eval.py ckpt_path=<ckpt> "model.test_modes=[free_running,teacher_forced,no_language]"

Writes results.json and figures like train.py, into outputs/eval/<time>/.
"""

from __future__ import annotations

import hydra
from omegaconf import DictConfig

from mmlang.entry import run_entry_point
from mmlang.training import run


@hydra.main(version_base="1.3", config_path="conf", config_name="eval")
def main(cfg: DictConfig) -> dict:
    return run(cfg)


if __name__ == "__main__":
    run_entry_point(main)

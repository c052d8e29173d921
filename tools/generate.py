"""Generate the datasets of a condition (train, val) and the shared test sets it is evaluated on.

    python tools/generate.py data=v1_c6_o4_a4 scale=small
    python tools/generate.py data=v2_c6_o9_notx_a4 scale=study data.generation_workers=2

Already generated splits are reused; interrupted ones resume where they stopped.
"""

from __future__ import annotations

import hydra
from omegaconf import DictConfig

from mmlang.data.card import CARD_FILE
from mmlang.entry import run_entry_point
from mmlang.training import build_data


@hydra.main(version_base="1.3", config_path="../conf", config_name="generate")
def main(cfg: DictConfig) -> None:
    datamodule = build_data(cfg)  # the same checks, and the same errors, as train.py
    datamodule.prepare_data()
    for split, path in datamodule.split_paths().items():
        print(f"{split:<24} {path}  (card: {path / CARD_FILE})")


if __name__ == "__main__":
    run_entry_point(main)

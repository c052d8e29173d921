"""Drop the pixels of a condition's splits once their frozen features are cached, or restore them.

    python tools/pixels.py action=drop data=v1_c6_o4_a4 scale=large
    python tools/pixels.py action=restore data=v1_c6_o4_a4 scale=large data.generation_workers=2
    python tools/pixels.py action=drop grid=leave_outs experiment=grid/v1_c1_o4_a4 leave_out=left_bottle_ring

It composes the training config, so the overrides of a train.py command name that run's splits.
``data.keep_pixels=false`` makes train.py drop them itself once their features are cached.

Dropping keeps every split's joints, words, checksums and plan, and its feature caches: runs
that read cached features train and evaluate as before. Anything that needs the pixels (a model
reading them, a new backbone's features, the attention contact sheet) says so and names the
restore command, which renders them again and checks every episode against the checksum
recorded when it was generated. Both resume where they stopped.
"""

from __future__ import annotations

import hydra
from omegaconf import DictConfig

from mmlang.data.pixels import drop_pixels, restore_pixels
from mmlang.entry import run_entry_point
from mmlang.files import human_bytes
from mmlang.training import ConfigError, build_data

ACTIONS = ("drop", "restore")


@hydra.main(version_base="1.3", config_path="../conf", config_name="pixels")
def main(cfg: DictConfig) -> None:
    if cfg.action not in ACTIONS:
        raise ConfigError(f"action={cfg.action!r}: choose one of {', '.join(ACTIONS)}")
    datamodule = build_data(cfg)  # the same checks, and the same splits, as train.py
    restore = datamodule.restore_command  # this command's overrides, as build_data records them
    freed = 0
    for split, spec in datamodule.specs.items():
        if cfg.action == "drop":
            freed += drop_pixels(spec, datamodule.root, restore)
        else:
            restore_pixels(spec, datamodule.root, workers=cfg.data.generation_workers)
        print(f"{split:<24} {spec.directory(datamodule.root)}")
    if cfg.action == "drop":
        print(f"freed {human_bytes(freed)}; to restore: {restore}")


if __name__ == "__main__":
    run_entry_point(main)

"""Linear probes of a frozen vision read-out: how well one frame's features name the object and
the colour, on a condition's validation frames, before any language model is trained.

    python tools/probe_vision.py                                          # the default read-out
    python tools/probe_vision.py model.encoders.vision.backbone.input_scale=2
    python tools/probe_vision.py model.encoders.vision.backbone.crop=null   # the whole frame
    python tools/probe_vision.py model/encoders/vision=resnet18 data=v1_c6_o9_notx_a4

Generates the condition's train and val splits if missing and caches the read-out's features
beside them (the same cache training uses, so a read-out kept after probing costs nothing
more), fits a linear probe per slot on train frames (weight decay chosen on held-out train
episodes) and scores it on val frames. Prints a Markdown row and writes probe.json into the
run's output folder. Test sets are never read.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import hydra
from hydra.utils import instantiate
from omegaconf import DictConfig

from mmlang.data.conditions import TRAIN, VAL
from mmlang.data.features import compute_features, load_features
from mmlang.data.generate import generate_splits
from mmlang.data.storage import open_split
from mmlang.entry import run_entry_point
from mmlang.keys import INTERACTION, LENGTH
from mmlang.metrics.probe import linear_probe, sample_frames
from mmlang.training import ConfigError, build_data


@hydra.main(version_base="1.3", config_path="../conf", config_name="probe")
def main(cfg: DictConfig) -> None:
    vision = cfg.model.encoders.vision
    if "backbone" not in vision:
        raise ConfigError(f"model.encoders.vision ({vision._target_}) has no frozen backbone to probe; "
                          "pick one: model/encoders/vision=efficientnet_lite0|resnet18|vgg16")
    backbone = instantiate(vision.backbone)  # wrong read-outs and missing weights fail here
    datamodule = build_data(cfg)
    specs = [datamodule.specs[TRAIN], datamodule.specs[VAL]]
    generate_splits(specs, datamodule.root, workers=datamodule.generation_workers)
    start = time.perf_counter()
    samples = {}
    for spec in specs:
        path = spec.directory(datamodule.root)
        compute_features(path, backbone)
        split = open_split(path)  # only lengths and words are read; the pixels were read for the features
        episodes = {LENGTH: split[LENGTH], INTERACTION: split[INTERACTION]}
        samples[spec.split] = sample_frames(load_features(path, backbone), episodes,
                                            cfg.probe.every if spec.split == TRAIN else 1)
    cached = time.perf_counter() - start
    results = linear_probe(samples[TRAIN], samples[VAL], list(cfg.probe.slots))

    read_out = json.loads(backbone.fingerprint)
    del read_out["weights"], read_out["format"]
    row = " | ".join([json.dumps(read_out), str(backbone.feature_size),
                      *(f"{100 * r.accuracy:.1f} %" for r in results)])
    print(f"| read-out | features | {' | '.join(f'probe {r.slot} (val frames)' for r in results)} |\n| {row} |")
    print(f"{results[0].frames} val frames, {len(samples[TRAIN].words)} train frames; "
          f"features cached or read in {cached:.0f} s")
    out = Path(cfg.paths.output_dir) / "probe.json"
    out.write_text(json.dumps({"condition": cfg.data.condition.name, "read_out": read_out,
                               "feature_size": backbone.feature_size,
                               "results": [r.__dict__ for r in results]}, indent=2))
    print(f"-> {out}")


if __name__ == "__main__":
    run_entry_point(main)

"""Linear probes of frozen features (mmlang/metrics/probe.py, tools/probe_vision.py): they
tell a read-out that encodes the object from one that does not, and the tool probes a real
read-out on real generated frames, leaving the cache training uses."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import torch
from hydra.utils import instantiate

from helpers import compose_run, run_cli
from mmlang.data.features import cache_directory
from mmlang.keys import INTERACTION, LENGTH
from mmlang.language import word_id
from mmlang.metrics.probe import linear_probe, sample_frames
from mmlang.training import build_data

OBJECTS = ["banana", "football", "bottle", "ring"]


def fabricated_split(episodes: int, frames: int, generator: torch.Generator) -> tuple[torch.Tensor, dict]:
    """Features whose first four values say the object (plus noise); the colour is random and in
    no feature."""
    objects = torch.randint(0, 4, (episodes,), generator=generator)
    words = torch.stack([torch.full((episodes,), word_id("pushed left", "action")),
                         torch.tensor([word_id(c, "colour") for c in ["red", "blue"]])[torch.randint(0, 2, (episodes,), generator=generator)],
                         torch.tensor([word_id(o, "object") for o in OBJECTS])[objects]], dim=1)
    features = torch.randn(episodes, frames, 12, generator=generator)
    features[:, :, :4] += 5 * torch.nn.functional.one_hot(objects, 4)[:, None].float()
    return features, {LENGTH: torch.full((episodes,), frames), INTERACTION: words}


@pytest.mark.long
def test_probe_reads_what_the_features_encode_and_nothing_else() -> None:
    generator = torch.Generator().manual_seed(0)
    train = sample_frames(*fabricated_split(60, 6, generator), every=2)
    val = sample_frames(*fabricated_split(20, 6, generator), every=1)
    assert len(train.words) == 60 * 3 and len(val.words) == 20 * 6
    obj, colour = linear_probe(train, val, ["object", "colour"])
    assert obj.slot == "object" and obj.frames == 120 and obj.accuracy > 0.95
    assert colour.accuracy < 0.75  # two colours, in no feature: about chance
    with pytest.raises(ValueError, match=r"slots=\['shape'\]: choose from \['action', 'colour', 'object'\]"):
        linear_probe(train, val, ["shape"])


def test_sample_frames_takes_every_kth_recorded_frame_of_each_episode() -> None:
    features = torch.arange(2 * 5, dtype=torch.float32).reshape(2, 5, 1)
    episodes = {LENGTH: torch.tensor([5, 3]), INTERACTION: torch.tensor([[1, 2, 3], [4, 5, 6]])}
    sample = sample_frames(features, episodes, every=2)
    assert sample.features.flatten().tolist() == [0, 2, 4, 5, 7]  # episode 1 has 3 recorded frames
    assert sample.episode.tolist() == [0, 0, 0, 1, 1] and sample.words[3].tolist() == [4, 5, 6]
    with pytest.raises(ValueError, match="every=0 must be at least 1"):
        sample_frames(features, episodes, every=0)


def test_probe_tool_on_generated_frames_leaves_the_training_cache(data_dir: Path, tmp_path: Path,
                                                                  capsys: pytest.CaptureFixture[str]) -> None:
    overrides = ["scale=tiny", "data.generation_workers=1", f"paths.data_dir={data_dir}"]
    run_cli("tools/probe_vision.py", *overrides, f"hydra.run.dir={tmp_path}")
    probe = json.loads((tmp_path / "probe.json").read_text())
    assert probe["condition"] == "v1_c6_o4_a4" and probe["feature_size"] == 1456
    assert [r["slot"] for r in probe["results"]] == ["object", "colour"]
    assert all(0 <= r["accuracy"] <= 1 and r["frames"] > 8 for r in probe["results"])
    cfg = compose_run(tmp_path, data_dir, "scale=tiny")  # what train.py would cache and read
    paths, backbone = build_data(cfg).split_paths(), instantiate(cfg.model.encoders.vision.backbone)
    assert all(cache_directory(paths[s], backbone).is_dir() for s in ("train", "val"))
    with pytest.raises(SystemExit):  # Hydra prints the error and exits 1
        run_cli("tools/probe_vision.py", *overrides, "model/encoders/vision=conv", f"hydra.run.dir={tmp_path}")
    assert "ConfigError: model.encoders.vision (mmlang.models.encoders.ConvEncoder) has no frozen backbone" in \
        capsys.readouterr().err

"""The frozen features' layout contract (checked on the real EfficientNet-Lite0 and a real photo)
and the spatial-attention read-out: per-frame, readable, trainable, able to bind the sentence to
the object the joints point at where a pooled read-out cannot, and built from its config."""

from __future__ import annotations

import functools
from collections.abc import Iterator

import imageio.v3 as iio
import matplotlib.cbook
import numpy as np
import pytest
import torch
from hydra.utils import instantiate
from torch import Tensor, nn
from torch.nn import functional as F

from helpers import composed, config_arguments
from mmlang.keys import JOINTS, SLOT_MASK, WORD_INPUT
from mmlang.language import VOCABULARY
from mmlang.models.encoders import (
    EfficientNetLite0Features,
    FrozenBackbone,
    FrozenVisionEncoder,
    JointEncoder,
    SpatialAttentionEncoder,
)
from mmlang.sim.arm import JOINT_LIMITS_DEG
from test_frozen_vision import lite0
from test_models import synthetic_data

ATTENTION = "model/encoders/vision=spatial_attention"


@functools.cache
def attention_arguments() -> dict[str, object]:
    """The YAML's arguments of ``model/encoders/vision=spatial_attention`` but its backbone (composed once)."""
    return config_arguments("model.encoders.vision", ATTENTION, without=("backbone",))


def attention_encoder(backbone: FrozenBackbone, **changes: object) -> SpatialAttentionEncoder:
    """The encoder of ``model/encoders/vision=spatial_attention`` on ``backbone``, but for ``changes``."""
    return SpatialAttentionEncoder(**{**attention_arguments(), "backbone": backbone, **changes})


@pytest.fixture(scope="module")
def frames() -> Tensor:
    """Six real frames of the small scale's size (72 x 128): windows of matplotlib's sample photo."""
    photo = torch.from_numpy(np.ascontiguousarray(iio.imread(matplotlib.cbook.get_sample_data("grace_hopper.jpg"))))
    windows = torch.stack([photo[top:top + 288] for top in range(0, 312, 62)]).permute(0, 3, 1, 2).float()
    small = F.interpolate(windows, size=(72, 128), mode="bilinear", antialias=True)
    return small.round().clamp(0, 255).to(torch.uint8).permute(0, 2, 3, 1)


@pytest.fixture(scope="module")
def backbone() -> EfficientNetLite0Features:
    """The default read-out: stride-16 map of the cropped frame enlarged 1.6x, ``[grid, max]``, 3 x 4."""
    return lite0()


# --------------------------------------------------------------------------- the layout contract


def cell_means(maps: Tensor, grid: tuple[int, int]) -> Tensor:
    """``[N, C, h, w]`` -> ``[N, rows * cols, C]``: each cell's average, cells row-major, with the
    cell bounds of adaptive average pooling (cell i spans floor(i h / rows) to ceil((i + 1) h / rows))."""
    (rows, cols), (h, w) = grid, maps.shape[-2:]
    return torch.stack([maps[:, :, r * h // rows:-(-(r + 1) * h // rows), c * w // cols:-(-(c + 1) * w // cols)].mean(dim=(2, 3))
                        for r in range(rows) for c in range(cols)], dim=1)


@pytest.mark.parametrize("layers, pool, grid", [
    (["stride16"], ["grid", "max"], [3, 4]),             # the default read-out (a 5 x 9 map: cells overlap)
    (["stride16", "stride32"], ["avg", "grid"], [2, 3]),  # two maps: their channels concatenated per cell
])
@pytest.mark.long
def test_spatial_tokens_are_the_maps_averaged_over_each_grid_cell(frames: Tensor, layers: list[str], pool: list[str],
                                                                  grid: list[int]) -> None:
    backbone = lite0(layers=layers, pool=pool, grid=grid)
    features, maps = backbone(frames), backbone.feature_maps(frames)
    tokens = torch.cat([cell_means(maps[layer], backbone.grid) for layer in layers], dim=-1)
    assert torch.allclose(backbone.spatial_tokens(features), tokens, atol=1e-5)
    pooled = {"avg": lambda m: m.mean(dim=(2, 3)), "max": lambda m: m.amax(dim=(2, 3))}
    global_pool = next(p for p in pool if p != "grid")
    assert torch.allclose(backbone.global_features(features),
                          torch.cat([pooled[global_pool](maps[layer]) for layer in layers], dim=-1), atol=1e-5)
    segments = backbone.layout()
    assert [(s.layer, s.pool) for s in segments] == [(layer, p) for layer in layers for p in pool]
    assert segments[0].start == 0 and segments[-1].stop == backbone.feature_size
    assert all(a.stop == b.start for a, b in zip(segments, segments[1:]))


def test_cell_boxes_divide_the_crop_and_readouts_without_a_grid_are_refused(backbone: EfficientNetLite0Features) -> None:
    boxes = backbone.cell_boxes()  # crop [0.3, 1.0, 0.15, 0.85], grid 3 x 4
    assert boxes.shape == (12, 4)
    assert torch.allclose(boxes[0], torch.tensor([0.3, 0.3 + 0.7 / 3, 0.15, 0.15 + 0.7 / 4], dtype=torch.float64))
    assert torch.allclose(boxes[6], torch.tensor([0.3 + 0.7 / 3, 0.3 + 1.4 / 3, 0.5, 0.675], dtype=torch.float64))  # row 1, col 2
    assert torch.allclose(boxes[-1, [1, 3]], torch.tensor([1.0, 0.85], dtype=torch.float64))
    with pytest.raises(ValueError, match=r"features of 100 values per frame do not fit .*\(1456 values\)"):
        backbone.spatial_tokens(torch.zeros(2, 100))
    no_grid = lite0(pool=["avg", "max"])
    fix = r"pool=\['avg', 'max'\] has no spatial \(grid\) segment to read: add grid to model\.encoders\.vision\.backbone\.pool"
    with pytest.raises(ValueError, match=fix):
        no_grid.spatial_tokens(torch.zeros(2, no_grid.feature_size))
    with pytest.raises(ValueError, match=fix):
        attention_encoder(no_grid)
    with pytest.raises(ValueError, match=r"pool=\['grid'\] has no global \(avg, max\) segment.*add avg or max to"):
        attention_encoder(lite0(pool=["grid"]), use_global=True)
    with pytest.raises(ValueError, match=r"query_from=\['joints', 'vision'\]: choose one or more of \['joints', 'language'\]"):
        attention_encoder(backbone, query_from=["joints", "vision"])
    with pytest.raises(ValueError, match="d_attention=30 must be a positive multiple of heads=4"):
        attention_encoder(backbone, d_attention=30, heads=4)


# --------------------------------------------------------------------------- the encoder


def test_attention_encoder_is_per_frame_readable_and_trained_everywhere(frames: Tensor,
                                                                        backbone: EfficientNetLite0Features) -> None:
    encoder = attention_encoder(backbone, query_from=["joints", "language"], use_global=True).eval()
    assert encoder.in_keys == ("vision_features", JOINTS, WORD_INPUT, SLOT_MASK) and encoder.out_features == 32
    features = backbone(frames).half().reshape(2, 3, -1)  # as the cache holds them
    joints = 40 * torch.randn(2, 3, 6)
    words = torch.randint(-1, len(VOCABULARY), (2, 3))
    slots = torch.rand(2, 3, 3) < 0.5
    out = encoder(features, joints, words, slots)
    assert out.shape == (2, 3, 32)
    attention = encoder.last_attention
    assert attention.shape == (2, 3, 2, 12) and not attention.requires_grad  # [B, T, heads, cells]
    assert torch.allclose(attention.sum(dim=-1), torch.ones(2, 3, 2))
    per_frame = [encoder(features[:, t:t + 1], joints[:, t:t + 1], words[:, t:t + 1], slots[:, t:t + 1]) for t in range(3)]
    assert torch.allclose(torch.cat(per_frame, dim=1), out, atol=1e-6)
    assert torch.allclose(encoder.last_attention, attention[:, 2:], atol=1e-6)
    out.square().sum().backward()
    assert all(p.grad is not None and p.grad.abs().sum() > 0 for p in encoder.parameters())


CELLS, CLASSES = 12, 4


def scenes(n: int, generator: torch.Generator, prototypes: Tensor, arm_at: Tensor) -> tuple[Tensor, Tensor, Tensor, Tensor]:
    """``n`` fabricated frames of the binding problem, as grid tokens ``[n, cells, C]``: the
    target's class prototype in one cell, a distractor of another class in another, noise
    everywhere; the joints say (noisily) which cell the arm reaches. Returns tokens, joints
    (degrees), the target cell and its class."""
    target = torch.randint(CELLS, (n,), generator=generator)
    distractor = (target + torch.randint(1, CELLS, (n,), generator=generator)) % CELLS
    label = torch.randint(CLASSES, (n,), generator=generator)
    other = (label + torch.randint(1, CLASSES, (n,), generator=generator)) % CLASSES  # never the target's class
    tokens = 2.0 * torch.randn(n, CELLS, prototypes.shape[1], generator=generator)
    tokens[torch.arange(n), target] += prototypes[label]
    tokens[torch.arange(n), distractor] += prototypes[other]
    return tokens, arm_at[target] + torch.randn(n, 6, generator=generator), target, label


def as_features(tokens: Tensor, backbone: FrozenBackbone) -> Tensor:
    """Tokens ``[n, cells, C]`` of a one-layer read-out -> its ``[n, 1, feature_size]`` features,
    written as ``layout()`` says (grid channel-major; avg and max over the cells)."""
    parts = {"grid": lambda: tokens.transpose(1, 2).flatten(1), "avg": lambda: tokens.mean(dim=1),
             "max": lambda: tokens.amax(dim=1)}
    return torch.cat([parts[s.pool]() for s in backbone.layout()], dim=1)[:, None]


def train_to_read_the_target(encoder: nn.Module, read: nn.Module, backbone: FrozenBackbone,
                             steps: int) -> tuple[float, Tensor]:
    """Adam on fabricated scenes (seeded, the same for every read-out); returns the accuracy at
    naming the target's class on fresh ones, and their target cells."""
    generator = torch.Generator().manual_seed(1)
    prototypes = torch.randn(CLASSES, backbone.layout()[0].channels, generator=generator)
    limits = torch.tensor(JOINT_LIMITS_DEG)
    arm_at = limits[:, 0] + (limits[:, 1] - limits[:, 0]) * torch.rand(CELLS, 6, generator=generator)
    optimizer = torch.optim.Adam([*encoder.parameters(), *read.parameters()], lr=1e-2)
    for _ in range(steps):
        tokens, joints, _, label = scenes(128, generator, prototypes, arm_at)
        loss = F.cross_entropy(read(encoder(as_features(tokens, backbone), joints[:, None]))[:, 0], label)
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
    tokens, joints, target, label = scenes(1000, generator, prototypes, arm_at)
    with torch.no_grad():
        accuracy = (read(encoder.eval()(as_features(tokens, backbone), joints[:, None]))[:, 0].argmax(-1) == label).float().mean()
    return float(accuracy), target


class JointsBeside(nn.Module):
    """A pooled read-out given the joints too (the same information as the attention's query)."""

    def __init__(self, vision: FrozenVisionEncoder) -> None:
        super().__init__()
        self.vision, self.joints = vision, JointEncoder()

    def forward(self, features: Tensor, joints: Tensor) -> Tensor:
        return torch.cat([self.vision(features), self.joints(joints)], dim=-1)


@pytest.fixture
def one_thread() -> Iterator[None]:
    """Tiny tensors, many steps: one thread is several times faster than threads that wait on each other."""
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)


@pytest.mark.long
@pytest.mark.usefixtures("one_thread")
def test_attention_binds_to_the_cell_the_joints_point_at_where_pooling_cannot(backbone: EfficientNetLite0Features) -> None:
    encoder = attention_encoder(backbone, dropout=0.0, d_attention=32, heads=1)
    accuracy, target = train_to_read_the_target(encoder, nn.Linear(32, CLASSES), backbone, steps=500)
    assert accuracy > 0.9
    assert encoder.last_attention[:, 0, 0][torch.arange(len(target)), target].mean() > 0.8  # it reads the target's cell
    # The global average of the same cells holds both objects: at best a coin flip between them
    # (chance is 1/4; reading which two are there gives 1/2), however long it trains.
    pooled = lite0(pool="avg")
    vision = FrozenVisionEncoder(**{**config_arguments("model.encoders.vision", "arch=lstm", without=("backbone",)),
                                    "backbone": pooled, "dropout": 0.0})
    baseline, _ = train_to_read_the_target(JointsBeside(vision), nn.Linear(32 + 6, CLASSES), pooled, steps=500)
    assert baseline < 0.6


# --------------------------------------------------------------------------- the config


def test_config_builds_a_network_that_runs_free_with_attention() -> None:
    """``model/encoders/vision=spatial_attention`` reads the default's cache; with language in the
    query it is a feedback encoder, stepped frame by frame when free-running."""
    cfg = composed(ATTENTION, "model.encoders.vision.query_from=[joints,language]")
    assert cfg.model.encoders.vision.backbone == composed("arch=lstm").model.encoders.vision.backbone  # the same cached features
    model = instantiate(cfg.model).eval()
    vision = model.encoders["vision"]
    assert isinstance(vision, SpatialAttentionEncoder) and list(model.cached_features()) == ["vision_features"]
    assert model.batch_keys[:2] == ["vision_features", JOINTS]
    batch = synthetic_data(4)
    batch["vision_features"] = torch.randn(4, 10, vision.backbone.feature_size).half()
    with torch.no_grad():
        assert model(batch, "free_running").shape == (4, 10, len(VOCABULARY))
        assert vision.last_attention.shape == (4, 1, 2, 12)  # stepped: the last frame's
        model(batch, "teacher_forced")
    assert vision.last_attention.shape == (4, 10, 2, 12)

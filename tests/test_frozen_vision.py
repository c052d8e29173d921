"""Frozen pretrained vision: weights that load offline and are really ImageNet's, read-out
sizes the fusion network relies on, and the per-split feature cache (reused, resumed,
invalidated, refused when corrupted)."""

from __future__ import annotations

import sys
from pathlib import Path

import imageio.v3 as iio
import matplotlib.cbook
import numpy as np
import pytest
import torch
import torchvision
from torch import Tensor, nn

from mmlang.data.conditions import TRAIN, Condition
from mmlang.data.features import cache_directory, compute_features, load_features
from mmlang.data.generate import generate
from helpers import config_arguments
from mmlang.data.storage import DATA_DIR, DatasetError, SplitSpec, open_split, world_from_config
from mmlang.keys import SPLIT_KEYS
from mmlang.models import FusionNetwork
from mmlang.models.encoders import (
    EfficientNetLite0Features,
    FrozenVisionEncoder,
    JointEncoder,
    LanguageEncoder,
    ResNet18Features,
    VGG16Features,
    WeightsUnavailableError,
)
from mmlang.models.encoders.efficientnet_lite import efficientnet_lite0_weights_file, load_efficientnet_lite0

MILITARY_UNIFORM = 652  # ImageNet class of matplotlib's sample photo of Grace Hopper in uniform


def lite0(**changes: object) -> EfficientNetLite0Features:
    """The default experiment's EfficientNet-Lite0 backbone (conf/model/encoders/vision), but for ``changes``."""
    return EfficientNetLite0Features(**{**config_arguments("model.encoders.vision.backbone"), **changes})


def torchvision_backbone(name: str, **changes: object) -> dict[str, object]:
    """The arguments of ``model/encoders/vision=<name>``'s backbone, but for ``changes``."""
    return {**config_arguments("model.encoders.vision.backbone", f"model/encoders/vision={name}"), **changes}


def random_state_file(directory: Path, arch: str, prefix: str = "") -> Path:
    """A torchvision ``arch`` state dict with random weights (only the keys under ``prefix``):
    the local-file loading path."""
    path = directory / f"{arch}_random.pth"
    state = torchvision.models.get_model(arch, weights=None).state_dict()
    torch.save({k: v for k, v in state.items() if k.startswith(prefix)}, path)
    return path


@pytest.fixture(scope="module")
def weight_files(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    directory = tmp_path_factory.mktemp("weights")
    return {"vgg16": random_state_file(directory, "vgg16", "features."),  # VGG-16 reads only these
            "resnet18": random_state_file(directory, "resnet18")}


def six_episodes() -> SplitSpec:
    """Six tiny episodes of the tabletop."""
    condition = Condition(name="frozen", actions=["pushed left", "picked up"], visible_objects=1,
                          colours={"banana": ["yellow"], "ring": ["red"]})
    return SplitSpec(condition, TRAIN, 6, 0, world_from_config(64, 36))


@pytest.fixture(scope="module")
def split_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A real generated split (``six_episodes``), its features not cached while it was made."""
    return generate(six_episodes(), tmp_path_factory.mktemp("data"), progress=False)


@pytest.mark.long
def test_efficientnet_lite0_is_imagenets_and_loads_offline() -> None:
    """The packaged weights, mapped onto timm's network, recognise a photo: no hub, no random net."""
    model = load_efficientnet_lite0()
    photo = iio.imread(matplotlib.cbook.get_sample_data("grace_hopper.jpg"))
    image = torch.from_numpy(np.ascontiguousarray(photo)).permute(2, 0, 1).float().div(255)
    image = nn.functional.interpolate(image[None], size=(224, 224), mode="bilinear", antialias=True)
    with torch.no_grad():
        probabilities = model((image - 0.5) / 0.5).softmax(dim=1)[0]
    assert int(probabilities.argmax()) == MILITARY_UNIFORM and probabilities.max() > 0.3
    assert efficientnet_lite0_weights_file().name == "efficientnet-lite0-57934424.pth"


@pytest.mark.parametrize("layers, pool, grid, size", [
    (["stride16"], "avg", [1, 1], 112),
    (["final"], "max", [1, 1], 1280),
    (["stride16", "final"], ["avg", "max"], [1, 1], 2 * (112 + 1280)),
    (["stride16"], ["grid", "max"], [3, 4], 112 * 13),
    (["stride32"], "grid", [2, 3], 320 * 6),
])
@pytest.mark.long
def test_efficientnet_read_outs_have_the_sizes_the_fusion_expects(layers: list[str], pool: str | list[str], grid: list[int],
                                                                   size: int) -> None:
    backbone = lite0(layers=layers, pool=pool, grid=grid)
    frames = torch.randint(0, 256, (2, 3, 36, 64, 3), dtype=torch.uint8)
    assert backbone.feature_size == size and backbone(frames).shape == (2, 3, size)
    vision = FrozenVisionEncoder(**{**config_arguments("model.encoders.vision", "arch=lstm", without=("backbone",)),
                                    "backbone": backbone, "out_features": 16})
    model = FusionNetwork(**{**config_arguments("model", "arch=lstm", without=("encoders",)),
                          "encoders": {"vision": vision, "joints": JointEncoder(), "language": LanguageEncoder()}})
    assert model.in_features == 16 + 6 + 24
    assert not any(k.startswith("encoders.vision.backbone") for k in model.state_dict())  # frozen: not checkpointed
    assert all(p.requires_grad for p in model.encoders["vision"].head.parameters())


def test_input_scale_enlarges_frames_before_the_network() -> None:
    small = lite0(pool="avg", input_scale=1.0)
    enlarged = lite0(pool="avg", input_scale=2.0)
    frames = torch.randint(0, 256, (1, 36, 64, 3), dtype=torch.uint8)
    assert small.fingerprint != enlarged.fingerprint
    assert not torch.allclose(small(frames), enlarged(frames))


def test_crop_keeps_the_table_part_of_the_frame_before_the_network() -> None:
    whole, cropped = lite0(crop=None, input_scale=1.0), lite0(crop=[0.25, 1.0, 0.25, 0.75], input_scale=1.0)
    frames = torch.randint(0, 256, (2, 36, 64, 3), dtype=torch.uint8)
    assert torch.equal(cropped(frames), whole(frames[:, 9:36, 16:48]))  # rows 25-100 %, columns 25-75 %
    assert "crop" not in whole.fingerprint and cropped.fingerprint != whole.fingerprint  # caches made before stay valid
    with pytest.raises(ValueError, match=r"crop=\[0.5, 0.2, 0.0, 1.0\] must be \[top, bottom, left, right\]"):
        lite0(crop=[0.5, 0.2, 0.0, 1.0])


def test_torchvision_backbones_load_local_files(weight_files: dict[str, Path]) -> None:
    frames = torch.randint(0, 256, (2, 64, 64, 3), dtype=torch.uint8)
    vgg = VGG16Features(**torchvision_backbone("vgg16", weights_path=weight_files["vgg16"]))
    assert vgg.feature_size == 25088 and vgg(frames).shape == (2, 25088)  # the study's read-out
    resnet = ResNet18Features(**torchvision_backbone("resnet18", weights_path=weight_files["resnet18"],
                                                     layers=["stride16", "final"], pool=["avg", "max"]))
    assert resnet.feature_size == 2 * (256 + 512) and resnet(frames).shape == (2, 1536)
    saved = torch.load(weight_files["resnet18"], weights_only=True)
    assert torch.equal(resnet._network.conv1.weight, saved["conv1.weight"])


def test_missing_or_wrong_weights_fail_at_construction_with_the_fix(tmp_path: Path, weight_files: dict[str, Path],
                                                                    monkeypatch: pytest.MonkeyPatch) -> None:
    with pytest.raises(WeightsUnavailableError, match="is not a file"):
        lite0(weights_path=tmp_path / "missing.pth")
    with pytest.raises(WeightsUnavailableError, match="not an EfficientNet-Lite0 state dict.*missing"):
        lite0(weights_path=weight_files["resnet18"])
    with pytest.raises(WeightsUnavailableError, match="never used with random weights"):
        ResNet18Features(**torchvision_backbone("resnet18", weights=None))
    with pytest.raises(ValueError, match="unknown vgg16 weights 'IMAGENET9K'"):
        VGG16Features(**torchvision_backbone("vgg16", weights="IMAGENET9K"))
    monkeypatch.setattr(torch.hub, "get_dir", lambda: str(tmp_path / "hub"))  # nothing downloaded there

    def offline(*args: object, **kwargs: object) -> None:
        raise OSError("no network")

    monkeypatch.setattr(torchvision.models.ResNet18_Weights.IMAGENET1K_V1.__class__, "get_state_dict", offline)
    with pytest.raises(WeightsUnavailableError, match=r"resnet18-f37072fd\.pth.*checkpoints.*weights_path"):
        ResNet18Features(**torchvision_backbone("resnet18"))


class CountingExtractor:
    """A real backbone that counts its calls and can stop (like Ctrl-C) after ``stop_after``."""

    def __init__(self, backbone: EfficientNetLite0Features, stop_after: int | None = None) -> None:
        self.backbone, self.stop_after, self.calls = backbone, stop_after, 0
        self.fingerprint, self.digest, self.feature_size = backbone.fingerprint, backbone.digest, backbone.feature_size

    def __call__(self, pixels: Tensor) -> Tensor:
        if self.stop_after is not None and self.calls >= self.stop_after:
            raise KeyboardInterrupt
        self.calls += 1
        return self.backbone(pixels)


@pytest.fixture(scope="module")
def backbone() -> EfficientNetLite0Features:
    return lite0(pool="avg")


def test_feature_cache_matches_the_backbone_and_is_reused(split_dir: Path, backbone: EfficientNetLite0Features) -> None:
    counting = CountingExtractor(backbone)
    compute_features(split_dir, counting, progress=False)
    assert counting.calls == 6  # one episode per call
    split = open_split(split_dir)
    features = load_features(split_dir, backbone)
    mask = split["mask"]
    assert features.shape == (*mask.shape, 112) and features.dtype == torch.float16
    assert (features[~mask] == 0).all()
    direct = backbone(split["pixels"][0, : int(split["length"][0])]).half()
    assert torch.allclose(features[0, : int(split["length"][0])].float(), direct.float(), atol=1e-2)
    compute_features(split_dir, counting, progress=False)
    assert counting.calls == 6  # complete: nothing recomputed
    assert set(open_split(split_dir).keys()) == SPLIT_KEYS  # the split itself is never written


def cached_bytes(split_path: Path, extractor: EfficientNetLite0Features) -> bytes:
    load_features(split_path, extractor)  # finished, its checksums right
    return next((cache_directory(split_path, extractor) / DATA_DIR).glob("features*.memmap")).read_bytes()


@pytest.mark.long
def test_features_cached_while_generating_are_the_second_passes_bytes(tmp_path: Path, split_dir: Path,
                                                                       backbone: EfficientNetLite0Features) -> None:
    """Given the extractor, generation caches each episode as its worker hands it back, and no
    second pass is needed; cut off after two episodes' features, the rerun caches the episodes
    it renders and the second pass only the one left. Either way the cache is byte for byte the
    one a second pass over the finished split makes, whatever number of threads its caller
    runs PyTorch on."""
    threads = torch.get_num_threads()
    torch.set_num_threads(1 if threads > 1 else 2)
    try:
        compute_features(split_dir, backbone, progress=False)
    finally:
        torch.set_num_threads(threads)
    second_pass = cached_bytes(split_dir, backbone)
    alongside = CountingExtractor(backbone)
    path = generate(six_episodes(), tmp_path / "alongside", workers=2, progress=False, extractors=[alongside])
    assert alongside.calls == 6
    compute_features(path, alongside, progress=False)
    assert alongside.calls == 6  # nothing left for a second pass
    assert cached_bytes(path, backbone) == second_pass

    with pytest.raises(KeyboardInterrupt, match="generating train: 3 of 6 episodes are on disk"):
        generate(six_episodes(), tmp_path / "cut", progress=False, extractors=[CountingExtractor(backbone, stop_after=2)])
    resumed = CountingExtractor(backbone)
    path = generate(six_episodes(), tmp_path / "cut", progress=False, extractors=[resumed])
    assert resumed.calls == 3  # the three episodes rendered by the rerun
    compute_features(path, resumed, progress=False)
    assert resumed.calls == 4  # the one rendered before the cut, whose features were not stored
    assert cached_bytes(path, backbone) == second_pass


@pytest.mark.long
def test_interrupted_cache_resumes_to_the_same_features(tmp_path: Path, split_dir: Path,
                                                        backbone: EfficientNetLite0Features) -> None:
    other = lite0(pool="max")  # its own cache folder
    with pytest.raises(KeyboardInterrupt):
        compute_features(split_dir, CountingExtractor(other, stop_after=2), progress=False)
    with pytest.raises(DatasetError, match="incomplete"):
        load_features(split_dir, other)
    resumed = CountingExtractor(other)
    compute_features(split_dir, resumed, progress=False)
    assert resumed.calls == 4  # the two finished episodes were kept
    uninterrupted = other(open_split(split_dir)["pixels"][5, : int(open_split(split_dir)["length"][5])]).half()
    assert torch.allclose(load_features(split_dir, other)[5, : len(uninterrupted)].float(), uninterrupted.float(), atol=1e-2)


def test_changed_weights_make_a_new_cache_and_corruption_is_refused(tmp_path: Path, split_dir: Path,
                                                                    backbone: EfficientNetLite0Features) -> None:
    copy = tmp_path / "lite0-copy.pth"
    copy.write_bytes(efficientnet_lite0_weights_file().read_bytes())
    # The same weights installed elsewhere (another venv, a fresh clone) name the same caches...
    assert lite0(weights_path=copy, pool="avg").digest == backbone.digest
    # ...and changed weights, at the same path, a new one.
    state = torch.load(copy, weights_only=True)
    name = next(iter(state))
    state[name] = state[name] + 0.01
    torch.save(state, copy)
    changed = lite0(weights_path=copy, pool="avg")
    assert changed.digest != backbone.digest
    assert cache_directory(split_dir, changed) != cache_directory(split_dir, backbone)
    with pytest.raises(DatasetError, match="no feature cache"):
        load_features(split_dir, changed)
    compute_features(split_dir, changed, progress=False)
    features_file = next((cache_directory(split_dir, changed) / DATA_DIR).glob("features*.memmap"))
    data = bytearray(features_file.read_bytes())
    data[100:104] = b"\x12\x34\x56\x78"
    features_file.write_bytes(bytes(data))
    with pytest.raises(DatasetError, match="corrupted"):
        load_features(split_dir, changed)


@pytest.mark.long
def test_onnxruntime_caches_its_own_features_within_one_fp16_step_of_eager(split_dir: Path) -> None:
    """The opt-in runtime reads the default read-out out of the same rendered frames: a cache of
    its own (eager's digest, and so every existing cache, unchanged), every value within one
    fp16 step of eager's (relative 2^-10; absolute 2^-12 near zero, where both sum in float32 in
    other orders), and a frame's bytes independent of the frames beside it."""
    eager, ort = lite0(), lite0(runtime="onnxruntime")
    assert "runtime" not in eager.fingerprint and "onnxruntime" in ort.fingerprint
    assert "cpu_kernel_flags" in ort.fingerprint  # its kernels follow the CPU, not the pin
    assert cache_directory(split_dir, ort) != cache_directory(split_dir, eager)
    compute_features(split_dir, ort, progress=False)
    split = open_split(split_dir)
    cached, mask = load_features(split_dir, ort), split["mask"]
    reference = torch.stack([eager(frames) for frames in split["pixels"]]).half()
    assert torch.allclose(cached[mask].float(), reference[mask].float(), rtol=2**-10, atol=2**-12)
    assert (cached[mask] != reference[mask]).float().mean() < 0.05
    first = split["pixels"][0, : int(split["length"][0])]
    assert torch.equal(ort(first[:3]), ort(first)[:3])


def test_an_unknown_or_missing_runtime_is_refused_at_construction(monkeypatch: pytest.MonkeyPatch) -> None:
    with pytest.raises(ValueError, match=r"runtime='openvino': choose one of \['eager', 'onnxruntime'\]"):
        lite0(runtime="openvino")
    monkeypatch.setitem(sys.modules, "onnxruntime", None)  # as where the extra is not installed
    with pytest.raises(ImportError, match=r"pip install -e '\.\[runtime\]'"):
        lite0(runtime="onnxruntime")

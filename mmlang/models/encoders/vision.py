"""Vision encoders: a frozen ImageNet VGG-16 (the study's) and a small CNN for CPU-scale runs.

Frozen VGG-16 features are the same every epoch, so at study scale they are computed once per
data set and stored in it: ``VGG16Encoder(cached=True)`` reads ``vgg16_features`` instead of
``pixels``, and its ``precompute(path)`` adds that key to the memory-mapped data set stored at
``path`` (a no-op when already complete).
"""

from __future__ import annotations

from pathlib import Path

import torch
import torchvision
from tensordict import TensorDict
from torch import Tensor, nn
from torch.nn import functional as F
from torchvision.models import VGG16_Weights
from tqdm.auto import tqdm

from mmlang.models.encoders.base import Encoder

IMAGENET_MEAN = (0.485, 0.456, 0.406)
IMAGENET_STD = (0.229, 0.224, 0.225)
VGG16_FEATURES = 512 * 7 * 7


class WeightsUnavailableError(RuntimeError):
    """Pretrained weights were asked for but cannot be had; a random network is never used instead."""


def frames_to_images(pixels: Tensor, mean: Tensor, std: Tensor) -> Tensor:
    """``[..., H, W, 3]`` uint8 frames -> ``[N, 3, H, W]`` float images, normalised per channel."""
    images = pixels.reshape(-1, *pixels.shape[-3:]).permute(0, 3, 1, 2).float().div_(255)
    return (images - mean.view(1, 3, 1, 1)) / std.view(1, 3, 1, 1)


def load_vgg16_features_state(weights: str | None = "IMAGENET1K_V1", weights_path: str | Path | None = None) -> dict[str, Tensor]:
    """State dict of VGG-16's ``features`` part: from ``weights_path`` if given (a torchvision
    ``vgg16`` state dict, e.g. ``vgg16-397923af.pth``), else torchvision's ``weights`` (downloaded
    once into torch hub's checkpoint directory, read from there afterwards)."""
    if weights_path is not None:
        path = Path(weights_path).expanduser()
        if not path.is_file():
            raise WeightsUnavailableError(f"VGG-16 weights_path={str(path)!r} is not a file; pass the path of a torchvision vgg16 state_dict (.pth).")
        state = torch.load(path, map_location="cpu", weights_only=True)
    elif weights is not None:
        try:
            enum = VGG16_Weights[weights]
        except KeyError:
            raise ValueError(f"unknown VGG-16 weights {weights!r}; valid: {', '.join(w.name for w in VGG16_Weights)}") from None
        try:
            state = enum.get_state_dict(progress=True)
        except (OSError, RuntimeError) as error:  # no network (URLError is an OSError), or a broken file
            checkpoints = Path(torch.hub.get_dir()) / "checkpoints"
            raise WeightsUnavailableError(
                f"could not get the VGG-16 {weights} weights ({error}). Without network, copy "
                f"{enum.url.rsplit('/', 1)[-1]} (from {enum.url}) into {checkpoints}/, or pass "
                "weights_path=<a vgg16 state_dict .pth> (Hydra: model.encoders.vision.weights_path=...)."
            ) from error
    else:
        raise WeightsUnavailableError("VGG-16 needs pretrained weights: give weights='IMAGENET1K_V1' or weights_path=...; it is never used with random weights.")
    features = {key.removeprefix("features."): value for key, value in state.items() if key.startswith("features.")}
    if not features:
        raise WeightsUnavailableError(f"the VGG-16 state dict has no 'features.*' entries (keys start with {sorted(state)[:3]}); expected a torchvision vgg16 state_dict.")
    return features


class VGG16Backbone(nn.Module):
    """Frozen VGG-16 ``features`` + adaptive average pool + flatten: 25088 values per image.

    Images keep their size (398x224 in the study); the adaptive pool makes 7x7 of any size.
    Always in eval mode and without gradients; frames go through in chunks of ``chunk_size``
    to bound activation memory.
    """

    def __init__(self, weights: str | None = "IMAGENET1K_V1", weights_path: str | Path | None = None, chunk_size: int = 64) -> None:
        super().__init__()
        state = load_vgg16_features_state(weights, weights_path)
        with torch.device("meta"):  # skip the random init of 138 M parameters about to be replaced
            vgg = torchvision.models.vgg16(weights=None)
        self.features = vgg.features.to_empty(device="cpu")
        self.features.load_state_dict(state)
        self.pool = nn.Sequential(nn.AdaptiveAvgPool2d((7, 7)), nn.Flatten())
        self.requires_grad_(False)
        self.register_buffer("mean", torch.tensor(IMAGENET_MEAN), persistent=False)
        self.register_buffer("std", torch.tensor(IMAGENET_STD), persistent=False)
        self.chunk_size = chunk_size
        self.eval()

    def train(self, mode: bool = True) -> VGG16Backbone:
        """Stays in eval mode: the backbone is frozen."""
        return super().train(False)

    @torch.no_grad()
    def forward(self, pixels: Tensor) -> Tensor:
        """``[..., H, W, 3]`` uint8 frames -> ``[..., 25088]`` float32 features."""
        images = frames_to_images(pixels, self.mean, self.std)
        out = torch.cat([self.pool(self.features(chunk)) for chunk in images.split(self.chunk_size)])
        return out.reshape(*pixels.shape[:-3], VGG16_FEATURES)


def weights_fingerprint(weights: str | None, weights_path: str | Path | None) -> str:
    """What identifies the backbone's weights: a cache made with other weights is stale."""
    if weights_path is not None:
        path = Path(weights_path).expanduser().resolve()
        if not path.is_file():
            raise WeightsUnavailableError(f"VGG-16 weights_path={str(path)!r} is not a file; pass the path of a torchvision vgg16 state_dict (.pth).")
        return f"file:{path}:{path.stat().st_size}:{int(path.stat().st_mtime)}"
    if weights is None:
        raise WeightsUnavailableError("VGG-16 needs pretrained weights: give weights='IMAGENET1K_V1' or weights_path=...; it is never used with random weights.")
    return f"torchvision:{weights}"


def cache_complete(path: str | Path, key: str, fingerprint: str = "") -> bool:
    """Whether the memory-mapped data set at ``path`` holds a finished feature cache ``key``
    computed with the weights ``fingerprint``."""
    path = Path(path)
    marker = path / f"{key}.complete"
    return marker.exists() and marker.read_text() == fingerprint and key in TensorDict.load_memmap(path).keys()


def cache_vgg16_features(
    path: str | Path,
    backbone: VGG16Backbone,
    key: str = "vgg16_features",
    dtype: torch.dtype = torch.float16,
    batch_size: int = 64,
    device: torch.device | str | None = None,
    pixels_key: str = "pixels",
    mask_key: str = "mask",
    fingerprint: str = "",
) -> None:
    """Compute the backbone's features of every valid frame of the memory-mapped data set at
    ``path`` (a ``TensorDict.memmap_`` directory) and add them to it as ``key`` ``[N, T, 25088]``,
    a memory-mapped file next to the frames.

    Padding frames (``mask`` False) stay zero. A ``<key>.complete`` file marks a finished cache,
    which is kept; an unfinished one is recomputed. Run it in one process before data loaders
    open the data set (``TensorDict.load_memmap(path)`` then sees the new key).
    """
    path = Path(path)
    if cache_complete(path, key, fingerprint):
        return
    (path / f"{key}.complete").unlink(missing_ok=True)
    data = TensorDict.load_memmap(path).memmap_(path)  # memory-mapped mode (no copy), so it can grow
    n, t = data[pixels_key].shape[:2]
    out = data[key] if key in data.keys() else data.make_memmap(key, (n, t, VGG16_FEATURES), dtype=dtype)
    device = torch.device(device or ("cuda" if torch.cuda.is_available() else "cpu"))
    backbone = backbone.to(device)
    mask = data[mask_key] if mask_key in data.keys() else torch.ones(n, t, dtype=torch.bool)
    per_step = max(1, batch_size // t)
    with tqdm(total=int(mask.sum()), desc=f"{key} of {path}", unit="frame") as progress:
        for start in range(0, n, per_step):
            valid = mask[start : start + per_step]
            frames = data[pixels_key][start : start + per_step][valid]
            out[start : start + per_step][valid] = backbone(frames.to(device)).to("cpu", dtype)
            progress.update(len(frames))
    (path / f"{key}.complete").write_text(fingerprint)


class VGG16Encoder(Encoder):
    """The study's vision path: frozen VGG-16 (25088) -> Linear to ``out_features`` -> dropout.

    ``cached=False`` runs the backbone on ``pixels`` each step (fine on a GPU or for small
    runs). ``cached=True`` reads precomputed ``features_key`` and holds no backbone; call
    ``precompute(path)`` on each memory-mapped data set first, which loads the weights then.
    """

    def __init__(
        self,
        out_features: int = 32,
        dropout: float = 0.5,
        weights: str | None = "IMAGENET1K_V1",
        weights_path: str | Path | None = None,
        cached: bool = False,
        pixels_key: str = "pixels",
        features_key: str = "vgg16_features",
        cache_dtype: str = "float16",
        batch_size: int = 64,
    ) -> None:
        super().__init__(in_keys=(features_key if cached else pixels_key,), out_features=out_features)
        self.weights, self.weights_path = weights, weights_path
        self.cached, self.pixels_key, self.features_key = cached, pixels_key, features_key
        self.cache_dtype, self.batch_size = getattr(torch, cache_dtype), batch_size
        self.fingerprint = weights_fingerprint(weights, weights_path)
        if cached and weights_path is None:
            load_vgg16_features_state(weights)  # fail now, not after data generation, when weights cannot be had
        self.backbone = None if cached else VGG16Backbone(weights, weights_path, chunk_size=batch_size)
        self.head = nn.Sequential(nn.Linear(VGG16_FEATURES, out_features), nn.Dropout(dropout))

    def forward(self, x: Tensor) -> Tensor:
        features = x if self.backbone is None else self.backbone(x)
        return self.head(features.to(self.head[0].weight.dtype))

    def precompute(self, path: str | Path) -> None:
        """With ``cached=True``: add ``features_key`` to the data set at ``path`` unless complete
        (weights are loaded only when there is something to compute)."""
        if not self.cached or cache_complete(path, self.features_key, self.fingerprint):
            return
        backbone = VGG16Backbone(self.weights, self.weights_path, chunk_size=self.batch_size)
        cache_vgg16_features(path, backbone, self.features_key, self.cache_dtype, self.batch_size,
                             pixels_key=self.pixels_key, fingerprint=self.fingerprint)


def random_shift(images: Tensor, max_shift: int) -> Tensor:
    """Shift each sequence of ``[B, T, 3, H, W]`` images by its own random (dx, dy) of at most
    ``max_shift`` pixels (edges replicated): the same shift for all frames of an episode, so
    motion within it is untouched."""
    b, t, c, h, w = images.shape
    padded = F.pad(images.reshape(b, t * c, h, w), (max_shift,) * 4, mode="replicate")
    offsets = torch.randint(0, 2 * max_shift + 1, (b, 2)).tolist()
    shifted = [padded[i, :, dy:dy + h, dx:dx + w] for i, (dx, dy) in enumerate(offsets)]
    return torch.stack(shifted).reshape(b, t, c, h, w)


POOLS = {"avg": nn.AdaptiveAvgPool2d, "max": nn.AdaptiveMaxPool2d}


class ConvEncoder(Encoder):
    """A small CNN trained end to end, for CPU-scale runs: strided 3x3 convolutions + ReLU,
    adaptive ``pool`` ("avg" or "max") to ``pool_size`` (any input size works), Linear to
    ``out_features``, dropout. Same output contract as ``VGG16Encoder``.

    Trained from scratch on a few hundred episodes, it learns object shapes slowly;
    ``max_shift`` > 0 shifts each training episode's frames by up to that many pixels
    (a random-shift augmentation; never at evaluation).
    """

    def __init__(
        self,
        out_features: int = 32,
        dropout: float = 0.5,
        channels: tuple[int, ...] | list[int] = (16, 32, 64, 64),
        pool_size: tuple[int, int] | list[int] = (3, 4),
        pool: str = "avg",
        max_shift: int = 0,
        pixels_key: str = "pixels",
    ) -> None:
        super().__init__(in_keys=(pixels_key,), out_features=out_features)
        if max_shift < 0:
            raise ValueError(f"max_shift must be >= 0 pixels, got {max_shift}")
        if pool not in POOLS:
            raise ValueError(f"pool={pool!r} is not one of {sorted(POOLS)}")
        self.max_shift = max_shift
        layers: list[nn.Module] = []
        for c_in, c_out in zip((3, *channels[:-1]), channels):
            layers += [nn.Conv2d(c_in, c_out, kernel_size=3, stride=2, padding=1), nn.ReLU(inplace=True)]
        rows, cols = pool_size
        self.net = nn.Sequential(
            *layers,
            POOLS[pool]((rows, cols)),
            nn.Flatten(),
            nn.Linear(channels[-1] * rows * cols, out_features),
            nn.Dropout(dropout),
        )
        self.register_buffer("mean", torch.tensor(IMAGENET_MEAN), persistent=False)
        self.register_buffer("std", torch.tensor(IMAGENET_STD), persistent=False)

    def forward(self, pixels: Tensor) -> Tensor:
        images = frames_to_images(pixels, self.mean, self.std)
        if self.training and self.max_shift:
            episodes = pixels.shape[0] if pixels.dim() > 3 else 1
            images = random_shift(images.reshape(episodes, -1, *images.shape[1:]), self.max_shift).flatten(0, 1)
        out = self.net(images)
        return out.reshape(*pixels.shape[:-3], self.out_features)

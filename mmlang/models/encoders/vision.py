"""A small CNN trained end to end: the vision encoder needing no pretrained weights. What every
vision encoder shares is in ``images.py``; frozen pretrained backbones are in ``backbones.py``
and their read-outs in ``frozen.py`` and ``attention.py``."""

from __future__ import annotations

import torch
from torch import Tensor, nn
from torch.nn import functional as F

from mmlang.keys import PIXELS
from mmlang.models.encoders.base import Encoder
from mmlang.models.encoders.images import IMAGENET_MEAN, IMAGENET_STD, frames_to_images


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
    ``out_features``, dropout. Same output contract as ``FrozenVisionEncoder``.

    Trained from scratch on a few hundred episodes, it learns object shapes slowly;
    ``max_shift`` > 0 shifts each training episode's frames by up to that many pixels
    (a random-shift augmentation; never at evaluation).
    """

    def __init__(
        self,
        out_features: int,
        dropout: float,
        channels: tuple[int, ...] | list[int],
        pool_size: tuple[int, int] | list[int],
        pool: str,
        max_shift: int,
        pixels_key: str = PIXELS,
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

"""What every vision encoder shares: ImageNet's normalisation, uint8 frames to network images,
and the error for pretrained weights that cannot be had."""

from __future__ import annotations

from torch import Tensor

IMAGENET_MEAN = (0.485, 0.456, 0.406)
IMAGENET_STD = (0.229, 0.224, 0.225)


class WeightsUnavailableError(RuntimeError):
    """Pretrained weights were asked for but cannot be had; a random network is never used instead."""


def frames_to_images(pixels: Tensor, mean: Tensor, std: Tensor) -> Tensor:
    """``[..., H, W, 3]`` uint8 frames -> ``[N, 3, H, W]`` float images, normalised per channel."""
    images = pixels.reshape(-1, *pixels.shape[-3:]).permute(0, 3, 1, 2).float().div_(255)
    return (images - mean.view(1, 3, 1, 1)) / std.view(1, 3, 1, 1)

"""Where frozen backbones' pretrained weights come from, and what identifies them.

A weights file is identified by a digest of its bytes (``file_identity``), so the same weights
installed anywhere name the same feature caches and changed weights never reuse one.
torchvision's weights come by their published name (``torchvision_state``) or from a local file.
Weights are never random: whatever cannot be had raises ``WeightsUnavailableError``, naming the fix.
"""

from __future__ import annotations

import functools
import hashlib
from pathlib import Path
from typing import Any

import torch
import torchvision
from torch import Tensor

from mmlang.models.encoders.images import WeightsUnavailableError


def file_identity(path: str | Path) -> str:
    """A weights file's identity: a digest of its bytes, so the same weights installed anywhere
    (another virtual environment, a fresh clone) name the same feature caches, and changed
    weights never reuse a cache."""
    path = Path(path).expanduser().resolve()
    if not path.is_file():
        raise WeightsUnavailableError(f"weights_path={str(path)!r} is not a file; pass the path of the network's state_dict (.pth).")
    stat = path.stat()
    return f"file:blake2b:{_content_digest(str(path), stat.st_size, stat.st_mtime_ns)}"


@functools.cache
def _content_digest(path: str, size: int, mtime_ns: int) -> str:
    """Digest of a file's bytes, read once per process for a given size and modification time
    (VGG-16's 528 MB take about a second)."""
    with open(path, "rb") as f:
        return hashlib.file_digest(f, lambda: hashlib.blake2b(digest_size=12)).hexdigest()


def torchvision_state(arch: str, weights: str | None, weights_path: str | Path | None) -> dict[str, Tensor]:
    """A torchvision model's ImageNet state dict: from ``weights_path`` if given, else torchvision's
    ``weights`` enum (downloaded once into torch hub's checkpoint folder, read from there after)."""
    if weights_path is not None:
        file_identity(weights_path)
        return torch.load(Path(weights_path).expanduser(), map_location="cpu", weights_only=True)
    enum = _weights_enum(arch, weights)
    try:
        return enum.get_state_dict(progress=True)
    except (OSError, RuntimeError) as error:  # no network (URLError is an OSError), or a broken file
        checkpoints = Path(torch.hub.get_dir()) / "checkpoints"
        raise WeightsUnavailableError(
            f"could not get the {arch} {weights} weights ({error}). Without network, copy "
            f"{enum.url.rsplit('/', 1)[-1]} (from {enum.url}) into {checkpoints}/, or pass "
            "weights_path=<a state_dict .pth> (Hydra: model.encoders.vision.backbone.weights_path=...)."
        ) from error


def _weights_enum(arch: str, weights: str | None) -> Any:
    enums = torchvision.models.get_model_weights(arch)
    if weights is None:
        raise WeightsUnavailableError(f"{arch} needs pretrained weights: give weights={enums.DEFAULT.name!r} or "
                                      "weights_path=...; a frozen backbone is never used with random weights.")
    try:
        return enums[weights]
    except KeyError:
        raise ValueError(f"unknown {arch} weights {weights!r}; valid: {', '.join(w.name for w in enums)}") from None

"""The contract every encoder of the fusion network keeps."""

from __future__ import annotations

from typing import Any

from torch import nn


class Encoder(nn.Module):
    """One modality's encoder: reads ``in_keys`` of the batch, gives ``out_features`` per frame.

    ``forward(*inputs)`` takes the batch entries named by ``in_keys``, in that order, each
    ``[B, T, ...]``, and returns ``[B, T, out_features]``. Declaring both lets the fusion
    network compute its input size from whichever encoders a config lists. It must treat
    frames independently (the recurrent core carries time), so a ``T = 1`` slice works too.
    """

    in_keys: tuple[str, ...]
    out_features: int

    def __init__(self, in_keys: tuple[str, ...] | list[str], out_features: int) -> None:
        super().__init__()
        self.in_keys = tuple(in_keys)
        self.out_features = out_features

    def cached_features(self) -> dict[str, Any]:
        """Batch keys this encoder reads that the data side computes once per data set, with
        the extractor that computes each (see ``mmlang.data.features``); by default none."""
        return {}

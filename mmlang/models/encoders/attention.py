"""Attention over the image's grid cells, queried by the arm: a vision read-out that can bind.

With two objects on the table (the study's V2), a read-out that pools the whole image (the
global max, or one Linear over all cells) mixes the acted-on object with the distractor, and
the network learns the training episodes instead of which object is meant. The acted-on object
is the one the arm approaches, and where the arm is follows from its joint angles: here a query
made from the joints (and, if configured, the words heard) picks the grid cells to read.

The cells are the ``grid`` segments of the cached frozen features (``FrozenBackbone.layout``),
so the default read-out's cache (``efficientnet_lite0.yaml``: stride-16 map, 3x4 grid) is
reused as it is.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import torch
from torch import Tensor, nn

from mmlang.keys import PIXELS
from mmlang.models.encoders.backbones import FrozenBackbone
from mmlang.models.encoders.base import Encoder
from mmlang.models.encoders.frozen import FrozenFeaturesEncoder
from mmlang.models.encoders.joints import JointEncoder
from mmlang.models.encoders.language import LanguageEncoder

#: What a query can be made from: each an encoder of its own batch keys, without learned weights.
QUERY_SOURCES: dict[str, type[Encoder]] = {"joints": JointEncoder, "language": LanguageEncoder}


class SpatialAttentionEncoder(FrozenFeaturesEncoder):
    """Frozen features' grid cells, attended by a query from the joints (and the words): per
    frame, ``[..., feature_size]`` (plus the query sources' inputs) -> ``[..., out_features]``.

    Each of the rows x cols cell tokens (``FrozenBackbone.spatial_tokens``) is projected to
    ``d_attention`` and given a learned embedding of its cell; the query is an MLP (``d_attention``
    wide) on the ``query_from`` sources: ``joints`` (scaled as ``JointEncoder`` scales them) and
    ``language`` (``LanguageEncoder``'s previous word and mask neurons, which makes this a
    feedback encoder that free-running steps frame by frame). Each of ``heads`` heads takes its
    own d_attention / heads dimensions of the query and the tokens (keys and values alike),
    weighs the cells by a softmax of query . token / sqrt(d_attention / heads) and reads their
    weighted sum; the heads' reads (with ``use_global``, plus the projected ``avg``/``max``
    segments, which mix all objects) go through Linear to ``out_features`` and dropout.

    ``last_attention`` holds the last forward pass's weights, detached, ``[..., heads, cells]``
    (``[B, T, heads, rows * cols]`` for a batch), summing to 1 over the cells. Cell
    ``k = row * cols + col`` covers the frame region ``backbone.cell_boxes()[k]`` (top, bottom,
    left, right as fractions of the frame: the crop divided by the grid), and
    ``last_attention.unflatten(-1, backbone.grid)`` lays the weights out as the image's cells.
    A feedback encoder is called one frame at a time in free-running, so there it holds the
    last frame's weights only; a teacher-forced or no-language pass gives every frame's.
    """

    def __init__(self, backbone: FrozenBackbone, out_features: int, dropout: float, d_attention: int, heads: int,
                 query_from: Sequence[str], use_global: bool, cached: bool, features_key: str,
                 pixels_key: str = PIXELS) -> None:
        unknown = [name for name in query_from if name not in QUERY_SOURCES]
        if not query_from or unknown or len(set(query_from)) < len(query_from):
            raise ValueError(f"query_from={list(query_from)}: choose one or more of {list(QUERY_SOURCES)}, each once")
        if heads < 1 or d_attention < 1 or d_attention % heads:
            raise ValueError(f"d_attention={d_attention} must be a positive multiple of heads={heads} (each head "
                             "attends with d_attention / heads dimensions)")
        sources = {name: QUERY_SOURCES[name]() for name in query_from}
        super().__init__(backbone, out_features, cached, features_key, pixels_key=pixels_key,
                         extra_keys=[key for source in sources.values() for key in source.in_keys])
        cells = backbone.grid[0] * backbone.grid[1]
        channels = sum(s.channels for s in backbone.spatial_segments())  # no grid read-out: raises, naming the fix
        self.heads, self.temperature = heads, math.sqrt(d_attention // heads)
        self.query_sources = nn.ModuleDict(sources)
        self.project_tokens = nn.Linear(channels, d_attention)
        self.position = nn.Parameter(torch.randn(cells, d_attention) / math.sqrt(d_attention))
        query_in = sum(source.out_features for source in sources.values())
        self.query = nn.Sequential(nn.Linear(query_in, d_attention), nn.ReLU(), nn.Linear(d_attention, d_attention))
        self.project_global = (nn.Linear(sum(s.channels for s in backbone.global_segments()), d_attention)
                                if use_global else None)
        self.head = nn.Sequential(nn.Linear(d_attention * (2 if use_global else 1), out_features), nn.Dropout(dropout))
        #: The last forward pass's attention weights, ``[..., heads, cells]`` (see the class doc).
        self.last_attention: Tensor | None = None

    def forward(self, x: Tensor, *query_inputs: Tensor) -> Tensor:
        features = self.features(x, self.project_tokens.weight.dtype)
        tokens = (self.project_tokens(self.backbone.spatial_tokens(features)) + self.position).unflatten(-1, (self.heads, -1))
        query = self.query(self._query_input(query_inputs, features.dtype)).unflatten(-1, (self.heads, -1))
        weights = torch.einsum("...hd,...chd->...hc", query, tokens).div(self.temperature).softmax(dim=-1)
        self.last_attention = weights.detach()
        read = torch.einsum("...hc,...chd->...hd", weights, tokens).flatten(-2)
        if self.project_global is not None:
            read = torch.cat([read, self.project_global(self.backbone.global_features(features))], dim=-1)
        return self.head(read)

    def _query_input(self, inputs: Sequence[Tensor], dtype: torch.dtype) -> Tensor:
        """The query sources' encodings of their inputs (given in ``in_keys`` order), concatenated."""
        encoded, start = [], 0
        for source in self.query_sources.values():
            encoded.append(source(*inputs[start:start + len(source.in_keys)]).to(dtype))
            start += len(source.in_keys)
        return torch.cat(encoded, dim=-1)

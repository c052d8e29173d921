"""Recurrent cores of the fusion network, and the contract every core keeps.

A core maps the concatenated encoder outputs ``[B, T, in_features]`` to ``[B, T, out_features]``
causally, carrying a state. Free-running evaluation feeds the network's own previous word back,
so it calls the core one frame at a time: ``core(x[:, t:t+1], state)`` for t = 0, 1, ... must
give the same outputs as ``core(x)`` on the whole sequence (and so must any split of the
sequence into chunks). The state is opaque to the caller (``None`` starts a sequence): an
LSTM's (h, c), a GRU's h, a Transformer's per-layer cache of past keys and values.

The cores are a config group, ``conf/model/core/``: ``model/core=transformer`` swaps the core
whole, with its own arguments. Adding a core is one ``RecurrentCore`` subclass and one YAML in
that folder (``_target_`` the class, ``_partial_: true``, every argument but ``in_features``,
which the fusion network passes at construction); ``tests/test_cores.py`` checks the contract
for every YAML there. A core outside mmlang is a subclass in any module, picked by
``model.core._target_`` (same arguments) or by a YAML of its own on Hydra's search path.
"""

from __future__ import annotations

import math
from typing import Any

import torch
from torch import Tensor, nn
from torch.nn import functional as F

#: A Transformer core's state: each layer's keys and values of the frames seen so far,
#: ``[B, nhead, frames, d_model // nhead]`` each.
KVCache = tuple[tuple[Tensor, Tensor], ...]


class RecurrentCore(nn.Module):
    """Base class: declares ``in_features`` and ``out_features``; subclasses implement ``forward``."""

    def __init__(self, in_features: int, out_features: int) -> None:
        super().__init__()
        self.in_features = in_features
        self.out_features = out_features

    def forward(self, x: Tensor, state: Any = None) -> tuple[Tensor, Any]:
        """``x`` ``[B, T, in_features]`` and the state after the previous frames (``None`` at the
        start) -> outputs ``[B, T, out_features]`` and the state after the last frame."""
        raise NotImplementedError


class LSTMCore(RecurrentCore):
    """The study's core: LSTM layers of ``hidden_size`` units (one layer of 256 in the study),
    ``dropout`` between layers."""

    def __init__(self, in_features: int, hidden_size: int, num_layers: int, dropout: float) -> None:
        super().__init__(in_features, hidden_size)
        self.lstm = nn.LSTM(in_features, hidden_size, num_layers=num_layers, dropout=dropout, batch_first=True)

    def forward(self, x: Tensor, state: tuple[Tensor, Tensor] | None = None) -> tuple[Tensor, tuple[Tensor, Tensor]]:
        return self.lstm(x, state)


class GRUCore(RecurrentCore):
    """GRU layers of ``hidden_size`` units, ``dropout`` between layers: the LSTM's gating with
    one state tensor instead of two and a quarter fewer weights."""

    def __init__(self, in_features: int, hidden_size: int, num_layers: int, dropout: float) -> None:
        super().__init__(in_features, hidden_size)
        self.gru = nn.GRU(in_features, hidden_size, num_layers=num_layers, dropout=dropout, batch_first=True)

    def forward(self, x: Tensor, state: Tensor | None = None) -> tuple[Tensor, Tensor]:
        return self.gru(x, state)


class TransformerCore(RecurrentCore):
    """A causal pre-norm Transformer encoder over the frames: an input projection to
    ``d_model``, sinusoidal positions, ``num_layers`` blocks of ``nhead``-head self-attention
    and a ``dim_feedforward`` MLP, a final layer norm. Each frame attends to itself and the
    frames before it; the state caches every layer's past keys and values, so a free-running
    step costs one frame's attention over the past (O(t)) and gives what the whole-sequence call
    gives. ``max_frames`` bounds a sequence (state included): longer ones are refused.

    The attention is written out (not ``nn.TransformerEncoderLayer`` with a causal mask) so the
    whole-sequence call and the cached step are one code path."""

    def __init__(self, in_features: int, d_model: int, nhead: int, num_layers: int, dim_feedforward: int,
                 dropout: float, max_frames: int) -> None:
        super().__init__(in_features, d_model)
        if d_model % nhead:
            raise ValueError(f"d_model={d_model} must be a multiple of nhead={nhead} (model.core)")
        self.max_frames = max_frames
        self.project = nn.Linear(in_features, d_model)
        self.register_buffer("positions", _sinusoids(max_frames, d_model), persistent=False)
        self.dropout = nn.Dropout(dropout)
        self.blocks = nn.ModuleList(_CausalBlock(d_model, nhead, dim_feedforward, dropout) for _ in range(num_layers))
        self.norm = nn.LayerNorm(d_model)

    def forward(self, x: Tensor, state: KVCache | None = None) -> tuple[Tensor, KVCache]:
        past = 0 if state is None else state[0][0].shape[2]
        end = past + x.shape[1]
        if end > self.max_frames:
            raise ValueError(f"TransformerCore got a sequence of {end} frames ({past} cached + {x.shape[1]} new); "
                             f"at most max_frames={self.max_frames} (model.core.max_frames) are allowed")
        h = self.dropout(self.project(x) + self.positions[past:end])
        cache = []
        for i, block in enumerate(self.blocks):
            h, kv = block(h, None if state is None else state[i])
            cache.append(kv)
        return self.norm(h), tuple(cache)


class _CausalBlock(nn.Module):
    """One pre-norm layer: ``x + attention(norm(x))``, then ``x + mlp(norm(x))``, attending over
    the cached past frames and the new ones (each new frame sees only those up to itself)."""

    def __init__(self, d_model: int, nhead: int, dim_feedforward: int, dropout: float) -> None:
        super().__init__()
        self.nhead, self.dropout_p = nhead, dropout
        self.attention_norm = nn.LayerNorm(d_model)
        self.qkv = nn.Linear(d_model, 3 * d_model)
        self.attention_out = nn.Linear(d_model, d_model)
        self.mlp_norm = nn.LayerNorm(d_model)
        self.mlp = nn.Sequential(nn.Linear(d_model, dim_feedforward), nn.GELU(), nn.Dropout(dropout),
                                 nn.Linear(dim_feedforward, d_model))
        self.dropout = nn.Dropout(dropout)

    def forward(self, x: Tensor, past: tuple[Tensor, Tensor] | None) -> tuple[Tensor, tuple[Tensor, Tensor]]:
        batch, frames, width = x.shape
        q, k, v = self.qkv(self.attention_norm(x)).view(batch, frames, 3, self.nhead, -1).permute(2, 0, 3, 1, 4)
        if past is not None:
            k, v = torch.cat([past[0], k], dim=2), torch.cat([past[1], v], dim=2)
        # new frame i (at position len(past) + i) sees keys 0 .. len(past) + i; one new frame sees all
        seen = k.shape[2]
        causal = None if frames == 1 else torch.ones(frames, seen, dtype=torch.bool, device=x.device).tril(seen - frames)
        dropout = self.dropout_p if self.training else 0.0
        attended = F.scaled_dot_product_attention(q, k, v, attn_mask=causal, dropout_p=dropout)
        x = x + self.dropout(self.attention_out(attended.transpose(1, 2).reshape(batch, frames, width)))
        return x + self.dropout(self.mlp(self.mlp_norm(x))), (k, v)


def _sinusoids(frames: int, width: int) -> Tensor:
    """The original Transformer's position codes ``[frames, width]``: no parameters, so a
    checkpoint does not depend on ``max_frames``."""
    position = torch.arange(frames, dtype=torch.float32).unsqueeze(1)
    rate = torch.exp(torch.arange(0, width, 2, dtype=torch.float32) * (-math.log(10_000.0) / width))
    codes = torch.zeros(frames, width)
    codes[:, 0::2] = torch.sin(position * rate)
    codes[:, 1::2] = torch.cos(position * rate[: width // 2])
    return codes

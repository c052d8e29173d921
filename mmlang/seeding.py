"""Stable seeds: the same numbers in every process, worker count and Python version."""

from __future__ import annotations

import hashlib
import json
from typing import Any

import torch


def stable_hash(*parts: Any) -> int:
    """63-bit hash of JSON-able parts, identical across processes and Python versions."""
    digest = hashlib.blake2b(json.dumps(parts).encode(), digest_size=8).digest()
    return int.from_bytes(digest, "big") >> 1


class SeededDraws:
    """A generator of its own for a model's training-time draws (curriculum masks, dropped
    streams, routes), so that they stay independent of other randomness (dropout, shuffling).

    It is seeded with ``seed``, or with ``torch.initial_seed()`` at the first draw (so
    ``lightning.seed_everything`` fixes it); its state travels with checkpoints, so that a
    resumed run continues the same draws.
    """

    def __init__(self, seed: int | None) -> None:
        self.seed = seed
        self._generator: torch.Generator | None = None

    @property
    def generator(self) -> torch.Generator:
        if self._generator is None:
            self._generator = torch.Generator().manual_seed(torch.initial_seed() if self.seed is None else self.seed)
        return self._generator

    def state_dict(self) -> dict[str, Any]:
        return {"generator": self.generator.get_state()}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.generator.set_state(state["generator"])

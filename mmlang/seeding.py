"""Stable seeds: the same numbers in every process, worker count and Python version."""

from __future__ import annotations

import hashlib
import json
from typing import Any


def stable_hash(*parts: Any) -> int:
    """63-bit hash of JSON-able parts, identical across processes and Python versions."""
    digest = hashlib.blake2b(json.dumps(parts).encode(), digest_size=8).digest()
    return int.from_bytes(digest, "big") >> 1

"""Dataset conditions and split planning (pure Python; no simulator)."""

"""Pictures of episodes (GIFs and contact sheets with the teacher's word under each frame) and
of results (labelled accuracy bars)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import imageio.v3 as iio
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from PIL import Image, ImageDraw  # noqa: E402

from mmlang.language import VOCABULARY  # noqa: E402


def captioned(frame: np.ndarray, caption: str, band: int = 14) -> np.ndarray:
    """The frame with a black band underneath carrying ``caption``."""
    h, w, _ = frame.shape
    canvas = Image.new("RGB", (w, h + band), (0, 0, 0))
    canvas.paste(Image.fromarray(frame), (0, 0))
    ImageDraw.Draw(canvas).text((3, h + 1), caption, fill=(255, 255, 255))
    return np.asarray(canvas)


def write_gif(frames: np.ndarray, words: Sequence[int], path: str | Path, fps: float = 5.0) -> Path:
    """An animated GIF of an episode at its real frame rate, each frame captioned by its word."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    images = [captioned(f, f"{i:02d} {VOCABULARY[w]}") for i, (f, w) in enumerate(zip(frames, words))]
    iio.imwrite(path, np.stack(images), duration=1000.0 / fps, loop=0)
    return path


def contact_sheet(episodes: Sequence[tuple[str, np.ndarray, Sequence[int]]], path: str | Path,
                  columns: int = 10) -> Path:
    """A PNG grid: one block of rows per episode (title above), every frame with its word."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    rows = [(title, frames[i:i + columns], words[i:i + columns], i)
            for title, frames, words in episodes for i in range(0, len(frames), columns)]
    h, w = episodes[0][1].shape[1:3]
    fig, axes = plt.subplots(len(rows), columns, figsize=(max(8.0, columns * w / 80), len(rows) * (h / 80 + 0.6)),
                             squeeze=False, layout="constrained")
    for r, (title, frames, words, start) in enumerate(rows):
        for c in range(columns):
            ax = axes[r, c]
            ax.axis("off")
            if c < len(frames):
                ax.imshow(frames[c])
                ax.set_title(f"{start + c}: {VOCABULARY[words[c]]}", fontsize=7,
                             color="black" if words[c] == 0 else "crimson")
        if start == 0:
            axes[r, 0].text(0, 1.0 + 22 / (h / 80 * 72 + 1), title, transform=axes[r, 0].transAxes, fontsize=9,
                            weight="bold", va="bottom")
    fig.savefig(path, dpi=80)
    plt.close(fig)
    return path


def accuracy_bars(path: str | Path, labels: Sequence[str], values: Sequence[float], texts: Sequence[str],
                  ylabel: str, errors: Sequence[float] | None = None) -> Path:
    """A bar per label (accuracies in 0..1, nan drawn as 0), its text above it, optional error bars."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    heights = [0.0 if np.isnan(v) else v for v in values]
    tops = [h + (e if errors else 0.0) for h, e in zip(heights, errors or [0.0] * len(heights))]
    fig, ax = plt.subplots(figsize=(max(6, 1.3 * len(labels)), 4))
    ax.bar(range(len(labels)), heights, yerr=errors, capsize=4 if errors else 0, color="steelblue")
    for i, (top, text) in enumerate(zip(tops, texts)):
        ax.text(i, top + 0.02, text, ha="center", fontsize=7 if errors else 8)
    ax.set_xticks(range(len(labels)), labels, fontsize=7)
    ax.set_ylim(0, 1.15 if errors else 1.1)
    ax.set_ylabel(ylabel)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path

"""Pictures of episodes (GIFs and contact sheets with the teacher's word under each frame) and
of results (labelled accuracy bars, side by side per series, and accuracy heatmaps), the latter
stamped with what they were measured at (``stamp_figure``)."""

from __future__ import annotations

import textwrap
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import imageio.v3 as iio
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from PIL import Image, ImageDraw, ImageFont  # noqa: E402

from mmlang.language import VOCABULARY  # noqa: E402


def captioned(frame: np.ndarray, caption: str, band: int = 14, colour: tuple[int, int, int] = (255, 255, 255)) -> np.ndarray:
    """The frame with a black band underneath carrying ``caption``."""
    h, w, _ = frame.shape
    canvas = Image.new("RGB", (w, h + band), (0, 0, 0))
    canvas.paste(Image.fromarray(frame), (0, 0))
    ImageDraw.Draw(canvas).text((3, h + 1), caption, fill=colour)
    return np.asarray(canvas)


def write_gif(frames: np.ndarray, words: Sequence[int], path: str | Path, fps: float = 5.0) -> Path:
    """An animated GIF of an episode at its real frame rate, each frame captioned by its word."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    images = [captioned(f, f"{i:02d} {VOCABULARY[w]}") for i, (f, w) in enumerate(zip(frames, words))]
    iio.imwrite(path, np.stack(images), duration=1000.0 / fps, loop=0)
    return path


WORD_COLOUR = (255, 90, 90)  # frames where the teacher speaks stand out from the n/a ones


def contact_sheet(episodes: Sequence[tuple[str, np.ndarray, Sequence[int]]], path: str | Path,
                  columns: int = 10, min_width: int = 160) -> Path:
    """A PNG grid: one block of rows per episode (title above), every frame with its word.

    Frames narrower than ``min_width`` are enlarged by a whole factor (nearest neighbour), so
    small-scale data stays legible. Drawn with PIL: a sheet takes milliseconds, not seconds.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    h, w = episodes[0][1].shape[1:3]
    scale = max(1, -(-min_width // w))
    gap, title_band = 2, 16
    blank = np.zeros((h * scale + 14, w * scale, 3), np.uint8)
    blocks = []
    for title, frames, words in episodes:
        tiles = [captioned(np.asarray(f).repeat(scale, 0).repeat(scale, 1), f"{i}: {VOCABULARY[word]}",
                           colour=(255, 255, 255) if word == 0 else WORD_COLOUR)
                 for i, (f, word) in enumerate(zip(frames, words))]
        tiles += [blank] * (-len(tiles) % columns)
        rows = [np.concatenate([np.pad(t, ((0, gap), (0, gap), (0, 0))) for t in tiles[i:i + columns]], axis=1)
                for i in range(0, len(tiles), columns)]
        header = Image.new("RGB", (rows[0].shape[1], title_band), (0, 0, 0))
        ImageDraw.Draw(header).text((3, 2), title, fill=(255, 255, 255))
        blocks += [np.asarray(header), *rows]
    iio.imwrite(path, np.concatenate(blocks, axis=0))
    return path


@dataclass(frozen=True)
class BarSeries:
    """One series of a bar chart: accuracies in 0..1 (nan: no bar), the text above each bar,
    optional error bars."""

    values: Sequence[float]
    texts: Sequence[str]
    errors: Sequence[float] | None = None


#: Bar colours of successive series.
SERIES_COLOURS = ("steelblue", "darkorange", "seagreen", "slategrey", "orchid", "goldenrod", "firebrick", "teal",
                  "saddlebrown", "olive", "navy", "black")


def save_figure(fig: Any, path: str | Path) -> Path:
    """Lay out ``fig``, write it to ``path`` (its folder made) and close it."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


STAMP_FONT_SIZE = 11


def stamp_figure(path: str | Path, stamp: str) -> Path:
    """Add a band under the PNG at ``path`` carrying ``stamp`` (the commits, machine and days it
    was measured at, ``Commits.stamp``), wrapped to the image's width; the figure above is kept
    pixel for pixel. An empty stamp leaves the file as it is."""
    path = Path(path)
    if not stamp:
        return path
    figure = Image.open(path).convert("RGB")
    font = ImageFont.load_default(size=STAMP_FONT_SIZE)
    per_line = max(20, int(figure.width / (0.6 * STAMP_FONT_SIZE)))
    lines = textwrap.wrap(stamp, per_line)
    band = (STAMP_FONT_SIZE + 3) * len(lines) + 6
    canvas = Image.new("RGB", (figure.width, figure.height + band), (255, 255, 255))
    canvas.paste(figure, (0, 0))
    ImageDraw.Draw(canvas).multiline_text((4, figure.height + 3), "\n".join(lines), fill=(90, 90, 90), font=font)
    canvas.save(path)
    return path


def accuracy_bars(path: str | Path, labels: Sequence[str], values: Sequence[float], texts: Sequence[str],
                  ylabel: str, errors: Sequence[float] | None = None) -> Path:
    """A bar per label (accuracies in 0..1, nan drawn as 0), its text above it, optional error bars."""
    return grouped_accuracy_bars(path, labels, {"": BarSeries(values, texts, errors)}, ylabel)


def grouped_accuracy_bars(path: str | Path, labels: Sequence[str], series: Mapping[str, BarSeries],
                          ylabel: str) -> Path:
    """Side-by-side bars per label, one per series (a legend names them unless there is one
    unnamed series); a nan value draws no bar, so its text (e.g. "missing") says why."""
    if len(series) > len(SERIES_COLOURS):
        raise ValueError(f"{len(series)} series, but colours for {len(SERIES_COLOURS)}: draw fewer per figure")
    width = 0.8 / len(series)
    with_errors = any(s.errors for s in series.values())
    vertical = len(series) > 1  # texts of narrow side-by-side bars would overlap
    per_label = 1.3 if len(series) == 1 else max(0.75, 0.2 * len(series))  # room for each bar's text
    fig, ax = plt.subplots(figsize=(max(6, per_label * len(labels)), 4))
    for k, ((name, s), colour) in enumerate(zip(series.items(), SERIES_COLOURS)):
        x = np.arange(len(labels)) + (k - (len(series) - 1) / 2) * width
        heights = [0.0 if np.isnan(v) else v for v in s.values]
        errors = s.errors or [0.0] * len(heights)
        ax.bar(x, heights, width, yerr=s.errors, capsize=4 if s.errors else 0, color=colour, label=name or None)
        for xi, h, e, text in zip(x, heights, errors, s.texts):
            ax.text(xi, h + e + 0.02, text, ha="center", va="bottom", rotation=90 if vertical else 0,
                    fontsize=7 if with_errors or vertical else 8)
    ax.set_xticks(range(len(labels)), labels, fontsize=7)
    ax.set_ylim(0, 1.4 if vertical else 1.15 if with_errors else 1.1)
    ax.set_yticks(np.linspace(0, 1, 6))
    ax.set_ylabel(ylabel)
    if any(series):  # outside the axes, where it covers no bar's text: above them, or beside them when many
        ax.legend(fontsize=8, **({"loc": "lower center", "bbox_to_anchor": (0.5, 1.0), "ncol": len(series)}
                                 if len(series) <= 4 else {"loc": "upper left", "bbox_to_anchor": (1.0, 1.0)}))
    return save_figure(fig, path)


def accuracy_heatmap(path: str | Path, rows: Sequence[str], columns: Sequence[str],
                     values: Sequence[Sequence[float]], texts: Sequence[Sequence[str]], title: str) -> Path:
    """Accuracies in 0..1 as a rows x columns grid, each cell's text written in it; nan cells
    are grey (their text says why)."""
    grid = np.ma.masked_invalid(np.asarray(values, dtype=float))
    missing = np.ma.getmaskarray(grid)
    cmap = plt.get_cmap("viridis").with_extremes(bad="lightgrey")
    fig, ax = plt.subplots(figsize=(3 + 1.8 * len(columns), 1.2 + 0.3 * len(rows)))
    image = ax.imshow(grid, cmap=cmap, vmin=0, vmax=1, aspect="auto")
    for r, row in enumerate(texts):
        for c, text in enumerate(row):
            bright = missing[r, c] or grid[r, c] > 0.6
            ax.text(c, r, text, ha="center", va="center", fontsize=7, color="black" if bright else "white")
    ax.set_xticks(range(len(columns)), columns, fontsize=8)
    ax.set_yticks(range(len(rows)), rows, fontsize=7)
    ax.set_title(title, fontsize=9)
    fig.colorbar(image, ax=ax, fraction=0.03)
    return save_figure(fig, path)


def confusion_matrix_figure(path: str | Path, confusion: Any, labels: Sequence[str], title: str) -> Path:
    """A ``[target, predicted]`` count matrix as a heatmap, each row normalised to rates (how
    often each target is said as each label)."""
    counts = np.asarray(confusion, dtype=np.float64)
    rates = counts / np.maximum(counts.sum(axis=1, keepdims=True), 1)
    fig, ax = plt.subplots(figsize=(8, 7))
    image = ax.imshow(rates, cmap="viridis", vmin=0, vmax=1)
    ax.set_xticks(range(len(labels)), labels, rotation=90, fontsize=7)
    ax.set_yticks(range(len(labels)), labels, fontsize=7)
    ax.set_xlabel("predicted word")
    ax.set_ylabel("target word")
    ax.set_title(title)
    fig.colorbar(image, ax=ax, fraction=0.046)
    return save_figure(fig, path)

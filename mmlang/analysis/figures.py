"""Pictures of recorded states: their principal components coloured by each factor and by
trained vs held-out interaction, the probes' accuracy over the frames of an episode, and the
attention over the image grid laid on the episode's frames (``mmlang.visualize``'s style and
contact sheet)."""

from __future__ import annotations

from collections.abc import Collection, Mapping, Sequence
from pathlib import Path

import numpy as np
import torch
from torch import Tensor

from mmlang.analysis.probes import SlotProbe
from mmlang.analysis.states import Recording
from mmlang.language import SLOTS, VOCABULARY
from mmlang.visualize import SERIES_COLOURS, contact_sheet, plt, save_figure


def principal_components(train: Tensor, points: Sequence[Tensor], components: int = 2) -> list[np.ndarray]:
    """``points`` projected on the first ``components`` principal axes of ``train`` (rows)."""
    mean = train.mean(0)
    _, _, axes = torch.linalg.svd(train - mean, full_matrices=False)
    return [((p - mean) @ axes[:components].T).numpy() for p in points]


def pca_figure(path: str | Path, recordings: Mapping[str, Recording], train: str, state: str, phase: str,
               held_out: Collection[tuple[int, int, int]]) -> Path:
    """One point per episode (its state at ``phase``, the first such frame), on the principal
    axes of the ``train`` set's points: four panels coloured by action, colour, object and by
    whether the interaction is trained or held out."""
    rows = {name: _first_per_episode(r, r.phase[phase]) for name, r in recordings.items()}
    points = principal_components(rows[train][0], [states for states, _ in rows.values()])
    xy = np.concatenate(points)
    labels = torch.cat([labels for _, labels in rows.values()])
    unseen = np.array([tuple(l.tolist()) in held_out for l in labels])
    fig, axes = plt.subplots(1, 4, figsize=(16, 4))
    for ax, column, slot in zip(axes, range(len(SLOTS)), SLOTS):
        for k, word in enumerate(labels[:, column].unique().tolist()):
            chosen = (labels[:, column] == word).numpy()
            ax.scatter(*xy[chosen].T, s=12, color=SERIES_COLOURS[k % len(SERIES_COLOURS)], label=VOCABULARY[word])
        ax.set_title(slot, fontsize=9)
    for chosen, name, colour in ((~unseen, "trained", "slategrey"), (unseen, "held out", "firebrick")):
        axes[-1].scatter(*xy[chosen].T, s=12, color=colour, label=name)
    axes[-1].set_title("interaction", fontsize=9)
    for ax in axes:
        ax.legend(fontsize=7, loc="best")
        ax.set_xlabel("PC 1", fontsize=8)
    axes[0].set_ylabel("PC 2", fontsize=8)
    fig.suptitle(f"{state} state at {phase} ({', '.join(f'{n}: {len(l)}' for n, (_, l) in rows.items())} episodes)",
                 fontsize=9)
    return save_figure(fig, path)


def _first_per_episode(recording: Recording, rows: Tensor) -> tuple[Tensor, Tensor]:
    """Each episode's state (all state modules joined) and labels at its first frame of ``rows``."""
    index = rows.nonzero().squeeze(1)
    first = index[torch.cat([torch.tensor([True]), recording.episode[index][1:] != recording.episode[index][:-1]])]
    states = torch.cat([s[first] for s in recording.states.values()], dim=-1)
    return states, recording.labels[first]


def curve_figure(path: str | Path, curve: Mapping[int, Sequence[SlotProbe]], state: str) -> Path:
    """Each factor's probe accuracy (one panel per factor) at each frame offset from the
    sentence's first word, one line per scored set; chance dotted, the first word at 0."""
    offsets = sorted(curve)
    sets = list(next(iter(curve.values()))[0].accuracy)
    fig, axes = plt.subplots(1, len(SLOTS), figsize=(15, 3.6), sharey=True)
    for ax, column, slot in zip(axes, range(len(SLOTS)), SLOTS):
        for name, colour in zip(sets, SERIES_COLOURS):
            values = [curve[o][column].accuracy[name] for o in offsets]
            ax.plot(offsets, [np.nan if v is None else v for v in values], marker=".", color=colour, label=name)
        ax.plot(offsets, [curve[o][column].chance for o in offsets], ":", color="black", label="chance")
        ax.axvline(0, color="grey", lw=0.8)
        ax.set_title(slot, fontsize=9)
        ax.set_xlabel("frame from the first word", fontsize=8)
        ax.set_ylim(0, 1.05)
    axes[0].set_ylabel(f"probe accuracy ({state} state)", fontsize=8)
    axes[-1].legend(fontsize=7, loc="lower right")
    return save_figure(fig, path)


def attention_overlay(frames: np.ndarray, weights: Tensor, cell_boxes: Tensor) -> np.ndarray:
    """``frames`` ``[T, H, W, 3]`` uint8 with each grid cell tinted red, as opaque as its
    attention weight (``weights`` ``[T, heads, cells]``, mean over heads; the weights sum to 1
    over the cells, so a uniform read is a faint tint and a focused one stands out)."""
    t, h, w, _ = frames.shape
    mean = weights.mean(dim=1)
    heat = np.zeros((t, h, w), np.float32)
    for k, (top, bottom, left, right) in enumerate(cell_boxes.tolist()):
        heat[:, round(top * h):round(bottom * h), round(left * w):round(right * w)] = mean[:, k, None, None].numpy()
    red = np.zeros_like(frames, dtype=np.float32)
    red[..., 0] = 255
    alpha = np.minimum(heat[..., None], 1.0)
    return ((1 - alpha) * frames + alpha * red).astype(np.uint8)


def attention_sheet(path: str | Path, episodes: Sequence[tuple[str, np.ndarray, Tensor, Sequence[int]]],
                    cell_boxes: Tensor) -> Path:
    """A contact sheet (``mmlang.visualize.contact_sheet``) of episodes ``(title, frames,
    attention [T, heads, cells], teacher words)`` with the attention laid on every frame."""
    return contact_sheet([(title, attention_overlay(frames, weights, cell_boxes), words)
                          for title, frames, weights, words in episodes], path)

"""Linear probes of frozen features: how well one frame's features tell a slot's words apart
(which object, which colour), before any language model is trained.

A probe takes a minute and scores thousands of frames, so it is far less noisy than the 60
validation sentences: it screens vision read-outs (layer, pooling, input scale, crop), and the
one kept is then confirmed by the language model's validation accuracy. It is fitted on train
frames, its weight decay chosen on held-out train episodes, and scored on validation frames;
the test sets are never touched. ``fit_probe`` is also the probe of ``mmlang.analysis``, which
reads a trained network's recorded state the same way.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import torch
from torch import Tensor, nn
from torch.nn import functional as F

from mmlang.keys import INTERACTION, LENGTH
from mmlang.language import SLOTS

#: Weight decays tried; the probe keeps the one best on held-out train episodes.
WEIGHT_DECAYS = (1e-3, 1e-2, 1e-1)
#: Every HELD_OUT-th train episode chooses the weight decay (the rest fit it).
HELD_OUT = 5


@dataclass(frozen=True)
class ProbeResult:
    """One slot's probe: accuracy on the validation frames, and how it was fitted."""

    slot: str
    accuracy: float
    frames: int  # validation frames scored
    weight_decay: float


@dataclass(frozen=True)
class FrameSample:
    """Frames drawn from a split: their features, their episode's words, which episode."""

    features: Tensor  # [N, F]
    words: Tensor  # [N, 3] word ids: action, colour, object (the episode's interaction)
    episode: Tensor  # [N]


def sample_frames(features: Tensor, episodes: dict[str, Tensor], every: int) -> FrameSample:
    """Every ``every``-th recorded frame of each episode (``features`` is a split's cache,
    ``[episodes, frames, F]``; ``episodes`` holds its ``length`` and ``interaction``)."""
    if every < 1:
        raise ValueError(f"every={every} must be at least 1 (1: every frame)")
    rows, words, episode = [], [], []
    for i, length in enumerate(episodes[LENGTH].tolist()):
        frames = torch.arange(0, int(length), every)
        rows.append(features[i, frames].float())
        words.append(episodes[INTERACTION][i].expand(len(frames), -1))
        episode.append(torch.full((len(frames),), i))
    return FrameSample(torch.cat(rows), torch.cat(words), torch.cat(episode))


def _fit(features: Tensor, labels: Tensor, classes: int, weight_decay: float,
         steps: int) -> Callable[[Tensor], Tensor]:
    """A standardising linear classifier, fitted full-batch (deterministic for given data)."""
    mean, std = features.mean(0), features.std(0) + 1e-3
    torch.manual_seed(0)
    linear = nn.Linear(features.shape[1], classes)
    optimizer = torch.optim.Adam(linear.parameters(), lr=1e-2, weight_decay=weight_decay)
    standardised = (features - mean) / std
    for _ in range(steps):
        optimizer.zero_grad()
        F.cross_entropy(linear(standardised), labels).backward()
        optimizer.step()
    return lambda x: linear((x - mean) / std)


@torch.no_grad()
def probe_accuracy(classifier: Callable[[Tensor], Tensor], features: Tensor, labels: Tensor) -> float:
    """The fraction of rows whose largest logit is their label."""
    return (classifier(features).argmax(1) == labels).float().mean().item()


def fit_probe(train: FrameSample, column: int, classes: int,
              steps: int = 500) -> tuple[Callable[[Tensor], Tensor], float]:
    """A probe of ``train.words[:, column]``: the weight decay (the L2 penalty of this logistic
    regression, 1/C) best on held-out train episodes (every ``HELD_OUT``-th), then refitted on
    all train rows; returns the classifier (features -> logits) and its weight decay."""
    held = train.episode % HELD_OUT == 0
    if bool(held.all()) or not bool(held.any()):
        episodes = sorted(set(train.episode.tolist()))
        raise ValueError(f"a probe needs train rows of held-out episodes (every {HELD_OUT}th, from 0) and of "
                         f"others to choose its weight decay; got episodes {episodes[:10]}")
    labels = train.words[:, column]

    def held_out_accuracy(weight_decay: float) -> float:
        fitted = _fit(train.features[~held], labels[~held], classes, weight_decay, steps)
        return probe_accuracy(fitted, train.features[held], labels[held])

    weight_decay = max(WEIGHT_DECAYS, key=held_out_accuracy)
    return _fit(train.features, labels, classes, weight_decay, steps), weight_decay


def linear_probe(train: FrameSample, val: FrameSample, slots: Sequence[str] = ("object", "colour"),
                 steps: int = 500) -> list[ProbeResult]:
    """Each slot's probe (``fit_probe``), scored on ``val``."""
    unknown = [s for s in slots if s not in SLOTS]
    if unknown:
        raise ValueError(f"slots={list(slots)}: choose from {list(SLOTS)}")
    results = []
    for slot in slots:
        column = SLOTS.index(slot)
        classes = int(max(train.words[:, column].max(), val.words[:, column].max())) + 1
        classifier, weight_decay = fit_probe(train, column, classes, steps)
        results.append(ProbeResult(slot, probe_accuracy(classifier, val.features, val.words[:, column]),
                                   len(val.words), weight_decay))
    return results

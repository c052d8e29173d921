"""Dataset cards: a markdown summary and a contact sheet next to every generated split, so a
researcher can see what a model will be trained on."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
from tensordict import TensorDict

from mmlang.data.conditions import EpisodeSpec
from mmlang.files import write_atomic
from mmlang.keys import LENGTH, PIXELS, WORD
from mmlang.visualize import contact_sheet

CARD_FILE = "card.md"
SHEET_FILE = "samples.png"


def sample_episodes(plan: list[EpisodeSpec], per_action: int = 1) -> list[EpisodeSpec]:
    """The first episode(s) of each action in the plan, for the contact sheet."""
    seen: dict[str, int] = {}
    chosen = []
    for e in plan:
        if seen.get(e.interaction.action, 0) < per_action:
            seen[e.interaction.action] = seen.get(e.interaction.action, 0) + 1
            chosen.append(e)
    return chosen


def write_card(path: Path, meta: dict[str, Any], td: TensorDict, plan: list[EpisodeSpec],
               sample_frames: Mapping[int, np.ndarray] | None = None) -> None:
    """Write ``card.md`` and ``samples.png`` describing the split in ``path``; the frames of the
    ``sample_episodes`` come from the split, or from ``sample_frames`` (index -> frames) for a
    split made without its pixels."""
    episodes = []
    for e in sample_episodes(plan):
        n = int(td[LENGTH][e.index])
        title = e.interaction.sentence + (f"  (distractor: {' '.join(e.distractor)})" if e.distractor else "")
        frames = td[PIXELS][e.index, :n].numpy() if sample_frames is None else sample_frames[e.index]
        episodes.append((title, frames, td[WORD][e.index, :n].tolist()))
    contact_sheet(episodes, path / SHEET_FILE)

    spec = meta["spec"]
    lines = [
        f"# Dataset card: {meta['condition_name']} / {spec['split']}",
        "",
        f"- episodes: {meta['episodes']}, image {meta['image']['width']}x{meta['image']['height']}, "
        f"seed {spec['seed']}, data format {spec['format']}",
        f"- renderer: {meta['renderer']}",
        "- versions: " + ", ".join(f"{k} {v}" for k, v in meta["versions"].items()),
        f"- episode length (frames): min {meta['episode_length']['min']}, "
        f"mean {meta['episode_length']['mean']:.1f}, max {meta['episode_length']['max']}",
        "",
        "## Retries per action (failed attempts are re-placed and never recorded)",
        "",
        "| action | episodes | failed attempts | failure rate |",
        "|---|---|---|---|",
        *(f"| {a} | {r['episodes']} | {r['failed_attempts']} | {r['failure_rate']:.1%} |"
          for a, r in sorted(meta["retries_per_action"].items())),
        "",
        "## Episodes per interaction",
        "",
        "| interaction | episodes |",
        "|---|---|",
        *(f"| {k} | {v} |" for k, v in sorted(meta["counts"].items())),
        "",
        f"## Sample episodes\n\n![samples]({SHEET_FILE})",
        "",
    ]
    write_atomic(path / CARD_FILE, "\n".join(lines))

"""Generating splits: render every planned episode into its slot, in parallel and resumably.

Each episode's randomness derives from (seed, split, index), and every episode is recorded in
a freshly reset world, so the bytes do not depend on the number of workers or on where an
interrupted run stopped. Slots are marked done only after their data is written.
"""

from __future__ import annotations

import logging
import multiprocessing as mp
import shutil
import time
from collections import Counter
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import torch
from tqdm import tqdm

from mmlang import __version__
from mmlang.data.card import write_card
from mmlang.data.conditions import EpisodeSpec, plan_split, split_counts
from mmlang.language import NA, WORD_ID
from mmlang.data.storage import (
    META_FILE,
    SPEC_FILE,
    DatasetError,
    SplitSpec,
    allocate,
    episode_checksum,
    load_split,
    open_split,
    write_json,
)

log = logging.getLogger(__name__)


@dataclass
class _Worker:
    """Per-process simulator state, built once per worker."""

    env: Any
    controller: Any
    path: Path
    td: Any


_WORKER: _Worker | None = None


def _start_worker(spec: SplitSpec, path: str) -> None:
    global _WORKER
    from mmlang.envs import ScriptedController, TabletopEnv

    env = TabletopEnv(spec.world, max_frames=spec.max_frames)
    _WORKER = _Worker(env, ScriptedController(spec.world), Path(path), open_split(Path(path)))


def _render(episode: EpisodeSpec) -> tuple[int, int, int]:
    """Record one planned episode into its slot; returns (index, length, attempts)."""
    from mmlang.envs.recording import record

    w = _WORKER
    rec = record(w.env, w.controller, episode.interaction, episode.distractor, episode.episode_seed)
    frames, n = rec.frames, rec.frames.shape[0]
    i, td = episode.index, w.td
    td["pixels"][i, :n] = frames["pixels"]
    td["joints"][i, :n] = frames["joints"]
    td["word"][i, :n] = frames["word"]
    td["mask"][i, :n] = True
    td["interaction"][i] = torch.tensor(episode.interaction.ids)
    td["distractor"][i] = torch.tensor([WORD_ID[w] for w in episode.distractor] if episode.distractor else [NA, NA])
    td["length"][i] = n
    td["attempts"][i] = rec.attempts
    td["checksum"][i] = episode_checksum(td, i)
    td["done"][i] = True  # last: a slot counts only once all of it is on disk
    return i, n, rec.attempts


def _check_disk(spec: SplitSpec, path: Path) -> None:
    need = spec.bytes_estimate()
    free = shutil.disk_usage(path.parent if path.parent.exists() else Path.cwd()).free
    log.info("split %s: %d episodes, about %.2f GB on disk", spec.split, spec.n_episodes, need / 1e9)
    if need > free * 0.95:
        raise DatasetError(f"split {spec.split} needs about {need / 1e9:.1f} GB but only {free / 1e9:.1f} GB "
                           f"are free under {path.parent}; free space, lower data.episodes or the image size")


def generate(spec: SplitSpec, root: str | Path, workers: int = 1, progress: bool = True) -> Path:
    """Make sure the split exists under ``root``: reuse it, resume it, or generate it."""
    path = spec.directory(root)
    if (path / META_FILE).exists():
        load_split(spec, root, verify=False)  # refuses a mismatching or broken one
        return path
    path.parent.mkdir(parents=True, exist_ok=True)
    if not (path / SPEC_FILE).exists():
        _check_disk(spec, path)
        allocate(spec, path)
        write_json(path / SPEC_FILE, spec.identity())
    plan = plan_split(spec.condition, spec.split, spec.n_episodes, spec.seed)
    done = open_split(path)["done"].numpy()
    todo = [e for e in plan if not done[e.index]]
    if todo and len(todo) < len(plan):
        log.info("resuming %s: %d of %d episodes already on disk", path, len(plan) - len(todo), len(plan))
    start = time.perf_counter()
    with tqdm(total=len(plan), initial=len(plan) - len(todo), desc=f"{spec.split}", unit="ep",
              disable=not progress, dynamic_ncols=True) as bar:
        if workers <= 1:
            _start_worker(spec, str(path))
            for episode in todo:
                _render(episode)
                bar.update()
        elif todo:
            ctx = mp.get_context("spawn")
            with ctx.Pool(workers, initializer=_start_worker, initargs=(spec, str(path))) as pool:
                for _ in pool.imap_unordered(_render, todo, chunksize=1):
                    bar.update()
    _finish(spec, path, plan, time.perf_counter() - start, workers)
    return path


def _finish(spec: SplitSpec, path: Path, plan: list[EpisodeSpec], seconds: float, workers: int) -> None:
    """Write the metadata (marking the split complete) and the dataset card."""
    import sapien

    from mmlang.sim import RENDERER

    td = open_split(path)
    if not bool(td["done"].all()):
        raise DatasetError(f"{path}: some episodes were not written")
    lengths = td["length"].numpy()
    attempts = td["attempts"].numpy()
    retries: Counter[str] = Counter()
    episodes: Counter[str] = Counter()
    for e, a in zip(plan, attempts):
        retries[e.interaction.action] += int(a) - 1
        episodes[e.interaction.action] += 1
    meta = {
        "spec": spec.identity(),
        "condition_name": spec.condition.name,
        "counts": split_counts(plan),
        "episodes": spec.n_episodes,
        "image": {"width": spec.world.camera.width, "height": spec.world.camera.height},
        "renderer": RENDERER,
        "versions": {"mmlang": __version__, "sapien": sapien.__version__, "torch": torch.__version__},
        "episode_length": {"min": int(lengths.min()), "mean": float(lengths.mean()), "max": int(lengths.max())},
        "retries_per_action": {a: {"episodes": episodes[a], "failed_attempts": retries[a],
                                   "failure_rate": retries[a] / (retries[a] + episodes[a])} for a in episodes},
        "generation_seconds_last_run": seconds,
        "workers_last_run": workers,
    }
    write_card(path, meta, td, plan)
    write_json(path / META_FILE, meta)


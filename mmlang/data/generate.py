"""Generating splits: render every planned episode into its slot, in parallel and resumably.

Each episode's randomness derives from (seed, split, index), and every episode is recorded in
a freshly reset world, so the bytes do not depend on the number of workers or on where an
interrupted run stopped. Slots are marked done only after their data is written.

Given the feature extractors a run will read, this process caches each episode's features as
its worker hands it back, while the workers render the next ones: no second pass over the
pixels, and the same bytes as one (``mmlang.data.features``).
"""

from __future__ import annotations

import contextlib
import ctypes
import functools
import logging
import multiprocessing as mp
import os
import signal
import sys
import threading
import time
import uuid
from collections import Counter
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np
import torch
from tensordict import TensorDict
from tqdm import tqdm

from mmlang import __version__
from mmlang.data.card import sample_episodes, write_card
from mmlang.data.conditions import EpisodeSpec, plan_split, split_counts
from mmlang.data.features import FeatureExtractor, cache_directory, cache_episode, extraction_device, open_cache
from mmlang.data.storage import (
    META_FILE,
    SPEC_FILE,
    DatasetError,
    SplitSpec,
    allocate,
    check_space,
    ctrl_c_flag,
    folder_lock,
    interrupted_at,
    load_split,
    make_once,
    open_split,
    record_pixels_dropped,
    space_errors_explained,
    stamp_checksums,
    superseded,
)
from mmlang.files import write_json_atomic
from mmlang.keys import ATTEMPTS, DISTRACTOR, DONE, INTERACTION, JOINTS, LENGTH, MASK, PIXELS, WORD
from mmlang.language import distractor_ids
from mmlang.sim.vulkan import renderer
from mmlang.sim.world import WorldConfig

log = logging.getLogger(__name__)
#: prctl's option that sends a process a signal when its parent dies (linux/prctl.h).
_PR_SET_PDEATHSIG = 1


#: The split this process writes into, keyed by (path, token of the generate call): reopened
#: for every call, so a split deleted and made again is never written through stale files.
_OPEN_SPLIT: tuple[tuple[str, str], TensorDict] | None = None


def _start_worker(renderer_threads: int | None = None) -> None:
    """Prepare a worker process. With several workers each gets one renderer thread: a CPU
    renderer's threads would otherwise compete with the other workers' physics, while one
    thread each lets one worker's rendering overlap another's physics. A worker leaves Ctrl-C
    to the process that started it (which stops the pool and says what was kept), and ends
    with that process, even when it is killed with -9 (Linux: ``PR_SET_PDEATHSIG``)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if sys.platform == "linux":
        ctypes.CDLL(None).prctl(_PR_SET_PDEATHSIG, signal.SIGKILL)
    if renderer_threads is not None:
        os.environ["LP_NUM_THREADS"] = str(renderer_threads)  # lavapipe reads it when its device starts
        torch.set_num_threads(1)  # the env's small tensor ops gain nothing from more, and would compete


@functools.cache
def _simulator(world: WorldConfig, max_frames: int) -> tuple[Any, Any]:
    """This process's environment and controller for ``world``, built once (shader compilation
    and mesh preparation are paid once per process, not once per split)."""
    from mmlang.envs import ScriptedController, TabletopEnv

    return TabletopEnv(world, max_frames=max_frames, overlap_rendering=True), ScriptedController(world)


def _split(path: str, token: str) -> TensorDict:
    global _OPEN_SPLIT
    if _OPEN_SPLIT is None or _OPEN_SPLIT[0] != (path, token):
        _OPEN_SPLIT = ((path, token), open_split(Path(path)))
    return _OPEN_SPLIT[1]


@dataclass(frozen=True)
class _Task:
    """One episode to record into the split at ``path`` (picklable, for worker processes)."""

    path: str
    token: str
    world: WorldConfig
    max_frames: int
    episode: EpisodeSpec


def _render(task: _Task) -> tuple[int, int, int, np.ndarray | None]:
    """Record one planned episode into its slot; returns (index, length, attempts, and, where
    the split keeps no pixels, the episode's frames)."""
    from mmlang.envs.recording import record

    env, controller = _simulator(task.world, task.max_frames)
    episode, td = task.episode, _split(task.path, task.token)
    rec = record(env, controller, episode.interaction, episode.distractor, episode.episode_seed)
    frames, n = rec.frames, rec.frames.shape[0]
    i = episode.index
    passed_on = None if PIXELS in td.keys() else frames[PIXELS].numpy()
    if passed_on is None:
        td[PIXELS][i, :n] = frames[PIXELS]
    td[JOINTS][i, :n] = frames[JOINTS]
    td[WORD][i, :n] = frames[WORD]
    td[MASK][i, :n] = True
    td[INTERACTION][i] = torch.tensor(episode.interaction.ids)
    td[DISTRACTOR][i] = torch.tensor(distractor_ids(episode.distractor))
    td[LENGTH][i] = n
    td[ATTEMPTS][i] = rec.attempts
    stamp_checksums(td, i, passed_on)
    td[DONE][i] = True  # last: a slot counts only once all of it is on disk
    return i, n, rec.attempts, passed_on


@contextlib.contextmanager
def worker_pool(workers: int) -> Iterator[Any]:
    """Simulator processes shared by several ``generate`` calls (None for one worker: the
    calling process simulates). Starting a worker costs seconds (imports, shader compilation),
    so a DataModule's splits share one pool."""
    if workers <= 1:
        yield None
        return
    with mp.get_context("spawn").Pool(workers, initializer=_start_worker, initargs=(1,)) as pool:
        yield pool


def generate(spec: SplitSpec, root: str | Path, workers: int = 1, progress: bool = True, pool: Any = None,
             extractors: Sequence[FeatureExtractor] = (), without_pixels: str | None = None) -> Path:
    """Make sure the split exists under ``root``: reuse it, resume it, or generate it, with
    ``workers`` processes (or those of ``pool``, from ``worker_pool``), caching the features of
    ``extractors`` of every episode it renders. Another process generating the same split is
    waited for, and its split reused.

    ``without_pixels`` (the command that renders them back, which errors name), with
    ``extractors``, makes a new split without its pixels: they pass from the workers to the
    extractors and are not kept, so the split takes its joints, words and features' disk only
    (``mmlang.data.pixels`` renders them back, checked against the checksums recorded here)."""
    path = spec.directory(root)
    without_pixels = without_pixels if extractors else None  # nothing else would read them
    with space_errors_explained(path, f"split {spec.split}", spec.bytes_estimate(without_pixels is None)):
        make_once(path, (path / META_FILE).exists,
                  lambda: _generate(spec, path, workers, progress, pool, extractors, without_pixels), "generating")
    load_split(spec, root, verify=False)  # refuses a mismatching or broken one
    return path


def _caches_filled_alongside(stack: contextlib.ExitStack, path: Path,
                             extractors: Sequence[FeatureExtractor]) -> list[tuple[FeatureExtractor, TensorDict]]:
    """Each extractor's cache of the split at ``path``, locked for as long as ``stack`` lasts
    (as ``features.compute_features`` locks it), allocated if new."""
    caches = []
    for extractor in extractors:
        directory = cache_directory(path, extractor)
        directory.parent.mkdir(parents=True, exist_ok=True)
        stack.enter_context(folder_lock(directory))
        caches.append((extractor, open_cache(path, extractor)))
    return caches


def _allocate(spec: SplitSpec, path: Path, extractors: Sequence[FeatureExtractor], without_pixels: str | None) -> None:
    """Reserve the split's arrays (without pixels if ``without_pixels`` names how to render them
    back, recorded as ``mmlang.data.pixels.drop_pixels`` records it), then its spec, which lets work start."""
    for old in superseded(spec, path):
        log.warning("%s holds this split in an older data format, which this mmlang does not read (its labels are "
                    "not under the checksum); it is made anew in %s: delete %s to free its disk", old, path, old)
    check_space(spec.bytes_estimate(without_pixels is None), path, f"split {spec.split} ({spec.n_episodes} episodes)",
                "free space, lower data.episodes or the image size")
    allocate(spec, path, pixels=without_pixels is None)
    if without_pixels is not None:
        record_pixels_dropped(path, without_pixels, {e.digest: e.fingerprint for e in extractors})
    write_json_atomic(path / SPEC_FILE, spec.identity(), sort_keys=True)


def _generate(spec: SplitSpec, path: Path, workers: int, progress: bool, pool: Any,
              extractors: Sequence[FeatureExtractor], without_pixels: str | None) -> None:
    """Allocate the split (unless a run before did), render the episodes not yet done (caching
    their features as they arrive), finish. A split begun without pixels is finished without
    them, and there an episode is done only once its features are: one whose features were cut
    off is rendered again, as are the dataset card's sample episodes (their frames are not kept)."""
    if spec.renderer != renderer().identity:
        raise DatasetError(f"split {spec.split} asks for pixels rendered by {spec.renderer!r}, but this process "
                           f"renders with {renderer().describe()}; set VK_ICD_FILENAMES to that driver's ICD json, "
                           "or leave SplitSpec.renderer at its default")
    if not (path / SPEC_FILE).exists():
        _allocate(spec, path, extractors, without_pixels)
    plan = plan_split(spec.condition, spec.split, spec.n_episodes, spec.seed)
    start = time.perf_counter()
    with contextlib.ExitStack() as stack:
        caches = _caches_filled_alongside(stack, path, extractors)
        split, device = open_split(path), extraction_device()
        done = split[DONE].numpy().copy()
        kept = PIXELS in split.keys()
        samples = set() if kept else {e.index for e in sample_episodes(plan)}
        if not kept:
            for _, cache in caches:
                done &= cache[DONE].numpy()
        todo = [e for e in plan if not done[e.index] or e.index in samples]
        if len(todo) < len(plan):
            log.info("resuming %s: %d of %d episodes already on disk", path, len(plan) - len(todo), len(plan))
        token = uuid.uuid4().hex
        tasks = [_Task(str(path), token, spec.world, spec.max_frames, e) for e in todo]
        sample_frames: dict[int, np.ndarray] = {}
        with tqdm(total=len(plan), initial=len(plan) - len(todo), desc=spec.split + (" + features" if extractors else ""),
                  unit="ep", disable=not progress, dynamic_ncols=True) as bar:
            if pool is None and tasks:
                pool = stack.enter_context(worker_pool(workers))
            stop = stack.enter_context(ctrl_c_flag())
            results = map(_render, tasks) if pool is None else pool.imap_unordered(_render, tasks, chunksize=1)
            try:
                for index, length, _, passed_on in _until(stop, results, len(tasks)):
                    frames = split[PIXELS][index, :length] if passed_on is None else torch.from_numpy(passed_on)
                    for extractor, cache in caches:
                        cache_episode(cache, index, frames, extractor, device)
                    if index in samples:
                        sample_frames[index] = passed_on
                    bar.update()
            except KeyboardInterrupt:
                bar.close()
                raise interrupted_at(path, int(open_split(path)[DONE].sum()), len(plan), f"generating {spec.split}") from None
    _finish(spec, path, plan, time.perf_counter() - start, workers, None if kept else sample_frames)


def _until(stop: threading.Event, results: Iterator[Any], count: int) -> Iterator[Any]:
    """``count`` results of ``results`` (a pool's ``imap_unordered``, waited for a fraction of a
    second at a time, or a plain iterator), raising KeyboardInterrupt once ``stop`` is set."""
    wait = getattr(results, "next", None)
    for _ in range(count):
        while True:
            if stop.is_set():
                raise KeyboardInterrupt
            if wait is None:
                result = next(results)
                break
            try:
                result = wait(timeout=0.2)
                break
            except mp.TimeoutError:
                continue
        yield result
    if stop.is_set():
        raise KeyboardInterrupt


def generate_splits(specs: list[SplitSpec], root: str | Path, workers: int = 1, progress: bool = True,
                    extractors: Sequence[FeatureExtractor] = (), without_pixels: str | None = None) -> list[Path]:
    """``generate`` every split (caching the features of ``extractors`` as it goes, and without
    pixels where ``without_pixels`` says how to render them back), the missing ones sharing one
    pool of ``workers`` processes."""
    missing = any(not (spec.directory(root) / META_FILE).exists() for spec in specs)
    with worker_pool(workers if missing else 1) as pool:
        return [generate(spec, root, workers, progress, pool, extractors, without_pixels) for spec in specs]


def _finish(spec: SplitSpec, path: Path, plan: list[EpisodeSpec], seconds: float, workers: int,
            sample_frames: dict[int, np.ndarray] | None) -> None:
    """Write the metadata (marking the split complete) and the dataset card (its sample
    episodes' frames from the split, or ``sample_frames``)."""
    td = open_split(path)
    if not bool(td[DONE].all()):
        raise DatasetError(f"{path}: some episodes were not written")
    lengths = td[LENGTH].numpy()
    attempts = td[ATTEMPTS].numpy()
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
        "renderer": renderer().describe(),
        "versions": {"mmlang": __version__, "sapien": metadata.version("sapien"), "torch": torch.__version__},
        "episode_length": {"min": int(lengths.min()), "mean": float(lengths.mean()), "max": int(lengths.max())},
        "retries_per_action": {a: {"episodes": episodes[a], "failed_attempts": retries[a],
                                   "failure_rate": retries[a] / (retries[a] + episodes[a])} for a in episodes},
        "generation_seconds_last_run": seconds,
        "workers_last_run": workers,
    }
    write_card(path, meta, td, plan, sample_frames)
    write_json_atomic(path / META_FILE, meta, sort_keys=True)


"""Per-frame features of a split, computed once by a frozen network and cached beside the split.

A frozen backbone's features are the same every epoch, so the DataModule computes them once
per machine (in ``prepare_data``) and serves them like any other key. The cache lives in the
split's folder under ``features/<digest of the extractor's fingerprint>/``: its own
memory-mapped arrays, never written into the split itself. Like generation it is resumable
(episodes are marked done one by one) and checked (a CRC per episode; a cache made by another
extractor, or with changed bytes, is refused, not used), and like it the cache reserves its
disk blocks up front and is made by one process at a time (``storage.make_once``).

An episode's features are computed from its own frames alone, one extractor call per episode,
on one intra-op thread: a frame's bytes then never depend on which episodes were computed
beside it (a batch of one frame, which a chunk spanning episodes could leave, takes other
kernels) nor on the machine's core count (one thread sums in another order than two), so the
cache that generation fills as episodes arrive, in any order (``cache_episode``), is byte for
byte the one a second pass over the finished split makes (``compute_features``) on any
machine, and either finishes what the other began. One thread also leaves the other cores to
the generation workers beside it.
"""

from __future__ import annotations

import contextlib
import zlib
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Protocol

import numpy as np
import torch
from tensordict import TensorDict
from torch import Tensor
from tqdm.auto import tqdm

from mmlang.data.storage import (
    DATA_DIR,
    DatasetError,
    allocate_arrays,
    check_space,
    ctrl_c_flag,
    interrupted_at,
    make_once,
    open_arrays,
    open_split,
    require_pixels,
    space_errors_explained,
)
from mmlang.files import BrokenFileError, read_json, write_json_atomic
from mmlang.keys import CHECKSUM, DONE, LENGTH, MASK, PIXELS

FEATURES_DIR = "features"
#: The cache's array of per-frame features (beside its own CHECKSUM and DONE per episode).
FEATURES = "features"
INFO_FILE = "features.json"
CACHE_DTYPE = torch.float16
#: The intra-op threads a frozen feature is computed on (a CPU's; part of FEATURE_FORMAT).
FEATURE_THREADS = 1


class FeatureExtractor(Protocol):
    """What a model hands the data side to cache (e.g. a ``FrozenBackbone``)."""

    fingerprint: str
    digest: str
    feature_size: int

    def __call__(self, pixels: Tensor) -> Tensor:
        """``[N, H, W, 3]`` uint8 frames -> ``[N, feature_size]`` features."""


def cache_bytes(n_episodes: int, max_frames: int, feature_size: int) -> int:
    """The disk a cache of ``n_episodes`` x ``max_frames`` frames takes: features, checksums,
    done flags."""
    return n_episodes * max_frames * feature_size * CACHE_DTYPE.itemsize + n_episodes * (8 + 1)


def cache_directory(split_path: Path, extractor: FeatureExtractor) -> Path:
    return Path(split_path) / FEATURES_DIR / extractor.digest


def _info(extractor: FeatureExtractor) -> dict[str, object]:
    """What a cache records about its extractor; a cache whose record differs is foreign."""
    return {"fingerprint": extractor.fingerprint, "feature_size": extractor.feature_size, "dtype": str(CACHE_DTYPE)}


def _checksum(features: Tensor) -> int:
    return zlib.crc32(np.ascontiguousarray(features.numpy()).tobytes())


def compute_features(split_path: Path, extractor: FeatureExtractor, device: str | torch.device | None = None,
                     progress: bool = True) -> Path:
    """Make sure ``split_path`` has the extractor's features of every valid frame (padding
    frames stay zero); resume an interrupted cache (or finish one that generation began), keep
    a finished one, wait for (and reuse) one that another process is computing."""
    directory = cache_directory(split_path, extractor)
    split = open_split(Path(split_path))

    def finished() -> bool:
        return (directory / INFO_FILE).exists() and bool(_open_cache(directory, extractor)[DONE].all())

    def compute() -> None:
        require_pixels(Path(split_path), f"caching the features of {extractor.fingerprint}")
        _fill(split, open_cache(split_path, extractor), extractor, device, progress,
              f"features {Path(split_path).name}", directory)

    with space_errors_explained(directory, f"feature cache {directory.name}", _need(split, extractor)):
        make_once(directory, finished, compute, "caching features into")
    return directory


def _need(split: TensorDict, extractor: FeatureExtractor) -> int:
    return cache_bytes(*split[MASK].shape, extractor.feature_size)


def open_cache(split_path: Path, extractor: FeatureExtractor) -> TensorDict:
    """The extractor's cache of the split, writable in place: allocated (its disk checked and
    reserved) if no process began it yet. The caller holds the cache's lock (``folder_lock``)."""
    directory = cache_directory(split_path, extractor)
    if not (directory / INFO_FILE).exists():
        split = open_split(Path(split_path))
        n, t = split[MASK].shape
        check_space(_need(split, extractor), directory, f"feature cache {directory.name} of {Path(split_path).name}",
                    "free space, or cache fewer or smaller features")
        allocate_arrays(TensorDict({FEATURES: torch.zeros(n, t, extractor.feature_size, dtype=CACHE_DTYPE),
                                    CHECKSUM: torch.zeros(n, dtype=torch.int64),
                                    DONE: torch.zeros(n, dtype=torch.bool)}, batch_size=[n]), directory / DATA_DIR)
        write_json_atomic(directory / INFO_FILE, _info(extractor), sort_keys=True)
    return _open_cache(directory, extractor)


def extraction_device(device: str | torch.device | None = None) -> torch.device:
    """Where the extractor runs: ``device``, else the GPU if there is one."""
    return torch.device(device or ("cuda" if torch.cuda.is_available() else "cpu"))


def cache_episode(cache: TensorDict, index: int, frames: Tensor, extractor: FeatureExtractor,
                  device: torch.device) -> int:
    """Compute and store the features of episode ``index`` from its valid ``frames``, in one
    extractor call on ``FEATURE_THREADS``, marking it done last; returns its number of frames."""
    with _threads(FEATURE_THREADS):
        cache[FEATURES][index, :len(frames)] = extractor(frames.to(device)).to("cpu", CACHE_DTYPE)
    cache[CHECKSUM][index] = _checksum(cache[FEATURES][index])
    cache[DONE][index] = True  # last: an episode counts once all of it is on disk
    return len(frames)


@contextlib.contextmanager
def _threads(count: int) -> Iterator[None]:
    """PyTorch's intra-op threads set to ``count`` meanwhile."""
    before = torch.get_num_threads()
    torch.set_num_threads(count)
    try:
        yield
    finally:
        torch.set_num_threads(before)


def _fill(split: TensorDict, cache: TensorDict, extractor: FeatureExtractor, device: str | torch.device | None,
          progress: bool, desc: str, directory: Path) -> None:
    """Compute the features of the episodes not yet done in ``cache``, marking each done."""
    todo = [i for i in range(cache.shape[0]) if not bool(cache[DONE][i])]
    device = extraction_device(device)
    with tqdm(total=int(split[LENGTH][todo].sum()) if todo else 0, desc=desc, unit="frame", disable=not progress,
              dynamic_ncols=True) as bar, ctrl_c_flag() as stop:
        try:
            for i in todo:
                if stop.is_set():
                    raise KeyboardInterrupt
                bar.update(cache_episode(cache, i, split[PIXELS][i, :int(split[LENGTH][i])], extractor, device))
        except KeyboardInterrupt:
            bar.close()
            raise interrupted_at(directory, int(cache[DONE].sum()), cache.shape[0], desc) from None


def _open_cache(directory: Path, extractor: FeatureExtractor) -> TensorDict:
    """The cache's arrays, writable in place, once its record says ``extractor`` made it."""
    fix = f"delete {directory} and rerun the same command (it computes the cache again)"
    stored = read_json(directory / INFO_FILE, fix, required=("fingerprint",))
    if stored != _info(extractor):
        raise DatasetError(f"feature cache {directory} was made by another extractor ({stored['fingerprint']}); "
                           f"delete {directory} and rerun")
    return open_arrays(directory / DATA_DIR, (FEATURES, CHECKSUM, DONE), "feature cache", fix)


def finished_caches(split_path: Path) -> dict[str, str]:
    """The split's finished feature caches, whatever their extractor: digest -> fingerprint."""
    finished = {}
    for info in sorted((Path(split_path) / FEATURES_DIR).glob(f"*/{INFO_FILE}")):
        try:
            fingerprint = read_json(info, "", required=("fingerprint",))["fingerprint"]
            done = open_arrays(info.parent / DATA_DIR, (DONE,), "feature cache", "")[DONE]
        except (DatasetError, BrokenFileError):
            continue
        if bool(done.all()):
            finished[info.parent.name] = fingerprint
    return finished


def load_features(split_path: Path, extractor: FeatureExtractor, verify: bool = True) -> Tensor:
    """The cached ``[N, T, feature_size]`` features (memory-mapped), refusing an unfinished,
    foreign or corrupted cache."""
    directory = cache_directory(split_path, extractor)
    rerun = "rerun the same command to finish it (prepare_data computes it)"
    if not (directory / INFO_FILE).exists():
        raise DatasetError(f"no feature cache at {directory}; {rerun}")
    cache = _open_cache(directory, extractor)
    if not bool(cache[DONE].all()):
        raise DatasetError(f"feature cache {directory} is incomplete; {rerun}")
    if verify:
        for i in range(cache.shape[0]):
            if _checksum(cache[FEATURES][i]) != int(cache[CHECKSUM][i]):
                raise DatasetError(f"episode {i} of the feature cache {directory} is corrupted (checksum mismatch); "
                                   f"delete {directory} and rerun")
    return cache[FEATURES]


def with_features(split: TensorDict, split_path: Path, extractors: Mapping[str, FeatureExtractor],
                  verify: bool = True) -> TensorDict:
    """The split's arrays plus each extractor's cached features under its batch key."""
    if not extractors:
        return split
    return split.clone(recurse=False).update(
        {key: load_features(split_path, extractor, verify) for key, extractor in extractors.items()})

"""Dropping a split's pixels once its frozen features are cached, and rendering them back.

At 128x72 nearly all of a split's bytes are pixels (a 7500-episode condition is about 9 GB),
and a model that reads cached features never touches them. ``drop_pixels`` keeps everything
else (joints, words, lengths, the per-episode checksums, the spec that plans every episode)
and records how to get the pixels back; ``restore_pixels`` renders the split again from its
plan and swaps the pixels in only if every episode's checksum is the one recorded when it was
first generated, so the restored split is byte for byte the generated one.

Both build the split's next arrays beside the current ones and swap them in by renames that
``storage.swap_in_next_arrays`` finishes if they are cut off: a crash or Ctrl-C at any point
loses nothing, and the same command run again completes the work.
"""

from __future__ import annotations

import logging
import os
import shlex
import shutil
from collections.abc import Sequence
from pathlib import Path

import torch
from tensordict import TensorDict

from mmlang.data.features import finished_caches
from mmlang.data.generate import generate
from mmlang.data.storage import (
    DATA_DIR,
    META_FILE,
    NEXT_DATA_DIR,
    OLD_DATA_DIR,
    PIXELS_DROPPED_FILE,
    DatasetError,
    SplitSpec,
    folder_lock,
    load_split,
    open_split,
    pixels_dropped,
    record_pixels_dropped,
    swap_in_next_arrays,
)
from mmlang.files import human_bytes
from mmlang.keys import CHECKSUM, PIXELS, PIXELS_CHECKSUM

log = logging.getLogger(__name__)

#: Where ``restore_pixels`` renders a split again, under the data root (resumable there).
RESTORING_DIR = ".restoring"


def restore_command(overrides: Sequence[str]) -> str:
    """The command that renders a split's dropped pixels back: tools/pixels.py composes the
    training config, so the overrides of the command that made (or dropped) them name the same
    splits."""
    kept = [o for o in overrides if not o.startswith("action=")]
    return " ".join([".venv/bin/python tools/pixels.py action=restore", *map(shlex.quote, kept)])


def _pixels_file(folder: Path) -> Path:
    return folder / f"{PIXELS}.memmap"  # tensordict keeps each leaf in <key>.memmap


def _synced(folder: Path) -> Path:
    """``folder`` with every file's bytes on disk (before the originals go)."""
    for file in folder.iterdir():
        with open(file, "rb+") as handle:
            os.fsync(handle.fileno())
    return folder


def _swap(path: Path, staged: Path) -> None:
    """Make ``staged`` (complete arrays, on disk) the split's arrays: staged -> next, current
    -> old, next -> current, old removed; ``swap_in_next_arrays`` finishes it after a crash."""
    if staged != path / NEXT_DATA_DIR:
        shutil.rmtree(path / NEXT_DATA_DIR, ignore_errors=True)
        staged.rename(path / NEXT_DATA_DIR)
    (path / DATA_DIR).rename(path / OLD_DATA_DIR)
    swap_in_next_arrays(path)


def drop_pixels(spec: SplitSpec, root: str | Path, restore_command: str) -> int:
    """Delete the pixels of the finished split ``spec`` under ``root``, which must have a
    finished feature cache; returns the bytes freed (0 if they were already dropped).
    ``restore_command`` is what an error names to get them back. Holds the split's lock."""
    path = spec.directory(root)
    if not (path / META_FILE).exists():
        raise DatasetError(f"{path} is not a finished split; generate it first (python tools/generate.py)")
    with folder_lock(path):
        swap_in_next_arrays(path)
        if not _pixels_file(path / DATA_DIR).exists():
            return 0
        caches = finished_caches(path)
        if not caches:
            raise DatasetError(f"{path} has no finished feature cache, so its pixels are all it has; cache "
                               "features first (train.py does, in prepare_data) and drop the pixels then")
        kept = load_split(spec, root, verify=True).exclude(PIXELS)  # the pixels go only if they are the recorded ones
        freed = _pixels_file(path / DATA_DIR).stat().st_size
        staged = path / NEXT_DATA_DIR
        shutil.rmtree(staged, ignore_errors=True)
        TensorDict({k: v.clone() for k, v in kept.items()}, batch_size=kept.batch_size).memmap(prefix=staged)
        copy = TensorDict.load_memmap(_synced(staged))
        if any(not torch.equal(copy[k], kept[k]) for k in kept.keys()):
            raise DatasetError(f"the copy of {path}'s arrays in {staged} differs from them; nothing was dropped")
        record_pixels_dropped(path, restore_command, caches)
        _swap(path, staged)
    log.info("dropped the pixels of %s (%s freed; feature caches kept: %s)", path, human_bytes(freed),
             ", ".join(caches.values()))
    return freed


def restore_pixels(spec: SplitSpec, root: str | Path, workers: int = 1, progress: bool = True) -> Path:
    """Render the dropped pixels of ``spec``'s split again (resumable, under
    ``<root>/.restoring``) and swap them in once every episode's checksum equals the recorded
    one; a split that has its pixels is left as it is. Holds the split's lock; returns its path."""
    root = Path(root)
    path = spec.directory(root)
    rendered = spec.directory(root / RESTORING_DIR)
    with folder_lock(path):
        swap_in_next_arrays(path)
        if not pixels_dropped(path):
            return path
        if _pixels_file(path / NEXT_DATA_DIR).exists():  # checked and staged before a cut-off swap
            _swap(path, path / NEXT_DATA_DIR)
        if not _pixels_file(path / DATA_DIR).exists():
            generate(spec, root / RESTORING_DIR, workers=workers, progress=progress)
            recorded, again = open_split(path), open_split(rendered)
            differ = torch.nonzero((recorded[CHECKSUM] != again[CHECKSUM])
                                   | (recorded[PIXELS_CHECKSUM] != again[PIXELS_CHECKSUM])).flatten().tolist()
            if differ:
                raise DatasetError(
                    f"the pixels rendered again for {path} differ from the generated ones in {len(differ)} of "
                    f"{spec.n_episodes} episodes (first: {differ[:5]}): the renderer or the simulator changed "
                    f"since. The split keeps its feature caches; to read pixels, delete {path} and generate it "
                    f"anew. The rendering is left in {rendered}")
            _swap(path, _synced(rendered / DATA_DIR))
        shutil.rmtree(path / NEXT_DATA_DIR, ignore_errors=True)  # what a drop cut off while staging left
        shutil.rmtree(rendered, ignore_errors=True)
        (path / PIXELS_DROPPED_FILE).unlink()
    load_split(spec, root, verify=True)
    log.info("restored the pixels of %s", path)
    return path

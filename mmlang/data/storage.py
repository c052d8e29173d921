"""On-disk datasets: one memory-mapped TensorDict per split, addressed by its content.

A split's directory name is a hash of everything that decides its bytes (the interactions it
draws from, sizes, seed, world, data format), so the same request is generated once and
reused, and a changed request never silently picks up stale data. Episodes are written into
preallocated slots and marked done one by one, which makes generation resumable. The slots'
disk blocks are reserved when they are made, so a disk that fills up fails there, with a
message, and never later in a write into the memory map (which would die of SIGBUS). One
process at a time makes a folder (``make_once``): another waits for it and reuses its work.
"""

from __future__ import annotations

import contextlib
import dataclasses
import errno
import hashlib
import json
import logging
import os
import shutil
import signal
import socket
import threading
import zlib
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from filelock import FileLock, Timeout
from tensordict import TensorDict

from mmlang.data.conditions import TEST_SPLITS, Condition, assert_no_held_out, plan_split
from mmlang.files import SPACE_ERRORS, DiskFullError, human_bytes, read_json, write_atomic, write_json_atomic
from mmlang.keys import (
    ATTEMPTS,
    CHECKSUM,
    DISTRACTOR,
    DONE,
    INTERACTION,
    JOINTS,
    LENGTH,
    MASK,
    PIXELS,
    PIXELS_CHECKSUM,
    RECORD_KEYS,
    SPLIT_KEYS,
    WORD,
)
from mmlang.sim.arm import N_ARM_JOINTS
from mmlang.sim.vulkan import renderer
from mmlang.sim.world import CameraConfig, WorldConfig

#: Bump when the simulator or the layout changes what a spec's bytes are (6: every array under
#: a checksum, the pixels under their own).
DATA_FORMAT = 6
SPEC_FILE = "spec.json"
META_FILE = "metadata.json"
DATA_DIR = "episodes"
#: Present while a split's pixels are dropped (``mmlang.data.pixels``): what was dropped, how to restore.
PIXELS_DROPPED_FILE = "pixels_dropped.json"
#: Where ``mmlang.data.pixels`` builds a split's next arrays, and moves its current ones, in a swap.
NEXT_DATA_DIR, OLD_DATA_DIR = "episodes.next", "episodes.old"

log = logging.getLogger(__name__)


class DatasetError(RuntimeError):
    """A dataset on disk is incomplete, corrupted or not the one requested."""


class WorkInterrupted(KeyboardInterrupt):
    """Ctrl-C in the middle of generating a split or caching its features; the message says what
    is on disk and that the same command resumes (the entry points print it as one line)."""


def interrupted_at(path: Path, done: int, total: int, what: str) -> WorkInterrupted:
    """The interruption of ``what`` at ``path`` with ``done`` of ``total`` episodes kept."""
    return WorkInterrupted(f"{what}: {done} of {total} episodes are on disk in {path}; run the same command again "
                           "to resume from there")


@contextlib.contextmanager
def ctrl_c_flag() -> Iterator[threading.Event]:
    """An event that Ctrl-C sets while long work runs (generation, feature caching), which its
    loop reads between episodes, in place of the KeyboardInterrupt Python raises wherever the
    main thread is: raised inside a finalizer (the garbage collector runs often there) that one is
    printed and ignored, and the work would go on. Off the main thread: Python's own handling."""
    stop = threading.Event()
    if threading.current_thread() is not threading.main_thread():
        yield stop
        return
    previous = signal.signal(signal.SIGINT, lambda *_: stop.set())
    try:
        yield stop
    finally:
        signal.signal(signal.SIGINT, previous)



@dataclass(frozen=True)
class SplitSpec:
    """Everything that decides a split's content."""

    condition: Condition
    split: str
    n_episodes: int
    seed: int = 0
    world: WorldConfig = dataclasses.field(default_factory=WorldConfig)
    max_frames: int = 40
    #: Which driver renders the pixels (``mmlang.sim.vulkan``): pixels differ between renderers,
    #: so a SwiftShader split is never reused as a lavapipe one.
    renderer: str = dataclasses.field(default_factory=lambda: renderer().identity)

    def __post_init__(self) -> None:
        if self.n_episodes < 1:
            raise ValueError(f"n_episodes for split {self.split!r} must be at least 1, got {self.n_episodes}")
        plan_split(self.condition, self.split, 1, self.seed)  # fails early on an impossible request

    def identity(self) -> dict[str, Any]:
        """The content-defining fields. Test splits depend only on the test interactions, so
        every condition with the same held-out and constant sets shares them."""
        condition = self.condition.to_dict()
        if self.split in TEST_SPLITS:
            condition = {k: condition[k] for k in ("held_out", "constant")}
        return {"format": DATA_FORMAT, "condition": condition, "split": self.split,
                "n_episodes": self.n_episodes, "seed": self.seed, "max_frames": self.max_frames,
                "world": dataclasses.asdict(self.world), "renderer": self.renderer}

    @property
    def digest(self) -> str:
        return hashlib.blake2b(json.dumps(self.identity(), sort_keys=True).encode(), digest_size=6).hexdigest()

    def directory(self, root: str | Path) -> Path:
        """Where the split lives: shared test sets under ``tests/``, others under the condition."""
        group = "tests" if self.split in TEST_SPLITS else self.condition.name
        return Path(root) / group / f"{self.split}-{self.digest}"

    def bytes_estimate(self, pixels: bool = True) -> int:
        """The disk the split's arrays take (``pixels=False``: made without its pixels)."""
        cam = self.world.camera
        per_frame = cam.height * cam.width * 3 * pixels + N_ARM_JOINTS * 4 + 8 + 1
        return self.n_episodes * (self.max_frames * per_frame + 64)


def rendered_by(spec: SplitSpec, wanted: str, root: str | Path) -> SplitSpec:
    """``spec`` for the pixels of the renderer ``wanted``, without starting a Vulkan device:
    ``wanted`` is a renderer identity (``lavapipe vulkan 1.4.305``), taken as it is, or a kind
    (``lavapipe``, ``nvidia``, ``swiftshader``), resolved to the one identity of that kind whose
    split of this content is on disk under ``root`` (so a GPU node can read data a CPU machine
    made). A kind with no such split, or with several, is refused, naming what is there."""
    if " " in wanted:
        return dataclasses.replace(spec, renderer=wanted)
    group = spec.directory(root).parent
    # as spec.json stores it (JSON types), so that it compares equal to what is read back
    same_content = json.loads(json.dumps({k: v for k, v in spec.identity().items() if k != "renderer"}))
    found = set()
    for spec_file in group.glob(f"{spec.split}-*/{SPEC_FILE}"):
        try:
            identity = json.loads(spec_file.read_text())
        except (OSError, ValueError):
            continue
        if {k: v for k, v in identity.items() if k != "renderer"} == same_content:
            found.add(identity["renderer"])
    matching = sorted(r for r in found if r.split(" ", 1)[0] == wanted)
    if len(matching) != 1:
        there = ", ".join(sorted(found)) or "none"
        raise DatasetError(
            f"data.renderer={wanted!r}: {'no' if not matching else 'several'} {spec.split} splits of this content "
            f"rendered by {wanted} under {group} (renderers there: {there}); name a full identity "
            "(data.renderer='<kind> vulkan <version>'), or null for this machine's renderer (generating if missing)")
    return dataclasses.replace(spec, renderer=matching[0])


def superseded(spec: SplitSpec, path: Path) -> list[Path]:
    """Folders beside ``path`` (``spec``'s) holding its content in an older data format: never
    read (their digests differ), so a user is told they can go."""
    group = Path(path).parent
    wanted = json.loads(json.dumps({k: v for k, v in spec.identity().items() if k != "format"}))
    older = []
    for spec_file in sorted(group.glob(f"{spec.split}-*/{SPEC_FILE}")):
        try:
            identity = json.loads(spec_file.read_text())
        except (OSError, ValueError):
            continue
        if identity.get("format", DATA_FORMAT) < DATA_FORMAT and {k: v for k, v in identity.items() if k != "format"} == wanted:
            older.append(spec_file.parent)
    return older


def world_from_config(width: int, height: int, **camera: Any) -> WorldConfig:
    """The default world with the camera resolution (and any camera fields) overridden."""
    return WorldConfig(camera=CameraConfig(width=width, height=height, **camera))


def allocate(spec: SplitSpec, path: Path, pixels: bool = True) -> TensorDict:
    """Preallocate the split's memory-mapped arrays (zeros, no episode done) in ``path``; all
    but the pixels with ``pixels=False``."""
    cam, n, t = spec.world.camera, spec.n_episodes, spec.max_frames
    empty = TensorDict({
        **({PIXELS: torch.zeros(n, t, cam.height, cam.width, 3, dtype=torch.uint8)} if pixels else {}),
        JOINTS: torch.zeros(n, t, N_ARM_JOINTS, dtype=torch.float32),
        WORD: torch.zeros(n, t, dtype=torch.int64),
        MASK: torch.zeros(n, t, dtype=torch.bool),
        INTERACTION: torch.zeros(n, 3, dtype=torch.int64),
        DISTRACTOR: torch.zeros(n, 2, dtype=torch.int64),
        LENGTH: torch.zeros(n, dtype=torch.int64),
        ATTEMPTS: torch.zeros(n, dtype=torch.int64),
        CHECKSUM: torch.zeros(n, dtype=torch.int64),
        PIXELS_CHECKSUM: torch.zeros(n, dtype=torch.int64),
        DONE: torch.zeros(n, dtype=torch.bool),
    }, batch_size=[n])
    return allocate_arrays(empty, path / DATA_DIR)


def allocate_arrays(empty: TensorDict, folder: Path) -> TensorDict:
    """``empty.memmap_like(folder)`` on files whose blocks are reserved first: a memory-mapped
    file grown sparse dies of SIGBUS when a later write finds the disk full, a reserved one
    fails here with an OSError. Whatever ``folder`` held is removed: arrays are allocated
    before the record that lets work start on them (``spec.json``, ``features.json``) is
    written, so what is there without it was left by an allocation that was cut off."""
    shutil.rmtree(folder, ignore_errors=True)
    folder.mkdir(parents=True)
    try:
        for key, value in empty.items():  # tensordict maps each leaf from <key>.memmap, as it is
            with open(folder / f"{key}.memmap", "wb") as file:
                os.posix_fallocate(file.fileno(), 0, value.numel() * value.element_size())
        return empty.memmap_like(folder)
    except OSError:
        shutil.rmtree(folder, ignore_errors=True)  # the space goes back now, and the message says what is free
        raise


def existing_ancestor(path: Path) -> Path:
    """The nearest folder at or above ``path`` that exists: where its files will take space."""
    path = path.absolute()
    return next(p for p in (path, *path.parents) if p.exists())


def check_space(need: int, target: Path, what: str, fix: str) -> None:
    """Refuse, before any slow step, to start ``what`` (about ``need`` bytes in ``target``)
    on a disk that cannot hold it."""
    where = existing_ancestor(target)
    free = shutil.disk_usage(where).free
    log.info("%s: about %s on disk, %s free under %s", what, human_bytes(need), human_bytes(free), where)
    if need > free * 0.95:
        raise DatasetError(f"{what} needs about {human_bytes(need)} but only {human_bytes(free)} are free under "
                           f"{where}; {fix}")


@contextlib.contextmanager
def space_errors_explained(target: Path, what: str, need: int) -> Iterator[None]:
    """Turn a write into ``target`` that fails for lack of space into a ``DiskFullError`` that
    names the folder, the need and the free space, and says that a rerun resumes."""
    try:
        yield
    except OSError as error:
        if error.errno not in SPACE_ERRORS:
            raise
        free = shutil.disk_usage(existing_ancestor(target)).free
        limit = " (or raise the file-size limit, ulimit -f)" if error.errno == errno.EFBIG else ""
        raise DiskFullError(error.errno, f"{what} ran out of space writing {target.absolute()} "
                            f"({os.strerror(error.errno)}): it needs about {human_bytes(need)} and "
                            f"{human_bytes(free)} are free there; free space on that disk{limit} and rerun the "
                            "same command, it resumes where it stopped") from error


def folder_lock(path: Path) -> FileLock:
    """The lock of the folder ``path`` (``<path>.lock``), one per process and re-entrant, so a
    holder may call what takes it again."""
    return FileLock(path.with_name(f"{path.name}.lock"), is_singleton=True)


def make_once(path: Path, finished: Callable[[], bool], make: Callable[[], None], doing: str) -> None:
    """``make()`` the folder ``path`` unless ``finished()``, holding ``<path>.lock`` meanwhile:
    a second process making the same folder waits (and logs for whom), then reuses what the
    first made, or resumes it if the first was killed (the lock goes with its holder)."""
    if finished():
        return
    path.parent.mkdir(parents=True, exist_ok=True)
    lock = folder_lock(path)
    holder = path.with_name(f"{path.name}.lock.holder")
    try:
        lock.acquire(timeout=0)
    except Timeout:
        try:
            who = holder.read_text()
        except FileNotFoundError:  # the holder is just starting, or finishing
            who = "another process"
        log.info("waiting for %s %s %s", who, doing, path)
        lock.acquire()
    try:
        write_atomic(holder, f"pid {os.getpid()} on {socket.gethostname()}")
        if finished():
            log.info("reused %s, made by another process", path)
        else:
            make()
    finally:
        holder.unlink(missing_ok=True)
        lock.release()


def episode_checksum(td: TensorDict, index: int, keys: Iterable[str] = RECORD_KEYS) -> int:
    """CRC32 of episode ``index``'s arrays ``keys`` (by default all but its pixels, whose
    checksum is ``pixels_checksum``): detects bytes changed on disk."""
    crc = 0
    for key in keys:
        crc = zlib.crc32(np.ascontiguousarray(td[key][index].numpy()).tobytes(), crc)
    return crc


def pixels_checksum(td: TensorDict, index: int) -> int:
    """CRC32 of episode ``index``'s frames."""
    return episode_checksum(td, index, (PIXELS,))


def frames_checksum(frames: np.ndarray, max_frames: int) -> int:
    """``pixels_checksum`` of an episode slot holding ``frames`` (``[n, H, W, 3]``), the rest
    of its ``max_frames`` zero: the checksum of pixels that are not kept."""
    frames = np.ascontiguousarray(frames)
    return zlib.crc32(bytes((max_frames - frames.shape[0]) * frames[0].nbytes), zlib.crc32(frames.tobytes()))


def stamp_checksums(td: TensorDict, index: int, frames: np.ndarray | None = None) -> None:
    """Record both checksums of episode ``index``, whose arrays are all written (its pixels
    too, or, for a split made without them, given as ``frames``)."""
    td[CHECKSUM][index] = episode_checksum(td, index)
    td[PIXELS_CHECKSUM][index] = pixels_checksum(td, index) if frames is None else frames_checksum(frames, td[MASK].shape[1])


def verify_checksums(td: TensorDict, path: Path, fix: str, pixels: bool = True) -> None:
    """Refuse the split at ``path`` if any episode's arrays (and, with ``pixels``, its frames)
    are not the bytes recorded when it was made, naming the episode, the arrays and ``fix``."""
    for i in range(td.shape[0]):
        if episode_checksum(td, i) != int(td[CHECKSUM][i]):
            raise DatasetError(f"episode {i} of {path} is corrupted: its {', '.join(RECORD_KEYS)} arrays are not the "
                               f"bytes recorded when it was generated (checksum mismatch in {path / DATA_DIR}); {fix}")
        if pixels and pixels_checksum(td, i) != int(td[PIXELS_CHECKSUM][i]):
            raise DatasetError(f"episode {i} of {path} is corrupted: its pixels are not the frames recorded when it "
                               f"was generated (checksum mismatch in {path / DATA_DIR / (PIXELS + '.memmap')}); {fix}")


def open_arrays(folder: Path, keys: Iterable[str], what: str, fix: str) -> TensorDict:
    """The memory-mapped arrays in ``folder``, writable in place; damaged or incomplete files
    raise a ``DatasetError`` that names ``what`` and ``fix``."""
    try:
        td = TensorDict.load_memmap(folder)
        missing = sorted(set(keys) - set(td.keys()))
        if missing:
            raise KeyError(f"missing arrays {missing}")
        return td
    except Exception as error:  # noqa: BLE001  (any failure here means the files are damaged)
        raise DatasetError(f"{what} at {folder.parent} cannot be read ({error}); {fix}") from error


def record_pixels_dropped(path: Path, restore_command: str, feature_caches: dict[str, str]) -> None:
    """Mark the split at ``path`` as keeping everything but its pixels: ``restore_command``
    renders them back (``require_pixels`` names it), ``feature_caches`` (digest -> fingerprint)
    are what it is read through."""
    write_json_atomic(Path(path) / PIXELS_DROPPED_FILE, {"restore": restore_command, "feature_caches": feature_caches},
                      sort_keys=True)


def pixels_dropped(path: Path) -> bool:
    """Whether the split at ``path`` keeps everything but its pixels (``mmlang.data.pixels``)."""
    return (Path(path) / PIXELS_DROPPED_FILE).exists()


def require_pixels(path: Path, why: str) -> None:
    """Refuse, naming the way back, to read the pixels of a split that dropped them."""
    if pixels_dropped(path):
        record = read_json(Path(path) / PIXELS_DROPPED_FILE, f"delete {path} and generate it again")
        raise DatasetError(f"{why} needs the pixels of {path}, which were dropped to save disk once its features "
                           f"were cached; render them again (checked byte for byte against the recorded checksums): "
                           f"{record['restore']}")


def swap_in_next_arrays(path: Path) -> None:
    """Finish a swap of ``path``'s arrays that ``mmlang.data.pixels`` began (holding the
    folder's lock): its next arrays, complete once the old ones are moved aside, replace them.
    A no-op when none is pending, so a swap cut off at any point is finished by the next open."""
    data, staged, old = path / DATA_DIR, path / NEXT_DATA_DIR, path / OLD_DATA_DIR
    if not old.is_dir():
        return
    with folder_lock(path):
        if staged.is_dir() and old.is_dir() and not data.exists():
            staged.rename(data)
        if old.is_dir() and data.is_dir():
            shutil.rmtree(old)


def open_split(path: Path) -> TensorDict:
    """The split's memory-mapped TensorDict, writable in place (without pixels where they were
    dropped: ``pixels_dropped``)."""
    swap_in_next_arrays(path)
    keys = SPLIT_KEYS - {PIXELS} if pixels_dropped(path) else SPLIT_KEYS
    return open_arrays(path / DATA_DIR, keys, "dataset", "delete the folder and generate it again "
                       "(python tools/generate.py ...)")


def load_split(spec: SplitSpec, root: str | Path, verify: bool = True) -> TensorDict:
    """Load a finished split, refusing anything incomplete, corrupted or mismatching."""
    path = spec.directory(root)
    regenerate = f"delete {path} and rerun generation (python tools/generate.py or train.py)"
    if not (path / SPEC_FILE).exists():
        raise DatasetError(f"no dataset at {path}; generate it first (python tools/generate.py)")
    stored = read_json(path / SPEC_FILE, regenerate)
    if stored != json.loads(json.dumps(spec.identity())):
        if isinstance(stored, dict) and stored.get("format") != DATA_FORMAT:
            raise DatasetError(f"dataset at {path} has data format {stored.get('format')}, written by an older mmlang; "
                               f"this one reads format {DATA_FORMAT} (every array under a checksum): {regenerate}")
        raise DatasetError(f"dataset at {path} was made from a different spec; {regenerate}")
    if not (path / META_FILE).exists():
        raise DatasetError(f"dataset at {path} is incomplete (generation was interrupted); rerun the same "
                           "generation command to resume it")
    read_json(path / META_FILE, regenerate, required=("spec", "episodes"))
    td = open_split(path)
    if td.batch_size != torch.Size([spec.n_episodes]) or not bool(td[DONE].all()):
        raise DatasetError(f"dataset at {path} has missing episodes; {regenerate}")
    if verify:  # dropped pixels are checked against their checksums when they are rendered back
        verify_checksums(td, path, regenerate, pixels=not pixels_dropped(path))
    if spec.split not in TEST_SPLITS:
        assert_no_held_out(spec.condition, td[INTERACTION].tolist())
    return td


"""On-disk datasets: one memory-mapped TensorDict per split, addressed by its content.

A split's directory name is a hash of everything that decides its bytes (the interactions it
draws from, sizes, seed, world, data format), so the same request is generated once and
reused, and a changed request never silently picks up stale data. Episodes are written into
preallocated slots and marked done one by one, which makes generation resumable.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import zlib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from tensordict import TensorDict

from mmlang.data.conditions import TEST_SPLITS, Condition, assert_no_held_out, plan_split
from mmlang.keys import ATTEMPTS, CHECKSUM, DISTRACTOR, DONE, INTERACTION, JOINTS, LENGTH, MASK, PIXELS, SPLIT_KEYS, WORD
from mmlang.sim.arm import N_ARM_JOINTS
from mmlang.sim.vulkan import renderer
from mmlang.sim.world import CameraConfig, WorldConfig

#: Bump when the simulator or the layout changes what a spec's bytes are.
DATA_FORMAT = 5
SPEC_FILE = "spec.json"
META_FILE = "metadata.json"
DATA_DIR = "episodes"


class DatasetError(RuntimeError):
    """A dataset on disk is incomplete, corrupted or not the one requested."""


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

    def bytes_estimate(self) -> int:
        cam = self.world.camera
        per_frame = cam.height * cam.width * 3 + N_ARM_JOINTS * 4 + 8 + 1
        return self.n_episodes * (self.max_frames * per_frame + 64)


def world_from_config(width: int, height: int, **camera: Any) -> WorldConfig:
    """The default world with the camera resolution (and any camera fields) overridden."""
    return WorldConfig(camera=CameraConfig(width=width, height=height, **camera))


def allocate(spec: SplitSpec, path: Path) -> TensorDict:
    """Preallocate the split's memory-mapped arrays (zeros, no episode done) in ``path``."""
    cam, n, t = spec.world.camera, spec.n_episodes, spec.max_frames
    empty = TensorDict({
        PIXELS: torch.zeros(n, t, cam.height, cam.width, 3, dtype=torch.uint8),
        JOINTS: torch.zeros(n, t, N_ARM_JOINTS, dtype=torch.float32),
        WORD: torch.zeros(n, t, dtype=torch.int64),
        MASK: torch.zeros(n, t, dtype=torch.bool),
        INTERACTION: torch.zeros(n, 3, dtype=torch.int64),
        DISTRACTOR: torch.zeros(n, 2, dtype=torch.int64),
        LENGTH: torch.zeros(n, dtype=torch.int64),
        ATTEMPTS: torch.zeros(n, dtype=torch.int64),
        CHECKSUM: torch.zeros(n, dtype=torch.int64),
        DONE: torch.zeros(n, dtype=torch.bool),
    }, batch_size=[n])
    return empty.memmap_like(path / DATA_DIR)


def episode_checksum(td: TensorDict, index: int) -> int:
    """CRC32 of one episode's frames, joints and words: detects bytes changed on disk."""
    crc = 0
    for key in (PIXELS, JOINTS, WORD):
        crc = zlib.crc32(np.ascontiguousarray(td[key][index].numpy()).tobytes(), crc)
    return crc


def open_split(path: Path) -> TensorDict:
    """The split's memory-mapped TensorDict, writable in place."""
    try:
        td = TensorDict.load_memmap(path / DATA_DIR)
        missing = sorted(SPLIT_KEYS - set(td.keys()))
        if missing:
            raise KeyError(f"missing arrays {missing}")
        return td
    except Exception as error:  # noqa: BLE001  (any failure here means the files are damaged)
        raise DatasetError(f"dataset at {path} cannot be read ({error}); delete the folder and "
                           "generate it again (python tools/generate.py ...)") from error


def write_json(path: Path, payload: dict[str, Any]) -> None:
    """Atomically write ``payload`` as JSON (a crash never leaves half a file)."""
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps(payload, indent=2, sort_keys=True))
    tmp.replace(path)


def load_split(spec: SplitSpec, root: str | Path, verify: bool = True) -> TensorDict:
    """Load a finished split, refusing anything incomplete, corrupted or mismatching."""
    path = spec.directory(root)
    regenerate = f"delete {path} and rerun generation (python tools/generate.py or train.py)"
    if not (path / SPEC_FILE).exists():
        raise DatasetError(f"no dataset at {path}; generate it first (python tools/generate.py)")
    if json.loads((path / SPEC_FILE).read_text()) != json.loads(json.dumps(spec.identity(), sort_keys=True)):
        raise DatasetError(f"dataset at {path} was made from a different spec; {regenerate}")
    if not (path / META_FILE).exists():
        raise DatasetError(f"dataset at {path} is incomplete (generation was interrupted); rerun the same "
                           "generation command to resume it")
    td = open_split(path)
    if td.batch_size != torch.Size([spec.n_episodes]) or not bool(td[DONE].all()):
        raise DatasetError(f"dataset at {path} has missing episodes; {regenerate}")
    if verify:
        for i in range(spec.n_episodes):
            if episode_checksum(td, i) != int(td[CHECKSUM][i]):
                raise DatasetError(f"episode {i} of {path} is corrupted (checksum mismatch); {regenerate}")
    if spec.split not in TEST_SPLITS:
        assert_no_held_out(spec.condition, td[INTERACTION].tolist())
    return td


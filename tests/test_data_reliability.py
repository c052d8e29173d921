"""Datasets and feature caches against a full disk, broken files and a second process, with real
files, real processes and real SAPIEN episodes (tiny images): space is checked before work
starts and reserved when arrays are allocated, a write that fails for space ends the process
with a message (not a signal) and the rerun resumes to the same bytes, a broken record is named
with its fix, and two processes making the same split or cache make it once."""

from __future__ import annotations

import inspect
import json
import os
import pickle
import re
import shutil
import subprocess
import sys
import textwrap
import time
from collections.abc import Callable
from pathlib import Path

import pytest
import torch
from torch import Tensor

from mmlang.data import generate as generation
from mmlang.data.conditions import TRAIN, Condition
from mmlang.data.features import INFO_FILE, cache_directory, compute_features, load_features
from mmlang.data.pixels import RESTORING_DIR, drop_pixels, restore_pixels
from mmlang.data.storage import (
    DATA_DIR,
    META_FILE,
    OLD_DATA_DIR,
    PIXELS_DROPPED_FILE,
    SPEC_FILE,
    DatasetError,
    SplitSpec,
    load_split,
    open_split,
    pixels_dropped,
    world_from_config,
)
from mmlang.files import BrokenFileError
from mmlang.training import build_data, build_model, run
from mmlang.keys import SPLIT_KEYS
from helpers import compose_run, composed, run_cli
from test_datasets import TINY_WORLD, _same, condition  # noqa: F401  (condition: the fixture)

#: A file-size limit below the reference split's pixels (207 kB) and a 512-wide feature cache (123 kB).
FILE_SIZE_LIMIT = 100_000


class MeanColour:
    """A small real extractor: each frame's mean colour, repeated to ``feature_size``. It counts
    its calls and runs ``before_first`` ahead of the first one."""

    def __init__(self, feature_size: int, before_first: Callable[[], None] | None = None) -> None:
        self.feature_size, self.before_first, self.calls = feature_size, before_first, 0
        self.fingerprint = self.digest = f"mean-colour-{feature_size}"

    def __call__(self, pixels: Tensor) -> Tensor:
        if self.calls == 0 and self.before_first is not None:
            self.before_first()
        self.calls += 1
        return pixels.float().mean(dim=(1, 2)).repeat(1, self.feature_size)[:, :self.feature_size]


#: What every child process starts with: FutureWarnings are errors (``-W``), log lines go to
#: stderr, and ``MeanColour`` is defined from this file's source (no test module imported).
CHILD_PRELUDE = f'''from __future__ import annotations
import logging, pickle, resource, signal
from collections.abc import Callable
import torch
from torch import Tensor
from mmlang.data import generate as generation
from mmlang.data.features import compute_features
logging.basicConfig(level=logging.INFO, format="%(message)s")
{inspect.getsource(MeanColour)}
'''


def python(code: str, **values: object) -> list[str]:
    """The command that runs ``code`` in a fresh interpreter, with ``values`` as its globals."""
    assign = "".join(f"{k} = pickle.loads(bytes.fromhex({pickle.dumps(v).hex()!r}))\n" for k, v in values.items())
    return [sys.executable, "-W", "error::FutureWarning", "-c", CHILD_PRELUDE + assign + textwrap.dedent(code)]


@pytest.fixture(scope="module")
def reference(condition: Condition, tmp_path_factory: pytest.TempPathFactory) -> tuple[SplitSpec, Path]:
    """An uninterrupted generation of 3 training episodes, by this process alone."""
    root = tmp_path_factory.mktemp("reference")
    spec = SplitSpec(condition, TRAIN, 3, seed=5, world=TINY_WORLD)
    generation.generate(spec, root, progress=False)
    return spec, root


def same_features(split_path: Path, extractor: MeanColour, pixels: Tensor | None = None) -> bool:
    """Whether the cached features are the extractor's own on every valid frame (of ``pixels``,
    by default the split's)."""
    split, cached = open_split(split_path), load_features(split_path, extractor)
    pixels = split["pixels"] if pixels is None else pixels
    return all(torch.equal(cached[i, :n], extractor(pixels[i, :n]).half()) for i, n in enumerate(split["length"].tolist()))


@pytest.fixture
def nearly_full_disk(monkeypatch: pytest.MonkeyPatch) -> list[Path]:
    """``shutil.disk_usage`` reporting 30 MB free; the folders asked about are recorded."""
    asked: list[Path] = []
    real = shutil.disk_usage

    def usage(path: Path) -> object:
        asked.append(Path(path))
        return real(path)._replace(free=30 * 10**6)

    monkeypatch.setattr(shutil, "disk_usage", usage)
    return asked


def test_a_split_too_large_for_the_disk_is_refused_in_megabytes_before_anything_starts(
        condition: Condition, tmp_path: Path, nearly_full_disk: list[Path]) -> None:
    spec = SplitSpec(condition, TRAIN, 10, world=world_from_config(398, 224))  # about 107 MB
    root = tmp_path / "not" / "yet" / "made"
    with pytest.raises(DatasetError, match="needs about 107 MB but only 30 MB are free") as refused:
        generation.generate(spec, root, progress=False)
    folder = spec.directory(root).parent
    assert "0.0 GB" not in str(refused.value) and str(folder) in str(refused.value)
    assert nearly_full_disk == [folder]  # the folder the split would fill, whatever the working directory
    assert not any(root.rglob("*.memmap")) and not any(root.rglob(SPEC_FILE))  # nothing allocated or rendered


@pytest.mark.long
def test_a_feature_cache_too_large_for_the_disk_is_refused_before_the_extractor_runs(
        reference: tuple[SplitSpec, Path], nearly_full_disk: list[Path]) -> None:
    spec, root = reference
    wide = MeanColour(feature_size=200_000)  # 3 episodes x 40 frames x 200000 x 2 bytes: 48 MB
    with pytest.raises(DatasetError, match="needs about 48 MB but only 30 MB are free"):
        compute_features(spec.directory(root), wide, progress=False)
    assert wide.calls == 0 and not cache_directory(spec.directory(root), wide).exists()  # nothing allocated


@pytest.mark.parametrize("scale", ["large", "study"])
def test_a_condition_at_the_studys_episode_counts_needs_under_a_gigabyte_without_its_pixels(scale: str,
                                                                                           tmp_path: Path) -> None:
    """What ``prepare_data`` will write for the default experiment's training and validation
    splits at the study's episode counts (the shared test sets aside), at 128x72 and at the
    study's 398x224: under 1 GB with ``data.keep_pixels=false``, many times that with pixels."""
    need = {}
    for keep in (True, False):
        cfg = composed(f"scale={scale}", f"paths.data_dir={tmp_path}", "data.test_sets=[]", f"data.keep_pixels={keep}")
        model = build_model(cfg)
        need[keep] = build_data(cfg, keys=model.batch_keys, features=model.cached_features()).disk_need()
    assert need[False] < 10**9 < 8 * need[False] < need[True]


def test_allocated_arrays_own_their_disk_blocks(reference: tuple[SplitSpec, Path]) -> None:
    """Sparse memory-mapped files die of SIGBUS when the disk fills under a later write; every
    file of a split and of a feature cache is allocated whole (padding frames are never written)."""
    spec, root = reference
    extractor = MeanColour(feature_size=8)
    compute_features(spec.directory(root), extractor, progress=False)
    folders = (spec.directory(root) / DATA_DIR, cache_directory(spec.directory(root), extractor) / DATA_DIR)
    files = [f for folder in folders for f in folder.glob("*.memmap")]
    assert len(files) == len(SPLIT_KEYS) + 3  # the split's arrays and the cache's 3
    assert not [f.name for f in files if f.stat().st_blocks * 512 < f.stat().st_size]


def test_running_out_of_space_ends_with_a_message_and_the_rerun_resumes(reference: tuple[SplitSpec, Path],
                                                                        tmp_path: Path) -> None:
    """A file-size limit (RLIMIT_FSIZE, with SIGXFSZ ignored as a full disk sends none) fails
    the writes of a split and of a feature cache for real, in their own processes."""
    spec, root = reference
    fresh, split_path = tmp_path / "data", spec.directory(root)
    limited = ("signal.signal(signal.SIGXFSZ, signal.SIG_IGN)\n"
               f"resource.setrlimit(resource.RLIMIT_FSIZE, ({FILE_SIZE_LIMIT}, resource.RLIM_INFINITY))\n")
    commands = {  # run side by side
        spec.directory(fresh): python(limited + "generation.generate(spec, root, progress=False)",
                                      spec=spec, root=fresh),
        cache_directory(split_path, MeanColour(512)): python(
            limited + "compute_features(path, MeanColour(512), progress=False)", path=split_path),
    }
    children = {folder: subprocess.Popen(command, stderr=subprocess.PIPE, text=True, cwd=tmp_path)
                for folder, command in commands.items()}
    for folder, child in children.items():
        stderr = child.communicate(timeout=300)[1]
        assert child.returncode == 1, stderr  # an exception's exit status, not -SIGBUS or -SIGXFSZ
        assert f"ran out of space writing {folder} (File too large)" in stderr
        assert "free space on that disk (or raise the file-size limit, ulimit -f) and rerun the same command" \
            in stderr and " kB " in stderr
    generation.generate(spec, fresh, progress=False)
    assert _same(load_split(spec, fresh), load_split(spec, root))
    resumed = MeanColour(512)
    compute_features(split_path, resumed, progress=False)
    assert resumed.calls == 3 and same_features(split_path, resumed)  # one call per episode


def test_broken_records_are_named_with_the_fix(reference: tuple[SplitSpec, Path], tmp_path: Path) -> None:
    spec, root = reference
    shutil.copytree(root, tmp_path / "copy")
    path = spec.directory(tmp_path / "copy")
    extractor = MeanColour(feature_size=4)
    compute_features(path, extractor, progress=False)
    split_readers = (lambda: load_split(spec, tmp_path / "copy"), lambda: generation.generate(spec, tmp_path / "copy"))
    cache_readers = (lambda: load_features(path, extractor), lambda: compute_features(path, extractor))
    records = {path / SPEC_FILE: split_readers, path / META_FILE: split_readers,
               cache_directory(path, extractor) / INFO_FILE: cache_readers}
    for record, readers in records.items():
        intact = record.read_bytes()
        record.write_bytes(intact[: len(intact) // 2])  # what a crash mid-write left before writes were atomic
        for read in readers:
            with pytest.raises(BrokenFileError, match=rf"{re.escape(str(record))} is not valid JSON .*: "
                                                      rf"delete {re.escape(str(record.parent))} and rerun"):
                read()
        record.write_bytes(intact)
    assert _same(load_split(spec, tmp_path / "copy"), load_split(spec, root)) and same_features(path, extractor)


def wait_for_line(log: Path, text: str, child: subprocess.Popen) -> None:
    """Block until the child's log holds ``text`` (failing if the child ends first)."""
    deadline = time.monotonic() + 300
    while text not in log.read_text():
        assert child.poll() is None and time.monotonic() < deadline, log.read_text()
        time.sleep(0.1)


@pytest.mark.long
@pytest.mark.filterwarnings("error::FutureWarning")
def test_two_processes_making_one_split_and_its_cache_make_each_once(reference: tuple[SplitSpec, Path],
                                                                     tmp_path: Path,
                                                                     monkeypatch: pytest.MonkeyPatch) -> None:
    """A child asks for the split, then its feature cache, while this process makes each: it
    waits for the lock, says for whom, and reuses what this process made."""
    spec, root = reference
    shared, log = tmp_path / "data", tmp_path / "child.log"
    code = """
        import os, time
        renders, real_render = [], generation._render
        generation._render = lambda task: renders.append(task.episode.index) or real_render(task)
        extractor = MeanColour(16)
        def wait_for(flag):
            while not os.path.exists(flag):
                time.sleep(0.05)
        wait_for(go_split)
        path = generation.generate(spec, root, progress=False)
        wait_for(go_cache)
        compute_features(path, extractor, progress=False)
        print(len(renders), extractor.calls)
    """
    flags = {"go_split": tmp_path / "go-split", "go_cache": tmp_path / "go-cache"}
    with log.open("w") as stderr:
        child = subprocess.Popen(python(code, spec=spec, root=shared, **flags), stdout=subprocess.PIPE,
                                 stderr=stderr, text=True, cwd=tmp_path)

    def let_the_child_ask(flag: Path, line: str) -> None:
        """Called while this process holds the lock: the child may start, and is waited for."""
        flag.touch()
        wait_for_line(log, line, child)

    renders, real_render = [], generation._render

    def render_once_the_child_waits(task: generation._Task) -> tuple[int, int, int]:
        if not renders:
            let_the_child_ask(flags["go_split"], f"waiting for pid {os.getpid()} on")
        renders.append(task.episode.index)
        return real_render(task)

    monkeypatch.setattr(generation, "_render", render_once_the_child_waits)
    path = generation.generate(spec, shared, progress=False)
    extractor = MeanColour(16, before_first=lambda: let_the_child_ask(flags["go_cache"], "caching features into"))
    compute_features(path, extractor, progress=False)
    stdout = child.communicate(timeout=300)[0]
    lines = log.read_text()
    assert child.returncode == 0, lines
    assert stdout.split() == ["0", "0"]  # the child rendered no episode and computed no feature
    assert sorted(renders) == [0, 1, 2] and extractor.calls == 3  # one call per episode
    assert f"generating {path}" in lines and f"caching features into {cache_directory(path, extractor)}" in lines
    assert f"reused {path}, made by another process" in lines
    assert f"reused {cache_directory(path, extractor)}, made by another process" in lines
    assert _same(load_split(spec, shared), load_split(spec, root)) and same_features(path, extractor)


# --------------------------------------------------------------------------- dropping pixels


@pytest.fixture
def own_split(condition: Condition, tmp_path: Path) -> tuple[SplitSpec, Path, Tensor]:
    """A 3-episode split of this test's own (its pixels get dropped), and a copy of its pixels."""
    spec = SplitSpec(condition, TRAIN, 3, seed=5, world=TINY_WORLD)
    generation.generate(spec, tmp_path, progress=False)
    return spec, tmp_path, open_split(spec.directory(tmp_path))["pixels"].clone()


def test_pixels_are_dropped_once_features_are_cached_and_rendered_back_byte_for_byte(own_split) -> None:
    """Dropping keeps the split readable through its features, and what needs pixels names the
    restore command; restoring renders them again, identical to the generated ones."""
    spec, root, pixels = own_split
    path = spec.directory(root)
    with pytest.raises(DatasetError, match="no finished feature cache, so its pixels are all it has"):
        drop_pixels(spec, root, "RESTORE")
    extractor = MeanColour(feature_size=8)
    compute_features(path, extractor, progress=False)
    joints = open_split(path)["joints"].clone()
    assert drop_pixels(spec, root, "python tools/pixels.py action=restore data=x") == pixels.numel()
    assert drop_pixels(spec, root, "RESTORE") == 0  # already dropped
    kept = load_split(spec, root)
    assert "pixels" not in kept.keys() and torch.equal(kept["joints"], joints)
    assert same_features(path, extractor, pixels)  # a run reading features is unaffected
    with pytest.raises(DatasetError, match=r"needs the pixels of .* python tools/pixels.py action=restore data=x"):
        compute_features(path, MeanColour(feature_size=4), progress=False)  # a new backbone needs pixels
    assert restore_pixels(spec, root, progress=False) == path
    assert torch.equal(load_split(spec, root)["pixels"], pixels) and not pixels_dropped(path)
    assert not any((root / RESTORING_DIR).rglob("*.memmap"))


def cut_off_at(monkeypatch: pytest.MonkeyPatch, moving_to: str) -> None:
    """Ctrl-C at the rename that moves a folder to a name ending in ``moving_to``."""
    rename = Path.rename

    def interrupted(self: Path, target: Path) -> Path:
        if str(target).endswith(moving_to):
            raise KeyboardInterrupt
        return rename(self, target)

    monkeypatch.setattr(Path, "rename", interrupted)


@pytest.mark.parametrize("moving_to", [OLD_DATA_DIR, f"/{DATA_DIR}"])
def test_a_drop_or_restore_cut_off_mid_swap_loses_nothing_and_is_finished_by_rerunning(
        own_split, monkeypatch: pytest.MonkeyPatch, moving_to: str) -> None:
    """Ctrl-C before the old arrays are moved aside, or between that and moving the new ones in:
    a read finds the split whole, and the same command run again completes the work."""
    spec, root, pixels = own_split
    path = spec.directory(root)
    compute_features(path, MeanColour(feature_size=8), progress=False)
    with monkeypatch.context() as patched:
        cut_off_at(patched, moving_to)
        with pytest.raises(KeyboardInterrupt):
            drop_pixels(spec, root, "RESTORE")
    assert len(load_split(spec, root)) == 3
    assert drop_pixels(spec, root, "RESTORE") in (0, pixels.numel())  # 0: the read above finished the swap
    assert "pixels" not in load_split(spec, root).keys()
    with monkeypatch.context() as patched:
        cut_off_at(patched, moving_to)
        with pytest.raises(KeyboardInterrupt):
            restore_pixels(spec, root, progress=False)
    assert restore_pixels(spec, root, progress=False) == path
    assert torch.equal(load_split(spec, root)["pixels"], pixels) and not pixels_dropped(path)


def test_a_split_made_without_pixels_is_the_pixel_keeping_one_but_for_them(own_split) -> None:
    """Made without pixels, a split's frames pass from the simulator to the extractor only: its
    folder holds none, its labels, pixel checksums, features and dataset card are those of the
    split made with them, a new backbone names the restore command, and that command renders the
    pixels back byte for byte. Cut off before an episode's features were stored, the rerun
    renders that episode again."""
    spec, root, pixels = own_split
    with_pixels = spec.directory(root)
    compute_features(with_pixels, MeanColour(8), progress=False)
    elsewhere = root / "without_pixels"

    def cut_off() -> None:
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt, match="generating train: 1 of 3 episodes are on disk"):
        generation.generate(spec, elsewhere, progress=False, extractors=[MeanColour(8, before_first=cut_off)],
                            without_pixels="RESTORE")
    extractor = MeanColour(8)
    path = generation.generate(spec, elsewhere, progress=False, extractors=[extractor], without_pixels="RESTORE")
    assert extractor.calls == 3  # the cut-off episode again, and the card's samples (their frames are not kept)
    assert pixels_dropped(path) and not list(path.rglob("pixels.memmap"))
    made, reference = load_split(spec, elsewhere), open_split(with_pixels)
    assert all(torch.equal(made[key], reference[key]) for key in made.keys())
    assert same_features(path, extractor, pixels)
    assert (path / "samples.png").read_bytes() == (with_pixels / "samples.png").read_bytes()
    with pytest.raises(DatasetError, match="needs the pixels of .*: RESTORE"):
        compute_features(path, MeanColour(feature_size=4), progress=False)
    restore_pixels(spec, elsewhere, progress=False)
    assert torch.equal(load_split(spec, elsewhere)["pixels"], pixels)


def test_pixels_rendered_differently_are_refused(own_split) -> None:
    """A restore whose episodes do not match the recorded checksums (here: one altered on disk)
    swaps nothing in and says which episodes differ."""
    spec, root, _ = own_split
    compute_features(spec.directory(root), MeanColour(feature_size=8), progress=False)
    drop_pixels(spec, root, "RESTORE")
    open_split(spec.directory(root))["pixels_checksum"][1] += 1
    with pytest.raises(DatasetError, match=r"differ from the generated ones in 1 of 3 episodes \(first: \[1\]\)"):
        restore_pixels(spec, root, progress=False)
    assert pixels_dropped(spec.directory(root)) and "pixels" not in load_split(spec, root).keys()



def test_labels_stay_checked_once_the_pixels_are_dropped(own_split) -> None:
    spec, root, _ = own_split
    path = spec.directory(root)
    compute_features(path, MeanColour(feature_size=8), progress=False)
    drop_pixels(spec, root, "RESTORE")
    open_split(path)["interaction"][2, 0] ^= 1
    with pytest.raises(DatasetError, match=r"episode 2 of .* is corrupted: its .*interaction"):
        load_split(spec, root)


@pytest.mark.long
def test_a_run_told_not_to_keep_pixels_keeps_none_and_gives_the_same_numbers(tmp_path: Path) -> None:
    """``data.keep_pixels=false``: every split of the run is made without its pixels (they go
    from the simulator to the feature cache only), naming the command that renders them back
    (tools/pixels.py with the run's own overrides); the run's metrics equal those of the same
    run keeping its pixels, and the restore command puts the generated pixels back byte for byte."""
    metrics = {}
    for keep in ("true", "false"):
        cfg = compose_run(tmp_path / f"run_{keep}", tmp_path / f"data_{keep}", "experiment=tiny",
                          "trainer.max_epochs=1", f"data.keep_pixels={keep}")
        metrics[keep] = run(cfg)
    assert metrics["true"] == metrics["false"]
    kept, dropped = (sorted(p for p in (tmp_path / f"data_{k}").glob("*/*") if (p / META_FILE).exists())
                     for k in ("true", "false"))
    assert len(dropped) == 6 and not any(pixels_dropped(p) for p in kept)
    for path in dropped:
        record = json.loads((path / PIXELS_DROPPED_FILE).read_text())
        assert record["restore"] == (".venv/bin/python tools/pixels.py action=restore experiment=tiny "
                                     "trainer.max_epochs=1 data.keep_pixels=false")
    run_cli("tools/pixels.py", "action=restore", "experiment=tiny", f"paths.data_dir={tmp_path / 'data_false'}")
    for a, b in zip(kept, dropped):
        assert not pixels_dropped(b) and torch.equal(open_split(a)["pixels"], open_split(b)["pixels"])

"""What protects a run and the work it keeps, with real runs on tiny data: relative paths mean the
project root from any folder, a run folder is one live run's, checkpoints are written whole or
not at all, bad values and a disk too small are refused before any data work, and Ctrl-C in
generation ends with one line saying what was kept."""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
import uuid
from collections.abc import Callable
from pathlib import Path

import pytest
import torch
from filelock import FileLock

from helpers import ROOT, compose_run
from mmlang.callbacks import AtomicCheckpointIO
from mmlang.data.storage import DatasetError
from mmlang.training import ConfigError, run


@pytest.mark.long
def test_a_relative_run_folder_is_under_the_project_root_from_any_folder(tmp_path: Path, data_dir: Path) -> None:
    """From another folder, ``hydra.run.dir=outputs/<x>`` writes <project>/outputs/<x>, as the
    log says, so the README's resume command works wherever it is typed."""
    relative = Path("outputs") / "tests" / f"anchored-{uuid.uuid4().hex[:8]}"
    try:
        done = subprocess.run([sys.executable, str(ROOT / "train.py"), "experiment=tiny", "+trainer.fast_dev_run=true",
                               f"paths.data_dir={data_dir}", f"hydra.run.dir={relative}"],
                              cwd=tmp_path, capture_output=True, text=True, timeout=600)
        assert done.returncode == 0, done.stderr[-3000:]
        assert (ROOT / relative / "results.json").is_file() and not (tmp_path / "outputs").exists()
    finally:
        shutil.rmtree(ROOT / relative, ignore_errors=True)


def test_a_run_folder_in_use_by_a_live_run_is_refused(tmp_path: Path) -> None:
    cfg = compose_run(tmp_path, tmp_path / "data", "experiment=tiny")
    live = FileLock(tmp_path / ".run.lock")
    live.acquire()
    (tmp_path / ".run.lock.holder").write_text("pid 4242 on elsewhere")
    try:
        with pytest.raises(ConfigError, match=f"run folder {tmp_path} is in use by a live run \\(pid 4242 on elsewhere\\)"):
            run(cfg)
    finally:
        live.release()
    assert not (tmp_path / "data").exists()


@pytest.mark.parametrize("override, message", [
    ("data.batch_size=0", r"batch_size=0 must be a whole number of episodes >= 1"),
    ("model.optimizer.lr=nan", r"model.optimizer.lr=nan cannot train: give a finite learning rate > 0"),
    ("model.optimizer.lr=0", r"model.optimizer.lr=0 cannot train"),
])
def test_values_that_cannot_train_are_refused_before_any_data(override: str, message: str, tmp_path: Path) -> None:
    cfg = compose_run(tmp_path, tmp_path / "data", "experiment=tiny", override)
    with pytest.raises(ConfigError, match=message):
        run(cfg)
    assert not (tmp_path / "data").exists()


def test_a_disk_too_small_for_the_whole_run_is_refused_before_the_first_episode(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The need of every split, feature cache and checkpoint still to write, against the free
    space of each disk, before generation starts (not one step at a time)."""
    real = shutil.disk_usage
    monkeypatch.setattr(shutil, "disk_usage", lambda path: real(path)._replace(free=2 * 10**6))
    cfg = compose_run(tmp_path / "run", tmp_path / "data", "experiment=tiny")
    with pytest.raises(DatasetError, match=r"this run \(its data \(splits and feature caches still to make\): \d+ MB; "
                                           r"its checkpoints: \d+ MB\) needs about \d+ MB but only 2 MB are free"):
        run(cfg)
    assert not (tmp_path / "data").exists()


@pytest.mark.long
def test_a_checkpoint_that_does_not_fit_the_disk_leaves_the_previous_one_whole(tmp_path: Path) -> None:
    """A file-size limit (RLIMIT_FSIZE, SIGXFSZ ignored as a full disk sends none) fails the
    write of a real checkpoint for real: a message naming the file, the previous checkpoint
    byte for byte, no partial file beside it."""
    path = tmp_path / "checkpoints" / "last.ckpt"
    AtomicCheckpointIO().save_checkpoint({"state_dict": {"w": torch.zeros(10)}}, path)
    before = path.read_bytes()
    assert path.stat().st_mode & 0o044  # readable by the group and others, as the umask allows
    child = subprocess.run([sys.executable, "-c", (
        "import resource, signal, torch\n"
        "from mmlang.callbacks import AtomicCheckpointIO\n"
        "signal.signal(signal.SIGXFSZ, signal.SIG_IGN)\n"
        "resource.setrlimit(resource.RLIMIT_FSIZE, (1_000_000, resource.RLIM_INFINITY))\n"
        f"AtomicCheckpointIO().save_checkpoint({{'state_dict': {{'w': torch.zeros(1_000_000)}}}}, {str(path)!r})\n")],
        capture_output=True, text=True, timeout=300)
    assert child.returncode == 1 and f"DiskFullError: [Errno 27] no space left to write {path}" in child.stderr
    assert path.read_bytes() == before and sorted(p.name for p in path.parent.iterdir()) == ["last.ckpt"]


@pytest.mark.long
def test_ctrl_c_in_generation_ends_with_one_line_and_the_same_command_resumes(tmp_path: Path) -> None:
    """Ctrl-C reaches the whole process group (the command and its two generation workers), as
    from a terminal: one line says how many episodes are kept where, exit status 130, no
    traceback, no worker left. kill -9 of the command takes its workers along at once. The same
    command then finishes the split."""
    command = [sys.executable, str(ROOT / "tools" / "generate.py"), "scale=tiny", "data.episodes.train=100",
               "data.generation_workers=2", f"paths.data_dir={tmp_path / 'data'}", "data.test_sets=[]"]

    def start_and_wait_for_episodes(at_least: int) -> subprocess.Popen:
        child = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                 start_new_session=True)
        deadline = time.monotonic() + 300
        while _episodes_on_disk(tmp_path / "data") < at_least and time.monotonic() < deadline:
            time.sleep(0.1)
        return child

    child = start_and_wait_for_episodes(1)
    os.killpg(child.pid, signal.SIGINT)
    stdout, stderr = child.communicate(timeout=120)
    lines = [line for line in stderr.splitlines() if line.startswith("interrupted")]
    assert child.returncode == 130 and "Traceback" not in stderr, stderr[-3000:]
    assert len(lines) == 1 and " of 100 episodes are on disk in " in lines[0] and "run the same command again" in lines[0]
    assert _group_ends(child.pid, within=10), "generation workers outlived the command"
    kept = _episodes_on_disk(tmp_path / "data")
    killed = start_and_wait_for_episodes(kept + 1)
    killed.kill()
    killed.communicate(timeout=60)
    assert _group_ends(killed.pid, within=2, only=_is_generation_worker), "generation workers outlived kill -9 of the command"
    assert _group_ends(killed.pid, within=10), "multiprocessing's helpers outlived kill -9 of the command"
    again = subprocess.run(command, capture_output=True, text=True, timeout=600)
    assert again.returncode == 0, again.stderr[-3000:]
    assert "resuming" in again.stdout + again.stderr and _episodes_on_disk(tmp_path / "data") == 100


def _group_ends(group: int, within: float, only: Callable[[str], bool] = lambda cmdline: True) -> bool:
    """Whether every process of the process group ``group`` (whose command line passes ``only``)
    ends within ``within`` seconds."""
    deadline = time.monotonic() + within
    while time.monotonic() < deadline:
        if not [cmdline for cmdline in _group_members(group) if only(cmdline)]:
            return True
        time.sleep(0.1)
    return False


def _group_members(group: int) -> list[str]:
    """The command lines of the live (not zombie) processes of process group ``group``."""
    members = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
            cmdline = (stat.parent / "cmdline").read_bytes().replace(b"\0", b" ").decode()
        except (OSError, IndexError):
            continue  # ended while being read
        if int(fields[2]) == group and fields[0] != "Z":
            members.append(cmdline)
    return members


def _is_generation_worker(cmdline: str) -> bool:
    """A pool worker (spawned by multiprocessing), not its resource tracker, which only unlinks
    leftover semaphores once its parent is gone."""
    return "multiprocessing.spawn" in cmdline and "resource_tracker" not in cmdline


def _episodes_on_disk(root: Path) -> int:
    """Episodes marked done in the training splits being generated under ``root``."""
    return sum(sum(done.read_bytes()) for done in root.rglob("train-*/episodes/done.memmap"))

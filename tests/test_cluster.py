"""The cluster paths, run for real on this machine: Lightning DDP with two CPU processes (gloo)
through train.py and eval.py, and hydra-submitit-launcher's local launcher (the SLURM
launcher's code path without SLURM) running a grid sweep. Slow (about 3 minutes together on
two cores): ``pytest -m slow tests/test_cluster.py``."""

from __future__ import annotations

import json
import os
import pickle
import subprocess
import sys
from pathlib import Path

import pytest

from helpers import ROOT

pytestmark = pytest.mark.slow

#: Odd split sizes, so that two processes cannot split them evenly: a padding sampler would
#: count an episode twice.
ODD_SPLITS = ("data.episodes.val=7", "data.episodes.test=5")
TEST_SETS = ("test_constant_v1", "test_generalization_v1", "test_constant_v2", "test_generalization_v2")


def script(name: str, *args: str, root: Path, data_dir: Path, timeout: int = 600) -> subprocess.CompletedProcess:
    """``python <name> <args>`` in a child process, with the project root and data of the test."""
    env = {**os.environ, "MMLANG_DATA_DIR": str(data_dir), "HYDRA_FULL_ERROR": "1",
           "PYTHONPATH": os.pathsep.join([str(ROOT), *filter(None, [os.environ.get("PYTHONPATH")])])}  # this checkout's mmlang
    result = subprocess.run([sys.executable, str(ROOT / name), *args, f"paths.root_dir={root}"], cwd=root, env=env,
                            capture_output=True, text=True, timeout=timeout)
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-5000:]
    return result


def results(folder: Path) -> dict:
    return json.loads((folder / "results.json").read_text())


def test_ddp_on_two_cpu_processes_counts_every_episode_once(tmp_path: Path, data_dir: Path) -> None:
    """Two gloo processes write one results.json in which every val and test episode is counted
    exactly once; a checkpoint evaluated by them gives exactly the one-process evaluation's
    metrics; trained by them, the tiny run lands near the one-process run of the same data and
    seed (different curriculum draws and batch splits: within 25 points of frame accuracy);
    and the log carries no Lightning advice to sync a metric."""
    common = ("experiment=tiny", *ODD_SPLITS, "trainer.max_epochs=2", "+trainer.enable_progress_bar=false")
    ddp = ("trainer=ddp", "trainer.accelerator=cpu", "trainer.devices=2")
    one, two, evaluated = tmp_path / "one", tmp_path / "ddp", tmp_path / "ddp_eval"
    script("train.py", *common, f"hydra.run.dir={one}", root=tmp_path, data_dir=data_dir)
    trained = script("train.py", *common, *ddp, f"hydra.run.dir={two}", root=tmp_path, data_dir=data_dir)
    script("eval.py", *common, *ddp, f"ckpt_path={one / 'checkpoints' / 'last.ckpt'}", f"hydra.run.dir={evaluated}",
           root=tmp_path, data_dir=data_dir)

    assert sorted(p.name for p in two.rglob("results.json")) == ["results.json"]
    by_two, by_one = results(two)["metrics"], results(one)["metrics"]
    for name, size in (("val_final", 7), *((s, 5) for s in TEST_SETS)):
        assert by_two[name]["free_running"]["n_sentences"] == size, name
    evaluation = {name: by_one[name] for name in ("train_final", "val_final", *TEST_SETS)}  # not training's last val
    assert results(evaluated)["metrics"] == evaluation
    for name in TEST_SETS:
        assert abs(by_two[name]["free_running"]["frame_acc"] - by_one[name]["free_running"]["frame_acc"]) < 0.25
    log = trained.stdout + trained.stderr
    assert "sync_dist=True" not in log and "DistributedSampler" not in log


def test_submitit_local_launcher_runs_a_grid_sweep_and_skips_finished_runs(tmp_path: Path, data_dir: Path) -> None:
    """``hydra/launcher=submitit_local``: each run of a two-run grid sweep is a submitit job
    that writes its results.json and its committed copy, returns the monitored metric to the
    sweep, and is skipped, not retrained, when the sweep is launched again."""
    sweep = ("-m", "grid=small", "experiment=grid/v1_c6_o4_a4,grid/nojoints_v1_c6_o4_a4", "seed=0", "scale=tiny",
             "data.episodes.train=8", "data.episodes.val=4", "data.generation_workers=1", "trainer.max_epochs=1",
             "logger=csv", "+trainer.enable_progress_bar=false", "hydra/launcher=submitit_local",
             "hydra.launcher.timeout_min=20")
    script("train.py", *sweep, root=tmp_path, data_dir=data_dir)
    runs = {e: tmp_path / "outputs/grid/small" / e / "seed_0" for e in ("v1_c6_o4_a4", "nojoints_v1_c6_o4_a4")}
    for name, folder in runs.items():
        stored = tmp_path / "experiments/results/small" / name / "seed_0" / "results.json"
        assert stored.read_bytes() == (folder / "results.json").read_bytes()
    returned = {}
    for pickled in (tmp_path / "outputs/grid/small" / ".submitit").rglob("*_result.pkl"):
        outcome, job_return = pickle.loads(pickled.read_bytes())
        assert outcome == "success"
        experiment = next(o for o in job_return.overrides if o.startswith("experiment="))
        returned[experiment.removeprefix("experiment=grid/")] = job_return.return_value
    assert set(returned) == set(runs)
    for name, value in returned.items():
        assert value == pytest.approx(results(runs[name])["metrics"]["val_final"]["free_running"]["sentence_acc"])

    written = {name: (folder / "results.json").stat().st_mtime_ns for name, folder in runs.items()}
    script("train.py", *sweep, root=tmp_path, data_dir=data_dir)
    assert {name: (folder / "results.json").stat().st_mtime_ns for name, folder in runs.items()} == written
    assert all("is finished" in (folder / "train.log").read_text() for folder in runs.values())

"""train.py's configs and runs: every experiment composes and runs, a tiny real run learns,
runs resume from checkpoints, and bad configs fail before any data work."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from datetime import datetime, timezone
from pathlib import Path

import pytest
import torch
import torchvision
from helpers import CONF, PLUGINS, ROOT, compose_run, composed
from torch import nn

from mmlang.records import load_runs
from mmlang.reporting.repeats import summarize
from mmlang.training import ConfigError, run

EXPERIMENTS = sorted(p.stem for p in (CONF / "experiment").glob("*.yaml"))


@pytest.fixture(scope="session")
def vgg16_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A torchvision vgg16 state dict file (random conv weights): the local-file loading path."""
    with torch.device("meta"):
        features = torchvision.models.vgg16(weights=None).features
    features = features.to_empty(device="cpu")
    for layer in features:
        if isinstance(layer, nn.Conv2d):
            layer.reset_parameters()
    path = tmp_path_factory.mktemp("weights") / "vgg16.pth"
    torch.save({f"features.{k}": v for k, v in features.state_dict().items()}, path)
    return path


@pytest.mark.long
@pytest.mark.parametrize("experiment", [None, *EXPERIMENTS])
def test_every_experiment_composes_and_runs_fast_dev_run(experiment: str | None, tmp_path: Path, data_dir: Path,
                                                         vgg16_file: Path) -> None:
    overrides = ["scale=tiny", "logger=csv", "+trainer.fast_dev_run=true"]
    if experiment:
        overrides.insert(0, f"experiment={experiment}")
    if experiment == "study":
        overrides += [f"model.encoders.vision.backbone.weights_path={vgg16_file}", "data.num_workers=0"]
    cfg = compose_run(tmp_path, data_dir, *overrides)
    metrics = run(cfg)
    assert "test_generalization_v1" in metrics and "train_final" in metrics
    results = json.loads((tmp_path / "results.json").read_text())
    assert results["config"]["data"]["condition"]["name"] == "v1_c6_o4_a4"
    assert set(results["datasets"]) >= {"train", "val", "test_constant_v1", "test_generalization_v2"}
    if experiment == "ablation_no_joints":
        assert "joints" not in results["config"]["model"]["encoders"] or \
            results["config"]["model"]["encoders"]["joints"] is None


@pytest.mark.long
def test_repeats_of_a_real_run_are_summarized(tmp_path: Path, data_dir: Path) -> None:
    """Two seeds of one experiment, as train.py writes them, are repeats; their mean is the
    mean of their results."""
    outs = [tmp_path / f"seed{seed}" for seed in (0, 1)]
    for seed, out in enumerate(outs):
        run(compose_run(out, data_dir, "scale=tiny", "logger=csv", "+trainer.fast_dev_run=true", f"seed={seed}"))
    runs = load_runs(outs)
    spread = summarize(runs)["test_generalization_v1"]["free_running"]
    accs = [r["metrics"]["test_generalization_v1"]["free_running"]["sentence_acc"] for r in runs]
    assert spread.n == 2 and spread.mean == pytest.approx(sum(accs) / 2)


@pytest.mark.long
def test_tiny_real_training_learns(tmp_path: Path, data_dir: Path) -> None:
    """A few dozen episodes, a few epochs: the loss falls and the constant test set (whose
    interactions are trained) is described far above chance."""
    cfg = compose_run(tmp_path, data_dir, "data=v1_c1_o4_a2", "scale=tiny", "logger=csv",
                      "data.episodes.train=48", "data.episodes.val=8", "data.episodes.test=8",
                      "data.batch_size=8", "data.samples_per_epoch=480", "trainer.max_epochs=15",
                      "callbacks.best_checkpoint=null")
    metrics = run(cfg)
    logged = (tmp_path / "csv").rglob("metrics.csv")
    import csv

    rows = list(csv.DictReader(open(next(logged))))
    losses = [float(r["train/teacher_forced/loss_epoch"]) for r in rows if r.get("train/teacher_forced/loss_epoch")]
    assert losses[-1] < 0.6 * losses[0]
    # chance of a right 3-word sentence is far below 1 %
    assert metrics["test_constant_v1"]["free_running"]["sentence_acc"] >= 0.5
    assert (tmp_path / "figures" / "sentence_accuracy.png").exists()


@pytest.mark.long
def test_resume_from_checkpoint(tmp_path: Path, data_dir: Path) -> None:
    first = compose_run(tmp_path, data_dir, "experiment=tiny", "trainer.max_epochs=1")
    run(first)
    last = tmp_path / "checkpoints" / "last.ckpt"
    before = torch.load(last, weights_only=False)
    steps = before["global_step"]
    resumed = compose_run(tmp_path, data_dir, "experiment=tiny", "trainer.max_epochs=2", f"ckpt_path={last}")
    run(resumed)
    state = torch.load(last, weights_only=False)
    assert state["epoch"] > before["epoch"] and state["global_step"] == 2 * steps  # continued, not restarted
    results = json.loads((tmp_path / "results.json").read_text())
    assert results["resumed_from"] == {"checkpoint": str(last), "epoch": before["epoch"], "global_step": steps}
    assert results["epochs_trained"] == 2 and results["evaluated_checkpoint"] is None


@pytest.mark.long
def test_results_say_which_code_machine_and_phases_made_them(tmp_path: Path, data_dir: Path) -> None:
    """results.json names the git commit (and whether the tree was dirty), the library
    versions, the renderer of the pixels, the machine, the day, and the wall time of every
    phase."""
    run(compose_run(tmp_path, data_dir, "experiment=tiny", "trainer.max_epochs=1"))
    results = json.loads((tmp_path / "results.json").read_text())
    made = results["provenance"]
    head = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "HEAD"], capture_output=True, text=True, check=True)
    assert made["commit"] == head.stdout.strip() and isinstance(made["dirty"], bool)
    assert torch.__version__.startswith(made["versions"]["torch"])
    assert set(made["versions"]) >= {"lightning", "torchrl", "tensordict", "sapien", "timm"}
    assert made["renderers"] == sorted({json.loads((Path(p) / "spec.json").read_text())["renderer"]
                                        for p in results["datasets"].values()})
    assert made["machine"]["cpu_cores"] >= 1 and made["machine"]["gpu_count"] == len(made["machine"]["gpus"])
    assert made["date"] == datetime.now(timezone.utc).date().isoformat()
    assert set(results["seconds"]) == {"data", "features", "training", "evaluation"}
    assert all(v >= 0 for v in results["seconds"].values())
    assert results["resumed_from"] is None and results["epochs_trained"] == 1
    assert 0 < results["parameters"]["trainable"] <= results["parameters"]["total"]
    # what the process owned, without the dataset pages it mapped, within its peak resident size
    assert 0.1 < results["peak_memory_gib"] <= results["peak_resident_gib"]
    # the CPU it used against its wall time, and the machine's load: whether its timings were shared
    cpu = results["cpu"]
    assert 0 < cpu["seconds"] <= cpu["cores"] * cpu["wall_seconds"] * 1.05 and cpu["cores"] == os.cpu_count()
    assert cpu["wall_seconds"] >= sum(results["seconds"].values()) and set(cpu["load_average"]) == {"1 min", "5 min", "15 min"}


@pytest.mark.parametrize("override, message", [
    ("model.encoders.vision._target_=mmlang.models.encoders.NoSuchEncoder", "cannot build the model"),
    ("model/encoders/vision=vgg16", "vgg16 IMAGENET1K_V1 weights"),
    ("data.condition.visible_objects=3", "visible_objects"),
    ("model.monitor=val/free_running/sentense_acc", "not a metric this model logs"),
    ("trainer.max_epochs=0", "trains nothing"),
])
def test_bad_configs_fail_before_any_data_work(override: str, message: str, tmp_path: Path) -> None:
    cfg = compose_run(tmp_path, tmp_path / "data", "scale=tiny", "logger=csv", override)
    with pytest.raises(ConfigError, match=message):
        run(cfg)
    assert not (tmp_path / "data").exists()


@pytest.mark.long
def test_a_run_killed_mid_epoch_resumes_to_the_same_results(tmp_path: Path, data_dir: Path) -> None:
    """kill -9 in the middle of epoch 4, after the plateau scheduler has cut the learning rate
    (patience 1), the same command again in the same run dir: it says it resumes, continues from
    last.ckpt (epoch 3's state), and ends with the weights, optimizer, scheduler and random
    states of a run that was never interrupted, and its metrics."""
    args = ["experiment=tiny", "trainer.max_epochs=6", "data.batch_size=4", "model.scheduler.patience=1",
            f"paths.data_dir={data_dir}"]
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).parent)}

    def train(run_dir: Path, *extra: str) -> subprocess.CompletedProcess:
        return subprocess.run([sys.executable, str(ROOT / "train.py"), *args, f"hydra.run.dir={run_dir}", *extra],
                              env=env, capture_output=True, text=True, timeout=600)

    whole, cut = tmp_path / "whole", tmp_path / "cut"
    assert train(whole).returncode == 0
    killed = train(cut, "+callbacks.kill._target_=helpers.KillAtBatch", "+callbacks.kill.epoch=4", "+callbacks.kill.batch=2")
    assert killed.returncode == -signal.SIGKILL and not (cut / "results.json").exists()
    assert torch.load(cut / "checkpoints" / "last.ckpt", weights_only=False)["epoch"] == 3  # the last finished epoch
    resumed = train(cut)
    assert resumed.returncode == 0, resumed.stderr[-3000:]
    assert "resuming from" in (cut / "train.log").read_text()
    states = [torch.load(d / "checkpoints" / "last.ckpt", weights_only=False) for d in (whole, cut)]
    scheduler = states[0]["lr_schedulers"][0]
    assert scheduler["last_epoch"] == 6 and scheduler["_last_lr"][0] < 1e-3  # the schedule did cut the rate
    for key in ("state_dict", "optimizer_states", "lr_schedulers", "epoch", "global_step"):
        _assert_same(states[0][key], states[1][key], key)
    # Lightning's own counters of scheduler steps differ (the resumed run's step of epoch 3 was
    # taken into the checkpoint), its epoch counters do not
    _assert_same(*(s["loops"]["fit_loop"]["epoch_progress"] for s in states), "epoch progress")
    _assert_same(*(s["callbacks"]["RandomStateResume"] for s in states), "random states")
    results = [json.loads((d / "results.json").read_text()) for d in (whole, cut)]
    assert results[1]["metrics"] == results[0]["metrics"]
    assert results[1]["resumed_from"]["epoch"] == 3 and results[0]["resumed_from"] is None


def _assert_same(a: object, b: object, where: str) -> None:
    """``a`` and ``b`` (nested dicts, lists, tensors, numbers) bitwise equal, naming the first
    place where they are not."""
    if isinstance(a, dict):
        assert isinstance(b, dict) and a.keys() == b.keys(), f"{where}: keys differ"
        for key in a:
            _assert_same(a[key], b[key], f"{where}.{key}")
    elif isinstance(a, (list, tuple)):
        assert isinstance(b, (list, tuple)) and len(a) == len(b), f"{where}: lengths differ"
        for i, (x, y) in enumerate(zip(a, b)):
            _assert_same(x, y, f"{where}[{i}]")
    elif isinstance(a, torch.Tensor):
        assert isinstance(b, torch.Tensor) and torch.equal(a, b), f"{where} differs"
    else:
        assert a == b, f"{where}: {a!r} != {b!r}"


@pytest.mark.long
def test_last_checkpoint_is_the_last_epoch_whatever_the_metric_did(tmp_path: Path, data_dir: Path) -> None:
    """last.ckpt follows the epochs, not the monitored metric; no last-v1.ckpt beside it."""
    run(compose_run(tmp_path, data_dir, "experiment=tiny", "trainer.max_epochs=3"))
    checkpoints = sorted(p.name for p in (tmp_path / "checkpoints").iterdir())
    assert "last.ckpt" in checkpoints and not any(name.startswith("last-v") for name in checkpoints)
    assert torch.load(tmp_path / "checkpoints" / "last.ckpt", weights_only=False)["epoch"] == 2


@pytest.fixture(scope="module")
def tiny_checkpoint(tmp_path_factory: pytest.TempPathFactory, data_dir: Path) -> Path:
    out = tmp_path_factory.mktemp("tiny_run")
    run(compose_run(out, data_dir, "experiment=tiny", "trainer.max_epochs=1"))
    return out / "checkpoints" / "last.ckpt"


@pytest.mark.parametrize("overrides, message", [
    ([], "give ckpt_path"),
    (["ckpt_path=/no/such/file.ckpt"], "is not a file"),
    (["ckpt_path={ckpt}", "model.core.hidden_size=64"], "add model.core.hidden_size=256"),
    (["ckpt_path={ckpt}", "~model.encoders.joints"], "model.encoders.joints="),
])
@pytest.mark.long
def test_eval_refuses_a_missing_or_unfitting_checkpoint_before_any_data_work(
        overrides: list[str], message: str, tmp_path: Path, tiny_checkpoint: Path) -> None:
    cfg = compose_run(tmp_path, tmp_path / "data", "experiment=tiny",
                      *(o.format(ckpt=tiny_checkpoint) for o in overrides), config_name="eval")
    with pytest.raises(ConfigError, match=message):
        run(cfg)
    assert not (tmp_path / "data").exists()


def test_paths_are_anchored_at_the_project_root_from_any_folder(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    monkeypatch.delenv("MMLANG_DATA_DIR", raising=False)
    cfg = composed("grid=small", "experiment=grid/v1_c6_o4_a4", hydra=True)
    assert cfg.data.root == str(ROOT / "data")
    assert cfg.grid.results_dir == str(ROOT / "experiments" / "results" / "small")
    assert cfg.hydra.run.dir == str(ROOT / "outputs" / "grid" / "small" / "v1_c6_o4_a4" / "seed_0")


@pytest.mark.long
def test_researcher_core_and_encoder_from_their_own_files(tmp_path: Path, data_dir: Path,
                                                          monkeypatch: pytest.MonkeyPatch) -> None:
    """docs/extending.md's example (the README links it): subclasses outside mmlang, picked by a
    config _target_."""
    monkeypatch.syspath_prepend(str(PLUGINS))
    cfg = compose_run(tmp_path, data_dir, "scale=tiny", "logger=csv", "+trainer.fast_dev_run=true",
                      "model.core._target_=feedforward_core.FeedForwardCore",
                      f"hydra.searchpath=[file://{PLUGINS}/conf]", "model/encoders/vision=edge")
    run(cfg)
    results = json.loads((tmp_path / "results.json").read_text())
    assert results["config"]["model"]["core"]["_target_"] == "feedforward_core.FeedForwardCore"
    assert results["config"]["model"]["encoders"]["vision"]["_target_"] == "edge_encoder.EdgeEncoder"
    extending = (PLUGINS.parents[1] / "docs" / "extending.md").read_text()
    code = (PLUGINS / "feedforward_core.py").read_text().split('"""', 2)[2].strip()
    assert code in extending  # the page shows the file that this test trains with


@pytest.mark.long
def test_eval_entry_point_evaluates_a_checkpoint(tmp_path: Path, data_dir: Path) -> None:
    train_cfg = compose_run(tmp_path / "train", data_dir, "experiment=tiny", "trainer.max_epochs=1")
    run(train_cfg)
    ckpt = tmp_path / "train" / "checkpoints" / "last.ckpt"
    cfg = compose_run(tmp_path / "eval", data_dir, "scale=tiny", "logger=csv", f"ckpt_path={ckpt}",
                      "data.report_training_sets=false", "data.test_sets=[test_generalization_v1]", config_name="eval")
    metrics = run(cfg)
    assert "test_generalization_v1" in metrics and "train_final" not in metrics
    results = json.loads((tmp_path / "eval" / "results.json").read_text())
    assert results["evaluated_checkpoint"] == str(ckpt) and results["resumed_from"] is None
    assert results["epochs_trained"] is None and "training" not in results["seconds"]

"""The study's grid: every grid config composes (and changes nothing but the condition and the
joint input), the table tool gets means, stds and the study's layout right on fabricated
results, and a real two-condition sweep runs through the table, skipping what is finished and
resuming what was interrupted when started again."""

from __future__ import annotations

import copy
import csv
import io
import json
import math
import shutil
import subprocess
import warnings
from pathlib import Path

import pytest
from helpers import CONF, ROOT, compose_run, composed, fabricate_run, run_cli, swept_jobs
from hydra.utils import instantiate
from omegaconf import DictConfig, OmegaConf
from scipy import stats

from mmlang.data.conditions import GRID_EXPERIMENTS, LARGE_EXPERIMENTS, LEARNING_CURVE_CONDITIONS, STUDY_CONDITIONS
from mmlang.files import BrokenFileError
from mmlang.grid import GridRun, finish_wandb
from mmlang.records import differing_keys
from mmlang.reporting import findings
from mmlang.reporting.learning_curve import build_learning_curve
from mmlang.reporting.repeats import Spread, welch
from mmlang.reporting.replication import build_replication
from mmlang.reporting.scales import build_scale_comparison, fit_gap
from mmlang.reporting.study_table import MISSING, build_table
from mmlang.reporting.variance import build_variance_study
from mmlang.training import resolved_config

GRID = sorted(p.stem for p in (CONF / "experiment" / "grid").glob("*.yaml"))


def unresolved(cfg: DictConfig, *without: str) -> dict:
    return {k: v for k, v in OmegaConf.to_container(cfg, resolve=False).items() if k not in ("hydra", *without)}


# --------------------------------------------------------------------------- configs


def test_grid_is_the_study_table_and_the_sweep_runs_all_of_it() -> None:
    assert len(GRID) == 30
    assert sorted(g for g in GRID if not g.startswith("nojoints_")) == sorted(STUDY_CONDITIONS)
    assert sorted(g.removeprefix("nojoints_") for g in GRID if g.startswith("nojoints_")) == \
        [c for c in sorted(STUDY_CONDITIONS) if c.startswith("v1_")]
    assert all((CONF / "data" / f"{c}.yaml").is_file() for c in STUDY_CONDITIONS)
    sweep = composed("grid=small", hydra=True).hydra.sweeper.params
    assert sorted(e.strip() for e in sweep.experiment.split(",")) == sorted(f"grid/{g}" for g in GRID)
    assert [e.strip() for e in sweep.experiment.split(",")] == [f"grid/{g}" for g in GRID_EXPERIMENTS]
    assert sweep.seed == "0,1,2"


def test_hydra_s_sweeper_runs_the_naming_scheme_s_experiments() -> None:
    """``${mmlang.sweep:grid}`` is resolved by the sweeper itself: ``-m grid=small`` runs the 30
    experiments x 3 seeds, experiment-major; a command-line list replaces it."""
    assert swept_jobs("grid=small") == [[f"experiment=grid/{e}", f"seed={s}", "grid=small"]
                                        for e in GRID_EXPERIMENTS for s in range(3)]
    assert swept_jobs("grid=small", "experiment=grid/v1_c1_o4_a2,grid/nojoints_v1_c1_o4_a2", "seed=0") == \
        [["experiment=grid/v1_c1_o4_a2", "seed=0", "grid=small"],
         ["experiment=grid/nojoints_v1_c1_o4_a2", "seed=0", "grid=small"]]


@pytest.fixture(scope="module")
def default_experiment() -> dict:
    """The default experiment with the study's network (the grid pins arch=lstm)."""
    return unresolved(composed("arch=lstm", hydra=True), "experiment_name")


@pytest.mark.parametrize("experiment", GRID)
def test_every_grid_experiment_is_the_default_experiment_on_its_condition(experiment: str,
                                                                         default_experiment: dict) -> None:
    """Only the condition (and for nojoints_* the joint input) differs from the default
    experiment run with the study's network, so the grid is the study's network at whatever
    scale and schedule the default experiment has, whichever architecture the default picks."""
    grid = composed(f"experiment=grid/{experiment}", "grid=small", hydra=True)
    assert grid.experiment_name == experiment
    assert grid.hydra.sweep.dir == str(ROOT / "outputs/grid/small") and grid.hydra.sweep.subdir == f"{experiment}/seed_0"
    ours, default = unresolved(grid, "grid", "experiment_name"), copy.deepcopy(default_experiment)
    assert ours["data"].pop("condition")["name"] == experiment.removeprefix("nojoints_")
    default["data"].pop("condition")
    joints, default_joints = ours["model"]["encoders"].pop("joints"), default["model"]["encoders"].pop("joints")
    assert joints == (None if experiment.startswith("nojoints_") else default_joints) and default_joints
    assert ours == default


@pytest.mark.parametrize("experiment", ["v2_c1_o9_x_a4", "nojoints_v1_c6_o4_a2"])
def test_study_scale_grid_is_experiment_study_on_each_condition(experiment: str) -> None:
    condition = experiment.removeprefix("nojoints_")
    study = composed("grid=study", f"experiment=grid/{experiment}", "seed=2", hydra=True)
    plain = composed("experiment=study", f"data={condition}", "seed=2",
                     *(["model.encoders.joints=null"] if condition != experiment else []), hydra=True)
    assert unresolved(study, "grid", "experiment_name") == unresolved(plain, "experiment_name")
    assert study.experiment_name == experiment and study.grid.results_dir == str(ROOT / "experiments/results/study")
    assert dict(study.data.episodes) == {"train": 5000, "val": 2500, "test": 2000}
    assert dict(study.data.image) == {"width": 398, "height": 224}
    assert study.hydra.runtime.choices["model/encoders/vision"] == "vgg16"
    assert study.hydra.sweep.subdir == f"{experiment}/seed_2"


def test_the_rerun_grid_is_the_small_grid_in_folders_of_its_own() -> None:
    """grid=small_rerun trains grid=small's 90 runs with grid=small's config (so on its datasets)
    and publishes them beside, not over, the committed runs it replicates."""
    rerun = composed("grid=small_rerun", "experiment=grid/v1_c1_o4_a4", "seed=2", hydra=True)
    small = composed("grid=small", "experiment=grid/v1_c1_o4_a4", "seed=2", hydra=True)
    assert unresolved(rerun, "grid") == unresolved(small, "grid")
    assert {k: v for k, v in rerun.grid.items() if k != "results_dir"} == {k: v for k, v in small.grid.items()
                                                                            if k != "results_dir"}
    assert rerun.grid.results_dir == str(ROOT / "experiments/reruns/small_grid") and rerun.grid.run == "v1_c1_o4_a4/seed_2"
    assert rerun.hydra.sweep.dir == str(ROOT / "outputs/grid/small_rerun") != small.hydra.sweep.dir
    assert swept_jobs("grid=small_rerun") == [[f"experiment=grid/{e}", f"seed={s}", "grid=small_rerun"]
                                              for e in GRID_EXPERIMENTS for s in range(3)]


def test_the_large_scale_grid_runs_the_differing_findings_at_the_study_s_episode_counts() -> None:
    """grid=large is grid=small but for the scale (the study's 5000/2500 episodes, 1000 per test
    set, the same frames and read-out) and its nine experiments; the learning curve is grid=large
    trained on the first 480, 1000 and 2500 episodes, each size in a place of its own."""
    large = composed("grid=large", "experiment=grid/v2_c6_o4_a4", "seed=1", hydra=True)
    small = composed("grid=small", "experiment=grid/v2_c6_o4_a4", "seed=1", hydra=True)
    differ = set(differing_keys({"config": unresolved(small)}, {"config": unresolved(large)}))
    assert differ == {"data.episodes.train", "data.episodes.val", "data.episodes.test", "data.batch_size",
                      "data.samples_per_epoch"}
    assert dict(large.data.episodes) == {"train": 5000, "val": 2500, "test": 1000} and large.data.image == small.data.image
    assert large.grid.results_dir == str(ROOT / "experiments/results/large") and large.grid.run == "v2_c6_o4_a4/seed_1"
    assert swept_jobs("grid=large") == [[f"experiment=grid/{e}", f"seed={s}", "grid=large"]
                                        for e in LARGE_EXPERIMENTS for s in range(3)]
    assert {e.removeprefix("nojoints_") for e in LARGE_EXPERIMENTS} <= set(STUDY_CONDITIONS)
    curve = composed("grid=learning_curve", "experiment=grid/v1_c6_o4_a4", "data.train_first=1000", hydra=True)
    assert curve.grid.run == "v1_c6_o4_a4/train_1000/seed_0" and curve.data.samples_per_epoch == 5000
    assert curve.grid.results_dir == str(ROOT / "experiments/results/large_learning_curve")
    jobs = swept_jobs("grid=learning_curve")
    assert len(jobs) == len(LEARNING_CURVE_CONDITIONS) * 3 * 3 and set(LEARNING_CURVE_CONDITIONS) <= set(LARGE_EXPERIMENTS)
    assert {a for j in jobs for a in j if a.startswith("data.train_first=")} == \
        {"data.train_first=480", "data.train_first=1000", "data.train_first=2500"}


def test_slurm_launcher_and_ddp_trainer_compose() -> None:
    cfg = composed("grid=study", "experiment=grid/v2_c6_o9_notx_a4", "hydra/launcher=slurm", "trainer=ddp",
                   "hydra.launcher.partition=gpu", hydra=True)
    launcher = cfg.hydra.launcher
    assert launcher._target_.endswith("SlurmLauncher") and launcher.partition == "gpu"
    assert launcher.gpus_per_node == launcher.tasks_per_node == cfg.trainer.devices == 4  # one task per GPU
    assert instantiate(launcher) is not None
    trainer = instantiate(cfg.trainer, accelerator="cpu", default_root_dir=None, logger=False)
    assert type(trainer.strategy).__name__ == "DDPStrategy" and trainer.num_devices == 4
    single = composed("grid=study", "experiment=grid/v1_c1_o4_a2", "hydra/launcher=slurm", hydra=True).hydra.launcher
    assert single.gpus_per_node == single.tasks_per_node == 1
    # generation jobs have no trainer
    generation = composed("hydra/launcher=slurm", config_name="generate", hydra=True).hydra.launcher
    assert generation.gpus_per_node == generation.tasks_per_node == generation.nodes == 1


def test_runs_recorded_before_a_setting_moved_into_the_yaml_are_still_the_same_runs(tmp_path: Path) -> None:
    """``data.max_frames`` was a Python default when the first grid runs were recorded; their
    results.json lack it and must still count as this config's runs, but not a changed value."""
    current = {"config": resolved_config(compose_run(tmp_path, Path("data"), "experiment=grid/v1_c1_o4_a4", "grid=small"))}
    recorded = copy.deepcopy(current)
    del recorded["config"]["data"]["max_frames"], recorded["config"]["model"]["core"]["dropout"]
    assert differing_keys(recorded, current) == []
    recorded["config"]["data"]["max_frames"] = 50
    assert differing_keys(recorded, current) == ["data.max_frames"]


# --------------------------------------------------------------------------- the table

@pytest.fixture(scope="module")
def fabricated(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Three seeds of V1-C1-O4-X-A2, two without joints, one of V2-C6-O9-notX-A4."""
    root = tmp_path_factory.mktemp("fabricated")
    for seed in range(3):
        fabricate_run(root, "v1_c1_o4_a2", seed, 0.5 + 0.1 * seed)
    for seed, accuracy in [(0, 0.2), (1, 0.4)]:
        fabricate_run(root, "nojoints_v1_c1_o4_a2", seed, accuracy)
    fabricate_run(root, "v2_c6_o9_notx_a4", 0, 0.6)
    return root


def block(rows: list[list[str]], title: str) -> dict[str, dict[str, str]]:
    """{set label: {column label: cell}} of one block of the table's rows."""
    labels = rows[0][2:]
    start = next(i for i, row in enumerate(rows) if row[0] == title)
    return {row[1]: dict(zip(labels, row[2:])) for row in rows[start:start + 5]}


def test_table_means_stds_and_layout(fabricated: Path, tmp_path: Path) -> None:
    table = build_table([fabricated])
    rows = table.rows()
    assert rows[0] == ["block", "set", "O4-X A2", "O4-X A4", "O9-notX A2", "O9-notX A4", "O9-X A2", "O9-X A4"]
    assert [r[0] for r in rows if r[0]][1:] == ["V1 C1", "V1 C6", "V2 C1", "V2 C6", "V1 C1, no joints",
                                                "V1 C6, no joints"]
    v1c1 = block(rows, "V1 C1")
    assert [v1c1[s]["O4-X A2"] for s in ("train", "val", "constant", "generalization", "seeds")] == \
        ["90.0 (10.0)", "80.0 (10.0)", "70.0 (10.0)", "60.0 (10.0)", "3"]  # 0.5, 0.6, 0.7 + offsets
    assert v1c1["generalization"]["O4-X A4"] == MISSING and v1c1["seeds"]["O9-X A4"] == "0"
    no_joints = block(rows, "V1 C1, no joints")
    assert no_joints["generalization"]["O4-X A2"] == "30.0 (14.1)" and no_joints["seeds"]["O4-X A2"] == "2"
    v2c6 = block(rows, "V2 C6")  # V2 rows read the V2 test sets; a single run has no std
    assert [v2c6[s]["O9-notX A4"] for s in ("train", "val", "constant", "generalization", "seeds")] == \
        ["90.0", "80.0", "50.0", "40.0", "1"]
    assert v2c6["train"]["O9-X A2"] == "" and block(rows, "V1 C6")["seeds"]["O9-X A4"] == ""  # not in the study
    cell = table.cells[("v1_c1_o4_a2", True)]
    assert cell.seeds == (0, 1, 2)
    assert [cell.interactions[s].mean for s in table.held_out] == pytest.approx([0, 0.25, 0.5, 0.75])

    written = table.write(tmp_path / "table")
    markdown, table_csv, latex, conditions = (p.read_text() for p in written[:4])
    assert "| **V1 C1** | train | 90.0 (10.0) | missing |" in markdown
    assert "Sentences per set (n_sentences): train 480, val 60, constant 40, generalization 40." in markdown
    assert list(csv.reader(io.StringIO(table_csv))) == rows
    assert r"\multicolumn{2}{c}{O4-X}" in latex and r"V1 C1 & train & 90.0 (10.0) & missing" in latex
    assert all(p.stat().st_size > 0 for p in written[4:])
    lines = [line for line in conditions.splitlines() if line.startswith("| V")]  # study order, joints first
    assert lines == ["| V1 C1 O4-X A2 | 3 | 90.0 ± 10.0 | 80.0 ± 10.0 | 70.0 ± 10.0 | 60.0 ± 10.0 | 60.0 / 100.0 / 30.0 |",
                     "| V2 C6 O9-notX A4 | 1 | 90.0 | 80.0 | 50.0 | 40.0 | 60.0 / 100.0 / 30.0 |",
                     "| V1 C1 O4-X A2, no joints | 2 | 60.0 ± 14.1 | 50.0 ± 14.1 | 40.0 ± 14.1 | 30.0 ± 14.1 | 30.0 / 100.0 / 15.0 |"]


def test_table_lists_the_commits_its_runs_were_made_with(fabricated: Path, tmp_path: Path,
                                                        capsys: pytest.CaptureFixture[str]) -> None:
    """Under the table: each commit of the runs' results.json provenance with its number of runs
    (dirty ones counted), runs without a commit, and runs recorded without provenance; the
    numbers themselves do not depend on it."""
    runs = tmp_path / "runs"
    shutil.copytree(fabricated, runs)
    # a: a commit of this repository; b: one in no branch of it (amended, or never pushed)
    a = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "HEAD~1"], capture_output=True, text=True, check=True).stdout.strip()
    b = "0" * 39 + "1"  # sorts before any real hash: the listing order is fixed
    vm = {"cpu": "AMD EPYC", "cpu_cores": 2, "gpus": []}
    provenance = {("v1_c1_o4_a2", 0): {"commit": a, "dirty": False, "machine": vm, "date": "2026-12-14"},
                  ("v1_c1_o4_a2", 1): {"commit": a, "dirty": True, "machine": vm, "date": "2026-12-16"},
                  ("v1_c1_o4_a2", 2): {"commit": b, "dirty": False, "machine": {"cpu": "Xeon", "cpu_cores": 16,
                                                                             "gpus": ["NVIDIA H100"],
                                                                             "cpu_identity": {"family": "6", "model": "143"}}},
                  ("nojoints_v1_c1_o4_a2", 0): {"commit": b, "dirty": None, "branch": "main"},
                  ("v2_c6_o9_notx_a4", 0): {"commit": None, "dirty": None}}
    for (experiment, seed), recorded in provenance.items():
        file = runs / experiment / f"seed_{seed}" / "results.json"
        file.write_text(json.dumps(json.loads(file.read_text()) | {"provenance": recorded}))
    listing = ["Commits the runs were made with (results.json provenance; dirty: with uncommitted changes):", "",
               f"- `{b}`: 2 runs (1 with unknown dirty state, in no branch of this repository)", f"- `{a}`: 2 runs (1 dirty)",
               "- commit unknown (not run from a git checkout): 1 run", "- not recorded: 1 run"]
    table = build_table([runs])
    assert table.rows() == build_table([fabricated]).rows()
    markdown = table.markdown()
    assert markdown.endswith("\n\n" + "\n".join(listing) + "\n")
    assert markdown.index(listing[0]) > markdown.rindex("| **V1 C6, no joints** |")
    assert build_table([fabricated]).markdown().endswith("):\n\n- not recorded: 6 runs\n")
    # Under the figures, in a line: the commits, the machines (with the CPU's generation where
    # recorded) and the days (runs recorded without a day count their commit's, here unknown to git).
    assert table.commits.stamp() == (f"measured 6 runs at {b[:7]} (2), {a[:7]} (2, 1 dirty), no git checkout (1) · "
                                     "AMD EPYC, 2 cores, no GPU (2); Xeon (family 6 model 143), 16 cores, 1 GPU (NVIDIA H100) (1) · "
                                     "2026-12-14 to 2026-12-16 · 1 without provenance")
    assert build_table([fabricated]).commits.stamp() == "measured 6 runs · provenance not recorded"

    run_cli("tools/make_table.py", str(runs), "--out", str(tmp_path / "table"))
    assert "\n".join(listing) in capsys.readouterr().out
    assert (tmp_path / "table" / "study_table.md").read_text() == markdown


def test_table_refuses_other_grids_and_repeated_seeds(fabricated: Path, tmp_path: Path) -> None:
    other = tmp_path / "other"
    fabricate_run(other, "v1_c1_o4_a4", 0, 0.5, "data.episodes.train=5000")
    with pytest.raises(ValueError, match=r"not a run of the same grid.*data\.episodes\.train"):
        build_table([fabricated, other])
    again = tmp_path / "again"
    shutil.copytree(fabricated / "v1_c1_o4_a2" / "seed_1", again / "seed_1")
    with pytest.raises(ValueError, match="both seed 1 of v1_c1_o4_a2"):
        build_table([fabricated, again])


@pytest.mark.long
def test_findings_are_judged_pair_by_pair_with_welch_tests(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """Each finding's pairs (conditions that differ in its knob only) get Welch's test over the
    seeds: a large consistent rise agrees with the study, a consistent fall contradicts it, a
    difference the seeds do not bear out stays undecided; make_table writes findings.md."""
    generalization = {"v1_c1_o4_a2": (0.10, 0.12, 0.14), "v1_c6_o4_a2": (0.80, 0.82, 0.84),
                      "nojoints_v1_c1_o4_a2": (0.50, 0.52, 0.54), "v1_c1_o9_notx_a2": (0.10, 0.30, 0.50)}
    for experiment, values in generalization.items():
        for seed, value in enumerate(values):
            fabricate_run(tmp_path / "runs", experiment, seed, value)
    pairs = {(p.finding.knob, p.before, p.after): p for p in findings.judge(build_table([tmp_path / "runs"]))}
    assert set(pairs) == {("colours", ("v1_c1_o4_a2", True), ("v1_c6_o4_a2", True)),
                          ("joints", ("v1_c1_o4_a2", False), ("v1_c1_o4_a2", True)),
                          ("objects", ("v1_c1_o4_a2", True), ("v1_c1_o9_notx_a2", True))}
    colours, joints, objects = (pairs[k] for k in sorted(pairs))
    assert colours.test == pytest.approx((0.70, stats.ttest_ind([.8, .82, .84], [.1, .12, .14], equal_var=False).pvalue))
    assert (colours.verdict, joints.verdict, objects.verdict) == (findings.AGREES, findings.CONTRADICTS, findings.UNDECIDED)

    run_cli("tools/make_table.py", str(tmp_path / "runs"), "--out", str(tmp_path / "table"))
    written = (tmp_path / "table" / findings.FINDINGS_FILE).read_text()
    assert "| 3. colour overlap raises it (C1 -> C6) | 1 | 1 | 0 | 0 |" in written
    assert "| 5. | V1 C1 O4-X A2, no joints | V1 C1 O4-X A2 | 52.0 ± 2.0 (n=3) | 12.0 ± 2.0 (n=3) | -40.0 |" in written


def test_welch_test_between_spreads() -> None:
    """A side with one run is not tested; without variance on either side equal means give
    p = 1 and different ones p = 0; otherwise scipy's Welch test."""
    assert welch(Spread.of([0.5]), Spread.of([0.1, 0.2])) is None
    assert welch(Spread.of([0.0, 0.0]), Spread.of([0.0, 0.0, 0.0])) == (0.0, 1.0)
    assert welch(Spread.of([1.0, 1.0]), Spread.of([0.0, 0.0])) == (1.0, 0.0)
    diff, p = welch(Spread.of([0.3, 0.5, 0.4]), Spread.of([0.1, 0.2]))
    assert diff == pytest.approx(0.25) and p == pytest.approx(stats.ttest_ind([.3, .5, .4], [.1, .2], equal_var=False).pvalue)
    with warnings.catch_warnings():  # one side the same on every seed: defined, and quiet
        warnings.simplefilter("error")
        diff, p = welch(Spread.of([0.999, 0.999, 0.999]), Spread.of([0.8, 0.7, 0.9]))
    assert diff == pytest.approx(0.199) and p == pytest.approx(stats.ttest_1samp([.8, .7, .9], 0.999).pvalue)


# --------------------------------------------------------------------------- real sweeps

SWEEP = ["-m", "grid=small", "experiment=grid/v1_c6_o4_a4,grid/nojoints_v1_c6_o4_a4", "seed=0", "scale=tiny",
         "data.episodes.train=8", "data.episodes.val=4", "data.generation_workers=1", "trainer.max_epochs=1",
         "+trainer.enable_progress_bar=false"]
EXPERIMENTS = ("v1_c6_o4_a4", "nojoints_v1_c6_o4_a4")


def train_cli(*args: str) -> None:
    """train.py with the working directory as its project root (paths.root_dir: where relative
    paths are anchored), so a sweep writes into the test's folder, never into the repository."""
    run_cli("train.py", *args, f"paths.root_dir={Path.cwd()}")


@pytest.fixture
def in_clone(tmp_path: Path, data_dir: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """A folder standing in for a clone (its project root: outputs/, experiments/results/ land in
    it, see ``SWEEP``), run from inside it; datasets come from the session's cache."""
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("MMLANG_DATA_DIR", str(data_dir))
    monkeypatch.setenv("HYDRA_FULL_ERROR", "1")
    return tmp_path


def outputs(clone: Path) -> dict[str, Path]:
    return {e: clone / "outputs/grid/small" / e / "seed_0" for e in EXPERIMENTS}


def stored(clone: Path) -> dict[str, Path]:
    return {e: clone / "experiments/results/small" / e / "seed_0/results.json" for e in EXPERIMENTS}


@pytest.mark.long
def test_two_condition_sweep_runs_into_the_table_and_skips_finished_runs(in_clone: Path) -> None:
    train_cli(*SWEEP, "logger=csv")
    runs, copies = outputs(in_clone), stored(in_clone)
    assert all(copies[e].read_bytes() == (runs[e] / "results.json").read_bytes() for e in EXPERIMENTS)

    table = build_table([in_clone / "experiments/results/small"])
    assert set(table.cells) == {("v1_c6_o4_a4", True), ("v1_c6_o4_a4", False)}
    for title in ("V1 C6", "V1 C6, no joints"):
        cells = block(table.rows(), title)
        assert cells["seeds"]["O4-X A4"] == "1" and cells["generalization"]["O4-X A4"] != MISSING
        assert cells["generalization"]["O4-X A2"] == MISSING
    assert all(p.is_file() for p in table.write(in_clone / "table"))

    # Restarted: finished runs are skipped, a missing committed copy is made again.
    results = {e: (runs[e] / "results.json").stat().st_mtime_ns for e in EXPERIMENTS}
    copies["nojoints_v1_c6_o4_a4"].unlink()
    train_cli(*SWEEP, "logger=csv")
    assert {e: (runs[e] / "results.json").stat().st_mtime_ns for e in EXPERIMENTS} == results
    assert all([p.name for p in (runs[e] / "csv").iterdir()] == ["version_0"] for e in EXPERIMENTS)  # no training
    assert copies["nojoints_v1_c6_o4_a4"].read_bytes() == (runs["nojoints_v1_c6_o4_a4"] / "results.json").read_bytes()

    # A fresh clone with the committed copies only: nothing trains again either.
    shutil.rmtree(in_clone / "outputs")
    train_cli(*SWEEP, "logger=csv")
    for e in EXPERIMENTS:
        assert "is finished" in (runs[e] / "train.log").read_text()
        assert not (runs[e] / "csv").exists() and not (runs[e] / "checkpoints").exists()  # no training


@pytest.mark.long
def test_finish_wandb_ends_the_active_run(tmp_path: Path) -> None:
    import wandb

    wandb.init(mode="offline", dir=str(tmp_path), project="mmlang-test")
    finish_wandb()
    assert wandb.run is None
    finish_wandb()  # no run: nothing to do


@pytest.mark.slow
def test_each_run_has_its_own_wandb_run_and_an_interrupted_one_resumes(in_clone: Path) -> None:
    train_cli(*SWEEP)  # the default logger: wandb (offline) and CSV
    runs, copies = outputs(in_clone), stored(in_clone)
    assert all(len(list((runs[e] / "wandb").glob("offline-run-*"))) == 1 for e in EXPERIMENTS)
    finished = copies["v1_c6_o4_a4"].stat().st_mtime_ns
    copies["nojoints_v1_c6_o4_a4"].unlink()  # interrupted after its last checkpoint, before results
    (runs["nojoints_v1_c6_o4_a4"] / "results.json").unlink()
    train_cli(*SWEEP)
    assert copies["v1_c6_o4_a4"].stat().st_mtime_ns == finished
    assert [p.name for p in (runs["v1_c6_o4_a4"] / "csv").iterdir()] == ["version_0"]  # no second training
    assert "resuming from" in (runs["nojoints_v1_c6_o4_a4"] / "train.log").read_text()
    assert copies["nojoints_v1_c6_o4_a4"].is_file()


@pytest.mark.parametrize("damage", ["truncated", "no metrics"])
def test_a_broken_results_json_is_named_with_what_to_do(damage: str, tmp_path: Path) -> None:
    """A results.json cut off by a crash (or not a run's results) stops the table tool and the
    grid's skip with the file's name and the fix, not a bare JSONDecodeError or KeyError."""
    source = CONF.parent / "experiments" / "results" / "small" / "v1_c6_o4_a4" / "seed_0" / "results.json"
    results = tmp_path / "results" / "v1_c6_o4_a4" / "seed_0" / "results.json"
    results.parent.mkdir(parents=True)
    text = source.read_text()
    results.write_text(text[: len(text) // 2] if damage == "truncated" else json.dumps({"config": {}}))
    with pytest.raises(BrokenFileError, match=f"{results}.*delete it"):
        build_table([tmp_path / "results"])
    cfg = compose_run(tmp_path / "out", tmp_path / "data", "grid=small", "experiment=grid/v1_c6_o4_a4",
                      f"grid.results_dir={tmp_path / 'results'}")
    with pytest.raises(BrokenFileError, match=f"{results}.*delete it and rerun the grid"):
        GridRun.of(cfg).finished(cfg)


def test_the_learning_curve_tests_each_size_against_the_whole_split(tmp_path: Path) -> None:
    """From real results.json files: the grid's V1-C6-O4-A4 runs as the whole split (480), and
    the same runs as trained on its first 120 with generalization 40 points lower (Welch:
    significant); conditions without a curve are passed over, another schedule refused."""
    grid = ROOT / "experiments" / "results" / "small"
    for seed_dir in sorted((grid / "v1_c6_o4_a4").glob("seed_*")):
        run = json.loads((seed_dir / "results.json").read_text())
        run["config"]["data"]["train_first"] = 120
        run["metrics"]["test_generalization_v1"]["free_running"]["sentence_acc"] -= 0.4 + 0.01 * run["config"]["seed"]
        out = tmp_path / "curve" / "v1_c6_o4_a4" / "train_120" / seed_dir.name / "results.json"
        out.parent.mkdir(parents=True)
        out.write_text(json.dumps(run))
    curve = build_learning_curve([tmp_path / "curve", grid / "v1_c6_o4_a4", grid / "v1_c1_o4_a4"])
    assert set(curve.points) == {("v1_c6_o4_a4", 120), ("v1_c6_o4_a4", 480)}
    small, whole = curve.points[("v1_c6_o4_a4", 120)], curve.points[("v1_c6_o4_a4", 480)]
    assert small["generalization"].mean == pytest.approx(whole["generalization"].mean - 0.41, abs=1e-9)
    assert small["val"] == whole["val"] and small["generalization"].n == 3
    row = next(line for line in curve.markdown().splitlines() if line.startswith("| V1 C6 O4 A4 | 120 |"))
    assert row.endswith("| -41.0 against 480 (p < 0.001) |")
    values = [(math.log(n), v) for n in (120, 480) for v in curve.points[("v1_c6_o4_a4", n)]["generalization"].values]
    fit = stats.linregress(*zip(*values))
    assert curve.trend("v1_c6_o4_a4") == pytest.approx((fit.slope, fit.pvalue, 6))
    assert f"| V1 C6 O4 A4 | 6 | {100 * fit.slope:+.1f} points | p < 0.001 |" in curve.markdown()
    assert all(p.is_file() for p in curve.write(tmp_path / "table"))
    other = tmp_path / "curve" / "v1_c6_o4_a4" / "train_120" / "seed_0" / "results.json"
    run = json.loads(other.read_text())
    run["config"]["model"]["optimizer"]["lr"] = 3e-3
    other.write_text(json.dumps(run))
    with pytest.raises(ValueError, match=r"not a run of the same scale and schedule .* differ in \['model.optimizer.lr'\]"):
        build_learning_curve([grid / "v1_c6_o4_a4", tmp_path / "curve"])


def test_two_scales_side_by_side_test_each_condition_and_rejudge_the_findings(tmp_path: Path) -> None:
    """From real results.json files: grid=large's V1-C6-O4-A4 runs beside the small grid's, and a
    V1-C6-O9-notX-A4 at the large scale made of them with generalization 30 points lower: each
    condition's scales are Welch-tested, the fit gap is train minus val per seed, and finding 2
    on that pair is judged at both scales (the small grid's real verdict, "opposite" at the
    large); the scales passed the wrong way round are refused."""
    small, large = ROOT / "experiments" / "results" / "small", ROOT / "experiments" / "results" / "large"
    for seed_dir in sorted((large / "v1_c6_o4_a4").glob("seed_*")):
        run = json.loads((seed_dir / "results.json").read_text())
        run["config"]["data"]["condition"]["name"] = "v1_c6_o9_notx_a4"
        run["metrics"]["test_generalization_v1"]["free_running"]["sentence_acc"] -= 0.3 + 0.01 * run["config"]["seed"]
        out = tmp_path / "large" / "v1_c6_o9_notx_a4" / seed_dir.name / "results.json"
        out.parent.mkdir(parents=True)
        out.write_text(json.dumps(run))
    shutil.copytree(large / "v1_c6_o4_a4", tmp_path / "large" / "v1_c6_o4_a4")
    smaller_runs = [small / "v1_c6_o4_a4", small / "v1_c6_o9_notx_a4", small / "v1_c1_o4_a4"]
    comparison = build_scale_comparison(smaller_runs, [tmp_path / "large"])
    assert comparison.keys == [("v1_c6_o4_a4", True), ("v1_c6_o9_notx_a4", True)]  # the larger scale's only
    text = comparison.markdown()
    small_gen = comparison.smaller.spread("v1_c6_o4_a4", True, "test_generalization_{v}")
    large_gen = comparison.larger.spread("v1_c6_o4_a4", True, "test_generalization_{v}")
    diff, p = welch(large_gen, small_gen)
    row = next(line for line in text.splitlines() if line.startswith("| V1 C6 O4 A4 |"))
    assert f"| {small_gen.percent()} | {large_gen.percent()} | {100 * diff:+.1f} (p = {p:.3f}) |" in row
    train, val = (comparison.larger.spread("v1_c6_o4_a4", True, s) for s in ("train_final", "val_final"))
    assert fit_gap(comparison.larger, "v1_c6_o4_a4", True).values == tuple(t - v for t, v in zip(train.values, val.values))
    assert "train 480 episodes" in text and "val 60 against 2500; generalization 250 against 1000" in text
    small_pair = next(p for p in findings.judge(comparison.smaller)
                      if p.before == ("v1_c6_o4_a4", True) and p.after == ("v1_c6_o9_notx_a4", True))
    judged = next(line for line in text.splitlines() if "(O4 -> O9-notX)" in line)
    assert f"| {100 * small_pair.test[0]:+.1f} (p = {small_pair.test[1]:.3f}), {small_pair.verdict} |" in judged
    assert judged.endswith("(p < 0.001), opposite |")
    assert all(p.is_file() for p in comparison.write(tmp_path / "table"))
    with pytest.raises(ValueError, match="train on 5000 episodes and the larger's on 480"):
        build_scale_comparison([tmp_path / "large"], smaller_runs)


def test_the_variance_study_tells_the_test_draw_s_share_from_the_seeds(tmp_path: Path) -> None:
    """From real results.json files: the grid's three V1-C6-O4-A4 runs as the training seeds of
    each of three data seeds (so the data seed adds nothing), each test set's further draws 5 and
    10 points above the first: the test draw's spread is 5 points, the data seed's 0, the
    training seeds' that of the grid's own runs; a missing run is refused."""
    grid = ROOT / "experiments" / "results" / "small" / "v1_c6_o4_a4"
    for d in range(3):
        for seed_dir in sorted(grid.glob("seed_*")):
            run = json.loads((seed_dir / "results.json").read_text())
            run["config"]["data"].update(seed=d, test_seed=0, more_test_seeds=[1, 2])
            for name in run["config"]["data"]["test_sets"]:
                for t in (1, 2):
                    drawn = copy.deepcopy(run["metrics"][name])
                    drawn["free_running"]["sentence_acc"] += 0.05 * t
                    run["metrics"][f"{name}_draw{t}"] = drawn
            out = tmp_path / f"data_{d}" / seed_dir.name / "results.json"
            out.parent.mkdir(parents=True)
            out.write_text(json.dumps(run))
    study = build_variance_study([tmp_path])
    spreads = study.spreads("test_generalization_v1")
    own = [json.loads((s / "results.json").read_text())["metrics"]["test_generalization_v1"]["free_running"]["sentence_acc"]
           for s in sorted(grid.glob("seed_*"))]
    assert spreads["test draw"] == pytest.approx(0.05) and spreads["data seed"] == pytest.approx(0.0, abs=1e-12)
    assert spreads["training seed"] == pytest.approx(stats.tstd(own)) == pytest.approx(spreads["as the grid reports"])
    means, p = study.draw_means("test_generalization_v1", 3)
    assert means == pytest.approx([sum(own) / 3 + 0.05 * t for t in range(3)])
    assert p == 0.0  # every run 5 points up per draw: blocked by run, no residual (a one-way test would not see it)
    assert study.draw_means("test_generalization_v1", 1)[1] == pytest.approx(1.0)
    assert "| test_generalization_v1 | 9 x 3 |" in study.markdown()
    assert all(p.is_file() for p in study.write(tmp_path / "table"))
    (tmp_path / "data_2" / "seed_2" / "results.json").unlink()
    with pytest.raises(ValueError, match=r"missing \(data seed, training seed\): \[\(2, 2\)\]"):
        build_variance_study([tmp_path])


def test_a_rerun_grid_is_set_beside_the_runs_it_repeats_condition_and_verdict(tmp_path: Path) -> None:
    """Fabricated runs of two conditions differing in one knob: the rerun's O9-notX seeds fall to
    the O4 level, so the original's 'as the study' verdict becomes 'undecided' there; a rerun of
    another config is refused, and so is a rerun folder with no finished run."""
    original, rerun = tmp_path / "small", tmp_path / "rerun"
    for seed, noise in enumerate((0.0, 0.01, -0.01)):
        fabricate_run(original, "v1_c6_o4_a4", seed, 0.50 + noise)
        fabricate_run(original, "v1_c6_o9_notx_a4", seed, 0.80 + noise)
        fabricate_run(rerun, "v1_c6_o4_a4", seed, 0.52 + noise)
        fabricate_run(rerun, "v1_c6_o9_notx_a4", seed, 0.52 - noise)
    fabricate_run(original, "v1_c1_o4_a4", 0, 0.0)  # a cell the rerun has not made: not shown
    replication = build_replication([original], [rerun])
    assert replication.keys == [("v1_c6_o4_a4", True), ("v1_c6_o9_notx_a4", True)]
    text = replication.markdown()
    before, after = (replication.original.spread("v1_c6_o4_a4", True, "test_generalization_{v}"),
                     replication.rerun.spread("v1_c6_o4_a4", True, "test_generalization_{v}"))
    diff, p = welch(after, before)
    row = next(line for line in text.splitlines() if line.startswith("| V1 C6 O4 A4 |"))
    assert row.startswith("| V1 C6 O4 A4 | 3/3 |") and f"| {before.percent()} | {after.percent()} | {100 * diff:+.1f} (p = {p:.3f}) |" in row
    (original_pair, rerun_pair), = [(o, r) for o, r in replication.pairs() if "(O4 -> O9-notX)" in r.finding.title]
    assert original_pair.verdict == findings.AGREES and rerun_pair.verdict == findings.UNDECIDED
    judged = next(line for line in text.splitlines() if "(O4 -> O9-notX)" in line)
    assert ", as the study | +0.0 (p = " in judged and judged.endswith("), undecided | no |")
    assert "Pairs the rerun tests: 1; with the same verdict in both: 0." in text
    assert "Committed runs: measured 7 runs · provenance not recorded" in text
    assert all(p.is_file() for p in replication.write(tmp_path / "table"))
    other = tmp_path / "other"
    fabricate_run(other, "v1_c6_o4_a4", 0, 0.5, "trainer.max_epochs=3")
    with pytest.raises(ValueError, match="does not repeat .* differ in \\['trainer.max_epochs'\\]"):
        build_replication([original], [other])
    (tmp_path / "started").mkdir()  # a rerun folder before its first run finishes
    with pytest.raises(FileNotFoundError, match="no results.json under .*started"):
        build_replication([original], [tmp_path / "started"])

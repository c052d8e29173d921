"""Leave-outs as a variable of the study: the six grid-wide ones valid on every condition and
sharing their test sets, drawn ones valid per condition, the rules refused before any data, the
held-out interactions absent from generated training arrays, and model choice kept off the test
leave-outs."""

from __future__ import annotations

import statistics
from collections import Counter
from pathlib import Path

import pytest
from helpers import ROOT, compose_run, composed, fabricate_run, run_cli, swept_jobs
from hydra.utils import instantiate
from scipy import stats

from mmlang.data import generate as generation
from mmlang.data.conditions import (
    DEV_TUNING_CONDITIONS,
    GRID_EXPERIMENTS,
    STUDY_CONDITIONS,
    TEST_GENERALIZATION_V1,
    TEST_SPLITS,
    TRAIN,
    TRAINING_SPLITS,
    VAL,
    Condition,
)
from mmlang.data.leave_outs import (
    DEV,
    DEV_GRID_LEAVE_OUTS,
    FIRST_TEST_DRAW,
    GRID_LEAVE_OUTS,
    STUDY,
    TEST,
    TEST_APPEARANCES,
    ProtocolError,
    dev_generalization,
    drawn,
    leave_out_of,
    role,
)
from mmlang.data.storage import SplitSpec, load_split, world_from_config
from mmlang.grid import GridRun
from mmlang.language import Interaction
from mmlang.records import differing_keys
from mmlang.reporting.architecture_leave_outs import build_architectures_across_leave_outs
from mmlang.reporting.findings import AGREES
from mmlang.reporting.leave_outs import HOLDS, STUDY_ONLY, build_leave_out_study
from mmlang.reporting.repeats import p_text
from mmlang.reporting.tuning import build_dev_tuning_table
from mmlang.training import ConfigError, resolved_config, run

TINY_WORLD = world_from_config(32, 18)
#: The study's held-out interactions, as the paper lists them.
STUDY_HELD_OUT = {Interaction("pushed left", "yellow", "banana"), Interaction("pushed left", "white", "football"),
                  Interaction("pushed right", "brown", "bottle"), Interaction("pushed right", "red", "ring")}


def condition_of(experiment: str, *overrides: str) -> Condition:
    return instantiate(composed(f"experiment=grid/{experiment}", *overrides).data.condition)


def test_six_grid_wide_leave_outs_the_study_s_among_them_each_pushes_of_the_four_test_objects():
    patterns = set()
    for name, sets in GRID_LEAVE_OUTS.items():
        held_out = [Interaction.of(i) for i in sets["held_out"]]
        assert sorted(i.appearance for i in held_out) == sorted(TEST_APPEARANCES)
        assert Counter(i.action for i in held_out) == {"pushed left": 2, "pushed right": 2}
        assert {Interaction.of(i) for i in sets["constant"]} == {
            Interaction("pushed right" if i.action == "pushed left" else "pushed left", i.colour, i.obj) for i in held_out}
        patterns.add(frozenset(held_out))
    assert len(patterns) == 6 and frozenset(STUDY_HELD_OUT) in patterns
    assert {role(n) for n in DEV_GRID_LEAVE_OUTS} == {DEV}
    assert [n for n in GRID_LEAVE_OUTS if role(n) == TEST] == [STUDY, "left_banana_bottle", "left_football_ring",
                                                               "left_bottle_ring"]


@pytest.fixture(scope="module")
def study_conditions() -> dict[str, Condition]:
    """The 20 conditions as their configs build them, on the study's leave-out."""
    return {name: condition_of(name) for name in STUDY_CONDITIONS}


def with_leave_out(condition: Condition, sets: dict) -> Condition:
    return Condition(**{**condition.to_dict(), **sets})


@pytest.mark.parametrize("leave_out", list(GRID_LEAVE_OUTS))
def test_a_grid_wide_leave_out_is_valid_on_all_20_conditions_which_share_its_test_sets(
        leave_out: str, study_conditions: dict[str, Condition]):
    configured = condition_of("v2_c6_o9_notx_a4", f"leave_out={leave_out}")  # the config group sets these lists
    assert configured == with_leave_out(study_conditions["v2_c6_o9_notx_a4"], GRID_LEAVE_OUTS[leave_out])
    digests: dict[str, set[str]] = {split: set() for split in TEST_SPLITS}
    for c in study_conditions.values():
        c = with_leave_out(c, GRID_LEAVE_OUTS[leave_out])  # valid: built without error
        for split in TEST_SPLITS:
            digests[split].add(SplitSpec(c, split, 4, 0, TINY_WORLD, renderer="lavapipe vulkan 1").digest)
    assert all(len(d) == 1 for d in digests.values())


def test_the_leave_out_is_in_every_dataset_s_content_address_and_the_study_s_addresses_are_unchanged():
    study, other = condition_of("v1_c1_o4_a4"), condition_of("v1_c1_o4_a4", "leave_out=left_bottle_ring")
    assert set(study.held_out) == STUDY_HELD_OUT
    for split in (*TRAINING_SPLITS, *TEST_SPLITS):
        a, b = (SplitSpec(c, split, 4, 0, TINY_WORLD, renderer="lavapipe vulkan 1").digest for c in (study, other))
        assert a != b
    # the default config's condition is the one the study's explicit lists built before leave-outs existed
    explicit = Condition(**{**study.to_dict(), "held_out": [list(i) for i in STUDY_HELD_OUT],
                            "constant": [list(i) for i in study.constant]})
    assert SplitSpec(study, TRAIN, 4, renderer="x").digest == SplitSpec(explicit, TRAIN, 4, renderer="x").digest


def test_a_run_records_its_leave_out_and_older_runs_read_as_the_study_s(tmp_path: Path):
    config = resolved_config(compose_run(tmp_path, tmp_path, "experiment=grid/v1_c1_o4_a4", "leave_out=drawn",
                                         "leave_out.seed=101"))
    assert config["leave_out"]["name"] == "drawn_101"
    assert config["data"]["condition"]["held_out"] == config["leave_out"]["held_out"]  # written out in full
    assert leave_out_of({"config": config}) == "drawn_101"
    old = {"config": {k: v for k, v in config.items() if k != "leave_out"}, "metrics": {}}
    old["config"]["data"] = {**config["data"], "condition": {**config["data"]["condition"],
                                                             "held_out": GRID_LEAVE_OUTS[STUDY]["held_out"]}}
    assert leave_out_of(old) == STUDY
    # a grid run finished before leave-outs were configurable is still the default config's run
    now = resolved_config(compose_run(tmp_path, tmp_path, "experiment=grid/v1_c1_o4_a4"))
    before = {"config": {k: v for k, v in now.items() if k != "leave_out"}}
    assert differing_keys(before, {"config": now}) == []


@pytest.mark.parametrize("experiment", ["v1_c1_o4_a4", "v1_c6_o4_a4", "v2_c6_o9_notx_a4", "v1_c1_o9_x_a2"])
def test_drawn_leave_outs_are_valid_seeded_and_use_the_condition_s_actions_and_colours(
        experiment: str, study_conditions: dict[str, Condition]):
    base = study_conditions[experiment]
    for seed in (3, FIRST_TEST_DRAW + 3):  # the config group draws for the run's condition
        configured = condition_of(experiment, "leave_out=drawn", f"leave_out.seed={seed}")
        assert configured == with_leave_out(base, drawn(base.actions, base.colours, seed))
    seen_actions, seen_colours = set(), set()
    for seed in (*range(12), *range(FIRST_TEST_DRAW, FIRST_TEST_DRAW + 12)):
        c = with_leave_out(base, drawn(base.actions, base.colours, seed))  # valid: built without error
        assert sorted(i.obj for i in c.held_out) == sorted(o for _, o in TEST_APPEARANCES)
        reordered = {o: c[::-1] for o, c in reversed(base.colours.items())}  # a seed names one leave-out
        assert drawn(base.actions[::-1], reordered, seed) == drawn(base.actions, base.colours, seed)
        seen_actions |= {i.action for i in c.held_out}
        seen_colours |= {i.colour for i in c.held_out}
        assert role(f"drawn_{seed}") == (DEV if seed < FIRST_TEST_DRAW else TEST)
    assert seen_actions == set(base.actions)  # pick-ups and put-downs under A4
    if experiment.split("_")[1] == "c6":
        assert len(seen_colours) > 4  # colours other than the C1 ones under C6
    else:
        assert seen_colours == {c for c, _ in TEST_APPEARANCES}


@pytest.mark.parametrize(("held_out", "constant", "message"), [
    # every action of the yellow banana held out: no training episode shows a banana
    ([["pushed left", "yellow", "banana"], ["pushed right", "yellow", "banana"], ["picked up", "yellow", "banana"],
      ["put down", "yellow", "banana"]], [["pushed left", "red", "ring"]],
     r"no training combination is left with the colour 'yellow', the object 'banana'.*rule: every word of a held-out"),
    ([["pushed left", "yellow", "banana"]], [["pushed right", "white", "football"]],
     r"constant interactions must show the held-out objects in their colours.*held out yellow banana; "
     r"constant white football"),
    ([["pushed left", "yellow", "banana"]], [["pushed left", "yellow", "banana"]], "also held out"),
    ([["pushed left", "green", "banana"]], [["pushed right", "green", "banana"]], "'banana' cannot be 'green'"),
])  # fmt: skip
def test_an_invalid_leave_out_is_refused_before_any_data_naming_the_rule(held_out, constant, message, tmp_path: Path):
    def listed(items):
        return "[" + ",".join("[" + ",".join(i) + "]" for i in items) + "]"

    cfg = compose_run(tmp_path / "run", tmp_path / "data", "experiment=tiny", "data=v1_c1_o4_a4",
                      f"leave_out.held_out={listed(held_out)}", f"leave_out.constant={listed(constant)}")
    with pytest.raises(ConfigError, match=message):
        run(cfg)
    assert not (tmp_path / "data").exists()


def _generated(condition: Condition, split: str, n: int, root: Path) -> set[Interaction]:
    spec = SplitSpec(condition, split, n, seed=0, world=TINY_WORLD)
    generation.generate(spec, root, workers=1, progress=False)
    return {Interaction.of(i) for i in load_split(spec, root)["interaction"].tolist()}


@pytest.mark.long
def test_generated_training_arrays_hold_no_held_out_interaction_and_every_constant_one(tmp_path: Path):
    """On raw arrays read back from disk: for each grid-wide leave-out (on V1-C1-O4-A2, whose
    training combinations are exactly the constant ones) and two drawn ones (on V1-C1-O4-A4, one
    dev and one test), train and val avoid the held-out interactions and train shows every
    constant one; the generalization set shows only held-out ones."""
    cases = [("v1_c1_o4_a2", (f"leave_out={name}",)) for name in GRID_LEAVE_OUTS]
    cases += [("v1_c1_o4_a4", ("leave_out=drawn", f"leave_out.seed={seed}")) for seed in (1, FIRST_TEST_DRAW + 1)]
    for experiment, overrides in cases:
        c = condition_of(experiment, *overrides)
        n = len(c.training_combinations())
        trained = {split: _generated(c, split, n, tmp_path) for split in (TRAIN, VAL)}
        assert not (trained[TRAIN] | trained[VAL]) & set(c.held_out), overrides
        assert set(c.constant) <= trained[TRAIN], overrides
        assert _generated(c, TEST_GENERALIZATION_V1, 4, tmp_path) == set(c.held_out), overrides


def test_model_choice_reads_generalization_of_dev_leave_outs_only():
    def result(name: str) -> dict:
        config = {"leave_out": {"name": name}, "data": {"condition": {"visible_objects": 1}}}
        return {"config": config, "metrics": {TEST_GENERALIZATION_V1: {"free_running": {"sentence_acc": 0.5}}}}

    for name in (*DEV_GRID_LEAVE_OUTS, "drawn_0", f"drawn_{FIRST_TEST_DRAW - 1}"):
        assert dev_generalization(result(name)) == 0.5
    for name in (STUDY, "left_bottle_ring", f"drawn_{FIRST_TEST_DRAW}"):
        with pytest.raises(ProtocolError, match=f"test leave-out '{name}'"):
            dev_generalization(result(name))
    with pytest.raises(ValueError, match="unknown leave-out 'drawn'"):
        role("drawn")


def test_the_grid_across_leave_outs_tests_each_finding_pair_over_the_leave_outs(tmp_path: Path) -> None:
    """C1 -> C6 rises on every leave-out (holds across them); the joints help on the study's
    leave-out only (its Welch test agrees, the paired test over leave-outs does not); make_table
    writes the table with the leave-out as a column and the spread beside the seeds'."""
    gains = {"study": 0.30, "left_banana_bottle": 0.25, "left_banana_ring": 0.35, "left_football_bottle": 0.28,
             "left_football_ring": 0.32, "left_bottle_ring": 0.27}
    joints = {"study": 0.2, "left_banana_bottle": -0.2, "left_banana_ring": 0.1, "left_football_bottle": -0.1,
              "left_football_ring": 0.2, "left_bottle_ring": -0.25}
    for name in GRID_LEAVE_OUTS:
        root = tmp_path / ("study" if name == STUDY else f"others/{name}")
        for seed in range(3) if name == STUDY else (0,):
            noise = 0.01 * seed
            fabricate_run(root, "v1_c1_o4_a2", seed, 0.3 + noise, f"leave_out={name}")
            fabricate_run(root, "v1_c6_o4_a2", seed, 0.3 + gains[name] + noise, f"leave_out={name}")
            fabricate_run(root, "nojoints_v1_c1_o4_a2", seed, 0.3 - joints[name] + noise, f"leave_out={name}")
    study = build_leave_out_study([tmp_path / "study"], [tmp_path / "others"])
    pairs = {p.title.split(" ", 1)[0]: p for p in study.pairs}
    assert set(pairs) == {"3.", "5."}
    colours, with_joints = pairs["3."], pairs["5."]
    assert colours.differences == pytest.approx(gains)
    assert colours.test == pytest.approx((statistics.fmean(gains.values()),
                                          stats.ttest_1samp(list(gains.values()), 0).pvalue))
    assert colours.reading == HOLDS
    assert with_joints.study_verdict == AGREES and with_joints.reading == STUDY_ONLY
    assert study.at_seed(("v1_c1_o4_a2", True)) == pytest.approx({n: 0.3 for n in GRID_LEAVE_OUTS})
    spreads = study.spreads()
    assert spreads["leave-out"][1] == pytest.approx(statistics.stdev(0.3 + g for g in gains.values()))
    assert spreads["training seed"] == pytest.approx([0.01] * 3)

    run_cli("tools/make_table.py", str(tmp_path / "study"), "--leave-outs", str(tmp_path / "others"),
            "--out", str(tmp_path / "table"))
    written = (tmp_path / "table" / "leave_outs.md").read_text()
    assert "| V1 C6 O4 A2 | 60.0 (61.0 ± 1.0, n=3) | 55.0 | 65.0 | 58.0 | 62.0 | 57.0 | 59.5 ± 3.6 (n=6) | 3.6 | 1.0 |" in written
    assert "| 3. colour overlap raises it (C1 -> C6) | 1 | 1 | 0 | 0 | 0 | 0 |" in written
    assert (tmp_path / "table" / "generalization_leave_outs.png").is_file()
    with pytest.raises(ValueError, match="no run on the study's leave-out"):
        build_leave_out_study([tmp_path / "others" / "left_banana_ring"], [tmp_path / "others" / "left_bottle_ring"])
    with pytest.raises(ValueError, match="are both .*'left_bottle_ring', 'v1_c1_o4_a2', False, 0.*pass each run once"):
        build_leave_out_study([tmp_path / "study"], [tmp_path / "others", tmp_path / "others" / "left_bottle_ring"])


def test_the_dev_tuning_keeps_the_rate_that_generalizes_on_dev_leave_outs_and_refuses_a_test_one(tmp_path: Path):
    """Spatial attention generalizes best at 3e-3 on both dev leave-outs of both conditions
    (though its validation, fabricated equal, cannot tell): 3e-3 is kept. A run on a test
    leave-out among the trials stops the table with ProtocolError: no choice reads it."""
    trials = tmp_path / "dev_tuning"
    for lr, accuracy in ((3e-4, 0.2), (1e-3, 0.3), (3e-3, 0.5)):
        for name in DEV_GRID_LEAVE_OUTS:
            for experiment in DEV_TUNING_CONDITIONS:
                fabricate_run(trials / f"lr_{lr}" / name, experiment, 0, accuracy, "comparison=dev_tuning",
                              "arch=spatial_attention", f"model.optimizer.lr={lr}", f"leave_out={name}")
    table = build_dev_tuning_table([trials])
    assert table.score("spatial_attention", 3e-3) == pytest.approx(0.5 - 0.1)  # V2's generalization offset: -0.2
    assert table.chosen("spatial_attention") == 3e-3
    run_cli("tools/make_table.py", str(trials), "--dev-tuning", "--out", str(tmp_path / "table"))
    assert "| spatial_attention | " in (tmp_path / "table" / "dev_tuning_table.md").read_text()

    fabricate_run(trials / "test", "v1_c1_o4_a4", 0, 0.9, "comparison=dev_tuning", "arch=spatial_attention",
                  "model.optimizer.lr=0.001", "leave_out=left_bottle_ring")
    with pytest.raises(ProtocolError, match="test leave-out 'left_bottle_ring'"):
        build_dev_tuning_table([trials])


def test_more_seeds_of_dev_trials_are_tabulated_beside_the_trials_and_compared_paired(tmp_path: Path) -> None:
    """Seeds 1 and 2 of V1-C1-O4-A4's dev trials for two architectures: the seed-0 trials (and
    so the kept rate) are unchanged, each row's spread over seeds is tabulated per dev leave-out,
    and the two rows are compared over the (leave-out, seed) runs both made, by a paired t-test."""
    trials = tmp_path / "dev_tuning"
    gains = {(name, seed): 0.1 + 0.05 * seed + 0.1 * i for i, name in enumerate(DEV_GRID_LEAVE_OUTS) for seed in range(3)}
    for arch, offset in (("spatial_attention", 0.0), ("transformer", 1.0)):
        for name in DEV_GRID_LEAVE_OUTS:
            for experiment in DEV_TUNING_CONDITIONS:
                for seed in range(3) if experiment == "v1_c1_o4_a4" else (0,):
                    accuracy = 0.3 + 0.01 * seed + offset * gains[name, seed]
                    fabricate_run(trials / arch / name, experiment, seed, accuracy, "comparison=dev_tuning",
                                  f"arch={arch}", f"leave_out={name}")
    table = build_dev_tuning_table([trials])
    assert table.values[("spatial_attention", 1e-3, "v1_c1_o4_a4", DEV_GRID_LEAVE_OUTS[0])] == pytest.approx(0.3)
    assert table.seeded() == [("spatial_attention", 1e-3, "v1_c1_o4_a4"), ("transformer", 1e-3, "v1_c1_o4_a4")]
    written = table.markdown()
    assert "| spatial_attention (lr 0.001) | V1 C1 O4-X A4 | 31.0 ± 1.0 (3) | 31.0 ± 1.0 (3) | 31.0 ± 0.9 (6) |" in written
    differences = [gains[key] for key in sorted(gains)]
    p = stats.ttest_1samp(differences, 0).pvalue
    assert (f"| V1 C1 O4-X A4 | transformer (lr 0.001) − spatial_attention (lr 0.001) | 6 | "
            f"{100 * statistics.fmean(differences):+.1f} | {p_text(p)} |") in written


def test_the_leave_out_sweeps_run_the_grid_and_the_comparison_on_the_protocol_s_leave_outs(tmp_path: Path):
    """grid=leave_outs: the 30 experiments on the five other grid-wide leave-outs, condition-major;
    comparison=dev_tuning reads dev leave-outs only, comparison=leave_outs test ones only; each
    writes its runs to its own committed folder."""
    others = [n for n in GRID_LEAVE_OUTS if n != STUDY]
    assert swept_jobs("grid=leave_outs") == [[f"experiment=grid/{e}", "seed=0", f"leave_out={n}", "grid=leave_outs"]
                                             for e in GRID_EXPERIMENTS for n in others]
    dev = [dict(o.split("=", 1) for o in job) for job in swept_jobs("comparison=dev_tuning")]
    assert len(dev) == 6 * len(DEV_TUNING_CONDITIONS) * 2 * 3  # 6 architectures, 2 dev leave-outs, 3 rates
    assert {j["leave_out"] for j in dev} == set(DEV_GRID_LEAVE_OUTS)
    test = [dict(o.split("=", 1) for o in job) for job in swept_jobs("comparison=leave_outs")]
    assert len(test) == 4 * 6 * 3 and {role(j["leave_out"]) for j in test} == {TEST}
    for overrides, folder in ((("grid=leave_outs", "experiment=grid/v1_c1_o4_a4", "leave_out=left_bottle_ring"),
                               "experiments/results/small_leave_outs/left_bottle_ring/v1_c1_o4_a4/seed_0"),
                              (("comparison=dev_tuning", "arch=transformer", "experiment=grid/v2_c6_o4_a4",
                                "leave_out=left_banana_ring", "model.optimizer.lr=3e-4"),
                               "experiments/architectures/dev_tuning/small/transformer/lr_0.0003/left_banana_ring/"
                               "v2_c6_o4_a4/seed_0")):
        cfg = compose_run(tmp_path, tmp_path, *overrides)
        assert GridRun.of(cfg).stored == ROOT / folder / "results.json"


def test_the_comparison_across_test_leave_outs_ranks_the_architectures_on_each(tmp_path: Path):
    """Spatial attention beats the LSTM on V1-C1-O4-A4 on every test leave-out but one: its mean,
    the paired test against the LSTM over the leave-outs, the ranking and Kendall's W. A dev
    leave-out's run is passed over (the tuning's), as is a seed other than 0; with more seeds,
    the seeds' table, and the two rows compared over the (leave-out, seed) runs both made."""
    lstm = {"study": 0.10, "left_banana_bottle": 0.20, "left_football_ring": 0.15, "left_bottle_ring": 0.30}
    attention = {"study": 0.50, "left_banana_bottle": 0.10, "left_football_ring": 0.60, "left_bottle_ring": 0.70}
    for name, accuracy in lstm.items():
        fabricate_run(tmp_path / "lstm" / name, "v1_c1_o4_a4", 0, accuracy, f"leave_out={name}")
    for name, accuracy in attention.items():
        fabricate_run(tmp_path / "attention" / name, "v1_c1_o4_a4", 0, accuracy, "comparison=small",
                      "arch=spatial_attention", f"leave_out={name}")
    fabricate_run(tmp_path / "lstm" / "study", "v1_c1_o4_a4", 1, 0.9)  # another seed
    fabricate_run(tmp_path / "dev", "v1_c1_o4_a4", 0, 0.99, "comparison=small", "arch=spatial_attention",
                  "leave_out=left_banana_ring")
    table = build_architectures_across_leave_outs([tmp_path])
    assert table.rows == ["lstm", "spatial_attention"]
    assert table.on("spatial_attention", "v1_c1_o4_a4") == pytest.approx(dict(sorted(attention.items())))
    differences = [attention[n] - lstm[n] for n in sorted(lstm)]
    assert table.against_baseline("spatial_attention", "v1_c1_o4_a4") == pytest.approx(
        (statistics.fmean(differences), stats.ttest_1samp(differences, 0).pvalue))
    order, shared, first, w = table.ranking("v1_c1_o4_a4")
    assert order == ["spatial_attention", "lstm"] and len(shared) == 4
    assert first["left_banana_bottle"] == "lstm" and first["study"] == "spatial_attention"
    assert w == pytest.approx(0.25)  # 3 of 4 leave-outs agree: rank sums 5 and 7 of 2 rows
    assert table.seeded() == []  # the LSTM's second seed is on one leave-out only
    for seed, shift in ((1, 0.1), (2, -0.1)):  # two more seeds on two leave-outs: the seeds' table
        for name in ("study", "left_bottle_ring"):
            fabricate_run(tmp_path / "attention" / name, "v1_c1_o4_a4", seed, attention[name] + shift,
                          "comparison=small", "arch=spatial_attention", f"leave_out={name}")
    run_cli("tools/make_table.py", str(tmp_path), "--across-leave-outs", "--out", str(tmp_path / "table"))
    text = (tmp_path / "table" / "architecture_leave_outs.md").read_text()
    assert "| V1 C1 O4-X A4 | spatial_attention 47.5, lstm 18.8 (4 leave-outs) |" in text  # seed 0 alone
    assert ("| spatial_attention | V1 C1 O4-X A4 | 50.0 ± 10.0 (3) | 10.0 (1) | 70.0 ± 10.0 (3) | 60.0 (1) | "
            "47.5 ± 26.3 (4) | 10.0 (left_banana_bottle) |") in text
    lstm_seeds = {("study", 1): 0.9, ("study", 2): 0.2, ("left_bottle_ring", 1): 0.35, ("left_bottle_ring", 2): 0.25}
    for (name, seed), accuracy in lstm_seeds.items():  # the LSTM seeded too: the two rows compared, paired
        if (name, seed) != ("study", 1):  # made above
            fabricate_run(tmp_path / "lstm" / name, "v1_c1_o4_a4", seed, accuracy, f"leave_out={name}")
    lstm_runs = {**{(n, 0): v for n, v in lstm.items()}, **lstm_seeds}
    attention_runs = {**{(n, 0): v for n, v in attention.items()},
                      **{(n, seed): attention[n] + shift for seed, shift in ((1, 0.1), (2, -0.1))
                         for n in ("study", "left_bottle_ring")}}
    differences = [attention_runs[k] - lstm_runs[k] for k in sorted(lstm_runs)]
    text = build_architectures_across_leave_outs([tmp_path]).markdown()
    assert (f"| V1 C1 O4-X A4 | spatial_attention − lstm | 8 | {100 * statistics.fmean(differences):+.1f} | "
            f"{p_text(stats.ttest_1samp(differences, 0).pvalue)} |") in text

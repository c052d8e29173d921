"""The condition layer: the study's naming scheme and the config files written from it, shipped
configs, validation, balanced seeded splits, the leave-out guarantee."""

from __future__ import annotations

import json
import runpy

import pytest
from hydra.utils import instantiate

from helpers import CONF, ROOT, composed
from mmlang.data.conditions import (
    COMPARISON_CONDITIONS,
    DEV_TUNING_CONDITIONS,
    GRID_EXPERIMENTS,
    NO_JOINTS_CONDITIONS,
    SPLITS,
    TEST_CONSTANT_V1,
    TEST_CONSTANT_V2,
    TEST_GENERALIZATION_V1,
    TEST_GENERALIZATION_V2,
    TEST_SPLITS,
    STUDY_CONDITIONS,
    SWEEPS,
    TRAINING_SPLITS,
    TUNING_CONDITIONS,
    Condition,
    ConditionName,
    EpisodeSpec,
    HeldOutLeakError,
    assert_no_held_out,
    condition_label,
    episode_seed,
    in_study_order,
    plan_split,
    split_counts,
    sweep_experiments,
)
from mmlang.language import COLOUR_WORDS, WORD_ID, Interaction

HELD_OUT = (
    Interaction("pushed left", "yellow", "banana"),
    Interaction("pushed left", "white", "football"),
    Interaction("pushed right", "brown", "bottle"),
    Interaction("pushed right", "red", "ring"),
)
CONSTANT = (
    Interaction("pushed right", "yellow", "banana"),
    Interaction("pushed right", "white", "football"),
    Interaction("pushed left", "brown", "bottle"),
    Interaction("pushed left", "red", "ring"),
)
TEST_APPEARANCES = {("yellow", "banana"), ("white", "football"), ("brown", "bottle"), ("red", "ring")}


@pytest.fixture(scope="module")
def data_configs() -> dict:
    return {name: composed(f"+data={name}", "+leave_out=study", "+scale=study", config_name=None).data for name in STUDY_CONDITIONS}


@pytest.fixture(scope="module")
def conditions(data_configs) -> dict[str, Condition]:
    return {name: instantiate(data.condition) for name, data in data_configs.items()}


def small(**changes) -> dict:
    """Keyword arguments of a valid C1-O4 A2 V1 condition, with ``changes`` applied."""
    kwargs = dict(
        name="t",
        actions=["pushed left", "pushed right"],
        visible_objects=1,
        colours={"banana": ["yellow"], "football": ["white"], "bottle": ["brown"], "ring": ["red"]},
        held_out=[list(i) for i in HELD_OUT],
        constant=[list(i) for i in CONSTANT],
    )
    return kwargs | changes


def test_the_naming_scheme_names_the_study_s_conditions_and_experiments():
    """20 conditions: V1/V2 x C1/C6 x O4-X/O9-notX/O9-X x A2/A4 but C6-O9-X (with six colours per
    object none is exclusive), in table order; the V1 ones also without joints; labels as the
    study writes them."""
    assert len(STUDY_CONDITIONS) == len(set(STUDY_CONDITIONS)) == 20
    assert STUDY_CONDITIONS[:6] == ("v1_c1_o4_a2", "v1_c1_o4_a4", "v1_c1_o9_notx_a2", "v1_c1_o9_notx_a4",
                                    "v1_c1_o9_x_a2", "v1_c1_o9_x_a4")
    assert STUDY_CONDITIONS[-1] == "v2_c6_o9_notx_a4" and not any("_c6_o9_x_" in c for c in STUDY_CONDITIONS)
    assert NO_JOINTS_CONDITIONS == tuple(c for c in STUDY_CONDITIONS if c.startswith("v1_"))
    assert GRID_EXPERIMENTS == STUDY_CONDITIONS + tuple(f"nojoints_{c}" for c in NO_JOINTS_CONDITIONS)
    assert [condition_label(c) for c in ("v1_c1_o4_a4", "v1_c6_o4_a4", "v2_c1_o9_notx_a2", "v1_c1_o9_x_a4")] == \
        ["V1 C1 O4-X A4", "V1 C6 O4 A4", "V2 C1 O9-notX A2", "V1 C1 O9-X A4"]
    for name in STUDY_CONDITIONS:
        c = ConditionName.parse(name)
        assert c.name == name and c.in_study and c.visible_objects == int(name[1])
    assert not ConditionName.parse("v1_c6_o9_x_a4").in_study
    for bad in ("v3_c1_o4_a2", "v1_c1_o4", "nojoints_v1_c1_o4_a2", "v1_c1_o9_a4"):
        with pytest.raises(ValueError, match="is not a condition name"):
            ConditionName.parse(bad)


def test_the_comparison_s_conditions_are_study_conditions_in_their_own_run_order():
    assert set(COMPARISON_CONDITIONS) <= set(STUDY_CONDITIONS) and len(set(COMPARISON_CONDITIONS)) == 6
    assert in_study_order(COMPARISON_CONDITIONS) == ("v1_c1_o4_a4", "v1_c1_o9_notx_a4", "v1_c1_o9_x_a4",
                                                     "v1_c6_o4_a4", "v2_c1_o9_notx_a4", "v2_c6_o4_a4")
    assert sweep_experiments("comparison").split(",") == [f"grid/{c}" for c in COMPARISON_CONDITIONS]
    assert set(SWEEPS) == {"grid", "comparison", "tuning", "dev_tuning", "large", "learning_curve"}
    for tuning in (TUNING_CONDITIONS, DEV_TUNING_CONDITIONS):  # trials of the comparison's settings
        assert set(tuning) <= set(COMPARISON_CONDITIONS)
    assert sweep_experiments("tuning").split(",") == [f"grid/{c}" for c in TUNING_CONDITIONS]
    assert sweep_experiments("dev_tuning").split(",") == [f"grid/{c}" for c in DEV_TUNING_CONDITIONS]
    with pytest.raises(ValueError, match="unknown sweep 'grids'"):
        sweep_experiments("grids")
    with pytest.raises(ValueError, match="not study conditions: v1_c6_o9_x_a4"):
        in_study_order(["v1_c1_o4_a4", "v1_c6_o9_x_a4"])


def test_condition_config_files_are_the_ones_the_naming_scheme_writes():
    """conf/data/<condition>.yaml and conf/experiment/grid/<experiment>.yaml must stay files for
    Hydra; they are exactly what tools/condition_configs.py writes from the naming scheme."""
    tool = runpy.run_path(str(ROOT / "tools" / "condition_configs.py"))
    missing, differing, extra = tool["differences"]()
    problems = [f"{kind}: {p.relative_to(ROOT)}" for kind, paths in
                (("missing", missing), ("differs", differing), ("extra", extra)) for p in paths]
    assert not problems, "run `python tools/condition_configs.py` (or fix mmlang/data/conditions.py): " + \
        "; ".join(problems)
    assert sorted(p.stem for p in (CONF / "data").glob("*.yaml")) == sorted(STUDY_CONDITIONS)
    assert sorted(p.stem for p in (CONF / "experiment" / "grid").glob("*.yaml")) == sorted(GRID_EXPERIMENTS)
    text = tool["grid_experiment"]("nojoints_v1_c6_o4_a2")
    assert "override /data: v1_c6_o4_a2" in text and "experiment_name: nojoints_v1_c6_o4_a2" in text
    assert "joints: null" in text and "joints: null" not in tool["grid_experiment"]("v1_c6_o4_a2")


@pytest.mark.long
def test_every_shipped_condition_composes_and_instantiates(data_configs, conditions):
    for name, c in conditions.items():
        assert isinstance(c, Condition) and c.name == name
        assert c.visible_objects == int(name[1])
        assert set(c.held_out) == set(HELD_OUT) and set(c.constant) == set(CONSTANT)
        assert set(CONSTANT) <= set(c.training_combinations())
        data = data_configs[name]
        assert dict(data.episodes) == {"train": 5000, "val": 2500, "test": 2000}
        assert dict(data.image) == {"width": 398, "height": 224}
        assert data.seed == 0


def test_small_scale_overrides_sizes_only():
    data = composed("+data=v1_c6_o4_a4", "+leave_out=study", "+scale=small", config_name=None).data
    assert dict(data.episodes) == {"train": 480, "val": 60, "test": 250}
    assert dict(data.image) == {"width": 128, "height": 72}
    assert instantiate(data.condition) == instantiate(composed("+data=v1_c6_o4_a4", "+leave_out=study", config_name=None).data.condition)


def test_colour_tables_and_actions(conditions):
    c6 = set(COLOUR_WORDS)
    for name, c in conditions.items():
        objects = set(c.colours)
        assert len(objects) == (4 if "_o4" in name else 9)
        if "_c6_" in name:
            assert all(set(cs) == c6 for cs in c.colours.values())
        else:
            assert all(len(cs) == 1 for cs in c.colours.values())
        pushes = {"pushed left", "pushed right"}
        assert set(c.actions) == (pushes if name.endswith("_a2") else pushes | {"picked up", "put down"})
        assert {i.action for i in c.training_combinations()} <= set(c.actions)
    notx = conditions["v1_c1_o9_notx_a4"].colours
    assert notx == {
        "apple": ("red",), "banana": ("yellow",), "cup": ("yellow",), "football": ("white",), "book": ("brown",),
        "star": ("white",), "bottle": ("brown",), "pylon": ("yellow",), "ring": ("red",),
    }  # fmt: skip


def test_x_table_colours_are_exclusive_to_test_objects(conditions):
    colours = conditions["v1_c1_o9_x_a4"].colours
    test_objects = {o for _, o in TEST_APPEARANCES}
    assert {(cs[0], o) for o, cs in colours.items() if o in test_objects} == TEST_APPEARANCES
    test_colours = {c for c, _ in TEST_APPEARANCES}
    others = {c for o, cs in colours.items() if o not in test_objects for c in cs}
    assert others <= {"green", "blue"} and not others & test_colours


@pytest.mark.parametrize("split", TRAINING_SPLITS)
def test_no_held_out_interaction_in_training_splits(conditions, split):
    for c in conditions.values():
        specs = plan_split(c, split, 1000, seed=3)
        assert not {s.interaction for s in specs} & set(HELD_OUT)
        assert {s.interaction for s in specs} == set(c.training_combinations())


def test_leak_check_accepts_words_ids_and_specs(conditions):
    c = conditions["v1_c6_o4_a2"]
    leak = Interaction("pushed left", "yellow", "banana")
    fine = ("pushed right", "yellow", "banana")
    assert_no_held_out(c, [fine, [WORD_ID[w] for w in fine], *plan_split(c, "train", 50, 0)])
    for item in (leak, list(leak.ids), EpisodeSpec(0, "train", leak, None, 0)):
        with pytest.raises(HeldOutLeakError, match="pushed left yellow banana"):
            assert_no_held_out(c, [fine, item])
    with pytest.raises(ValueError, match="unknown object"):
        assert_no_held_out(c, [("pushed left", "yellow", "pushed right")])


def test_splits_are_balanced_when_not_a_multiple(conditions):
    for c in conditions.values():
        for split in SPLITS:
            n = 4 * len(c.training_combinations()) + 3 if split in TRAINING_SPLITS else 4 * 5 + 3
            counts = split_counts(plan_split(c, split, n, seed=1))
            assert sum(counts.values()) == n and max(counts.values()) - min(counts.values()) <= 1


def test_which_interactions_get_the_extra_episode_depends_on_the_seed(conditions):
    c = conditions["v1_c6_o9_notx_a4"]
    plans = [split_counts(plan_split(c, "train", 300, seed)) for seed in range(4)]
    assert len({frozenset(k for k, n in counts.items() if n == 2) for counts in plans}) > 1


@pytest.mark.parametrize(
    ("split", "expected"),
    [(TEST_CONSTANT_V1, CONSTANT), (TEST_CONSTANT_V2, CONSTANT),
     (TEST_GENERALIZATION_V1, HELD_OUT), (TEST_GENERALIZATION_V2, HELD_OUT)],
)  # fmt: skip
def test_test_sets_hold_exactly_their_four_interactions_equally(conditions, split, expected):
    sentences = sorted(i.sentence for i in expected)
    for c in conditions.values():
        counts = split_counts(plan_split(c, split, 200, seed=0))
        assert sorted(counts) == sentences and set(counts.values()) == {50}
    study = split_counts(plan_split(conditions["v2_c6_o9_notx_a4"], split, 2000, seed=0))
    assert sorted(study) == sentences and set(study.values()) == {500}


def test_test_sets_are_shared_by_every_condition(conditions):
    for split in TEST_SPLITS:
        plans = {tuple(plan_split(c, split, 40, seed=7)) for c in conditions.values()}
        assert len(plans) == 1


def test_distractors(conditions):
    for name, c in conditions.items():
        for split in SPLITS:
            specs = plan_split(c, split, 400, seed=2)
            v2 = split.endswith("_v2") or (split in TRAINING_SPLITS and c.visible_objects == 2)
            if not v2:
                assert all(s.distractor is None for s in specs)
                continue
            pool = set(c.appearances()) if split in TRAINING_SPLITS else TEST_APPEARANCES
            assert all(s.distractor in pool and s.distractor != s.interaction.appearance for s in specs)
            if len(pool) > 2:  # the draw varies, not one fixed partner per target
                assert len({(s.interaction, s.distractor) for s in specs}) > len({s.interaction for s in specs})


def test_distractor_may_share_object_or_colour():
    c = Condition(**small(visible_objects=2, colours={"banana": ["yellow", "red"], "ring": ["red"]}, held_out=[],
                          constant=[]))  # fmt: skip
    pairs = {(s.interaction.appearance, s.distractor) for s in plan_split(c, "train", 200, 0)}
    assert (("yellow", "banana"), ("red", "banana")) in pairs  # same object, other colour
    assert (("red", "ring"), ("red", "banana")) in pairs  # same colour, other object


def test_episodes_depend_only_on_seed_split_and_index(conditions):
    c = conditions["v2_c6_o4_a4"]
    for split in ("train", TEST_GENERALIZATION_V2):
        full = plan_split(c, split, 500, seed=5)
        assert plan_split(c, split, 500, seed=5) == full
        assert plan_split(c, split, 137, seed=5) == full[:137]
        assert [s.episode_seed for s in full] == [episode_seed(5, split, i) for i in range(500)]
        assert len({s.episode_seed for s in full}) == 500
        other = plan_split(c, split, 500, seed=6)
        assert [s.interaction for s in other] != [s.interaction for s in full]
        assert not {s.episode_seed for s in other} & {s.episode_seed for s in full}
    assert episode_seed(5, "train", 0) != episode_seed(5, "val", 0)
    assert episode_seed(0, "train", 0) == 6473194084898978838  # stable across processes and versions


def test_split_order_is_shuffled(conditions):
    c = conditions["v1_c6_o4_a4"]
    order = [s.interaction for s in plan_split(c, "train", len(c.training_combinations()), 0)]
    assert sorted(order, key=lambda i: i.ids) == c.training_combinations() != order


def test_unknown_split_and_bad_sizes(conditions):
    c = conditions["v1_c1_o4_a2"]
    with pytest.raises(ValueError, match="unknown split 'test'.*test_generalization_v2"):
        plan_split(c, "test", 10, 0)
    with pytest.raises(ValueError, match="n_episodes"):
        plan_split(c, "train", -1, 0)
    assert plan_split(c, "train", 0, 0) == []
    empty = Condition(**small(held_out=[]))
    with pytest.raises(ValueError, match="no held-out interactions"):
        plan_split(empty, TEST_GENERALIZATION_V1, 10, 0)


def test_to_dict_is_canonical_and_round_trips(conditions):
    for c in conditions.values():
        d = c.to_dict()
        assert json.loads(json.dumps(d)) == d
        assert Condition(**d) == c
    shuffled = small(actions=["pushed right", "pushed left"], held_out=[list(i) for i in reversed(sorted(HELD_OUT))])
    assert json.dumps(Condition(**shuffled).to_dict()) == json.dumps(Condition(**small()).to_dict())


def test_interaction_words_and_ids():
    i = Interaction("pushed left", "yellow", "banana")
    assert i.sentence == "pushed left yellow banana"
    assert i.ids == (WORD_ID["pushed left"], WORD_ID["yellow"], WORD_ID["banana"])
    assert Interaction.of(i.ids) == Interaction.of(list(i)) == i
    with pytest.raises(ValueError, match="3 words"):
        Interaction.of("pushed left yellow banana")


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"actions": ["pushed left", "jumped"]}, r"unknown word 'jumped' in .* actions; allowed: put down"),
        ({"actions": ["dropped"]}, "unknown word 'dropped'"),
        ({"actions": []}, "actions is empty"),
        ({"actions": "pushed left"}, "must be a list of words"),
        ({"colours": {"banana": ["yellow"], "apples": ["red"]}}, "unknown word 'apples' in .*objects"),
        ({"colours": {"banana": ["yelow"]}}, r"unknown word 'yelow' in .*colours of 'banana'"),
        ({"colours": {"banana": []}}, "colours of 'banana' is empty"),
        ({"colours": {"banana": ["red", "red"]}}, "'red' more than once"),
        ({"visible_objects": 3}, "visible_objects must be 1 or 2, got 3"),
        ({"visible_objects": True}, "visible_objects must be 1 or 2"),
        ({"colours": {"banana": ["red"], "football": ["white"], "bottle": ["brown"], "ring": ["red"]}},
         r"held-out interaction 'pushed left yellow banana': 'banana' cannot be 'yellow' \(allowed colours: red\)"),
        ({"actions": ["pushed right"]},
         "held-out interaction 'pushed left yellow banana': action 'pushed left' is not among the condition's actions"),
        ({"colours": {"banana": ["yellow"]}}, "held-out interaction .*object 'football' is not in the colour table"),
        ({"constant": [["pushed right", "yellow", "banana"], ["pushed right", "red", "ring"]]},
         "also held out: pushed right red ring"),
        ({"constant": [["pushed right", "yellow", "banana"]] * 2}, "listed more than once"),
        ({"held_out": [["pushed left", "yellow"]]}, "expected 3 words"),
        ({"held_out": [["pushed left", "banana", "yellow"]]}, "unknown colour 'banana'"),
        ({"colours": {"banana": ["yellow"]}, "actions": ["pushed left"], "constant": [],
          "held_out": [["pushed left", "yellow", "banana"]]}, "no training combinations"),
        ({"visible_objects": 2, "colours": {"banana": ["yellow"]}, "held_out": [], "constant": []},
         r"visible_objects=2.*only 1 \(colour, object\) combination"),
        ({"name": ""}, "non-empty string"),
    ],
)  # fmt: skip
def test_impossible_conditions_fail_naming_the_problem(changes, message):
    with pytest.raises(ValueError, match=message):
        Condition(**small(**changes))


def test_v2_test_sets_need_two_test_appearances():
    c = Condition(**small(colours={"banana": ["yellow", "red"]}, held_out=[["pushed left", "yellow", "banana"]],
                          constant=[["pushed right", "yellow", "banana"]]))  # fmt: skip
    assert plan_split(c, TEST_GENERALIZATION_V1, 4, 0)
    with pytest.raises(ValueError, match="test objects of split 'test_generalization_v2'.*distractor"):
        plan_split(c, TEST_GENERALIZATION_V2, 4, 0)


def test_two_objects_of_one_class_in_two_colours_allow_v2():
    c = Condition(**small(visible_objects=2, colours={"banana": ["yellow", "red"]}, held_out=[], constant=[]))
    assert {s.distractor for s in plan_split(c, "train", 20, 0)} == {("yellow", "banana"), ("red", "banana")}

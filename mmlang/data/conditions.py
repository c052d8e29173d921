"""Study conditions and split planning: what each dataset may contain, decided before rendering.

A `Condition` is the study's data-composition knob set (actions, visible objects, colour table,
held-out and constant interactions), built from Hydra config and validated on construction so
that an impossible condition fails before any simulator time is spent. `plan_split` turns a
condition into a list of `EpisodeSpec`s: which interaction (and distractor) each episode shows
and the seed of its randomness. Every spec depends only on (condition, seed, split, index), so
rendering the same plan with any number of workers, or a longer plan, repeats the same episodes.

The study's naming scheme is defined here once: its knobs (V1/V2, C1/C6, O4/O9-notX/O9-X,
A2/A4), the condition names built from them and their labels, the study's 20 conditions, the
grid's 30 experiments (the V1 conditions also run without joints, ``nojoints_<name>``) and the
architecture comparison's conditions. The tables (``mmlang.reporting``) and the sweeps
(``${mmlang.sweep:grid}`` in conf/grid/small.yaml) read them from here; conf/data/<name>.yaml
and conf/experiment/grid/<name>.yaml are written from them by tools/condition_configs.py and
checked against them by tests/test_conditions.py.
"""

from __future__ import annotations

import operator
from collections import Counter
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from mmlang.language import ACTION_WORDS, COLOUR_WORDS, OBJECT_WORDS, SLOTS, WORD_ID, Appearance, Interaction
from mmlang.seeding import stable_hash

#: Actions a condition may use: every action word except "dropped", which the vocabulary has
#: but no scripted motion produces.
ACTIONS: tuple[str, ...] = tuple(a for a in ACTION_WORDS if a != "dropped")

TRAIN = "train"
VAL = "val"
TEST_CONSTANT_V1 = "test_constant_v1"
TEST_GENERALIZATION_V1 = "test_generalization_v1"
TEST_CONSTANT_V2 = "test_constant_v2"
TEST_GENERALIZATION_V2 = "test_generalization_v2"
TRAINING_SPLITS: tuple[str, ...] = (TRAIN, VAL)
TEST_SPLITS: tuple[str, ...] = (TEST_CONSTANT_V1, TEST_GENERALIZATION_V1, TEST_CONSTANT_V2, TEST_GENERALIZATION_V2)
SPLITS: tuple[str, ...] = TRAINING_SPLITS + TEST_SPLITS

#: Canonical order of interactions: by word ids (action, colour, object).
_by_ids = operator.attrgetter("ids")


class HeldOutLeakError(ValueError):
    """A training or validation set contains a held-out interaction: the study would be void."""


def _word_list(value: Any, what: str, allowed: Sequence[str]) -> tuple[str, ...]:
    """A non-empty, duplicate-free list of allowed words, in vocabulary order."""
    if isinstance(value, str) or not isinstance(value, Iterable):
        raise ValueError(f"{what} must be a list of words, got {value!r}")
    words = [str(w) for w in value]
    if not words:
        raise ValueError(f"{what} is empty; choose from: {', '.join(allowed)}")
    for w in words:
        if w not in allowed:
            raise ValueError(f"unknown word {w!r} in {what}; allowed: {', '.join(allowed)}")
    duplicates = sorted({w for w in words if words.count(w) > 1})
    if duplicates:
        raise ValueError(f"{what} lists {', '.join(map(repr, duplicates))} more than once")
    return tuple(sorted(words, key=WORD_ID.__getitem__))


def _require_two_appearances(pool: Sequence[Appearance], what: str) -> None:
    """A distractor must differ from the target in object or colour, so V2 needs two looks."""
    if len(set(pool)) < 2:
        raise ValueError(
            f"{what} has only {len(set(pool))} (colour, object) combination(s) {sorted(set(pool))}; "
            "two visible objects need a distractor that differs from the target in object or colour"
        )


@dataclass(frozen=True)
class Condition:
    """A study condition, validated on construction; lists are kept in vocabulary order.

    Built by Hydra (``_target_: mmlang.data.conditions.Condition``) or from ``to_dict()``;
    any sequences and mappings (including OmegaConf containers) are accepted and normalised
    to tuples, so equal conditions compare equal however their config listed them.
    """

    name: str
    actions: tuple[str, ...]
    visible_objects: int
    colours: dict[str, tuple[str, ...]] = field(hash=False)
    held_out: tuple[Interaction, ...] = ()
    constant: tuple[Interaction, ...] = ()

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise ValueError(f"condition name must be a non-empty string, got {self.name!r}")
        where = f"condition {self.name!r}"
        if type(self.visible_objects) is not int or self.visible_objects not in (1, 2):
            raise ValueError(f"{where}: visible_objects must be 1 or 2, got {self.visible_objects!r}")
        object.__setattr__(self, "actions", _word_list(self.actions, f"{where} actions", ACTIONS))
        object.__setattr__(self, "colours", self._checked_colours(where))
        for kind in ("held_out", "constant"):
            object.__setattr__(self, kind, self._checked_interactions(kind, where))
        both = sorted(set(self.held_out) & set(self.constant), key=_by_ids)
        if both:
            raise ValueError(
                f"{where}: constant interactions must be trained on, but these are also held out: "
                + ", ".join(i.sentence for i in both)
            )
        trained = self.training_combinations()
        if not trained:
            raise ValueError(f"{where}: no training combinations left; every allowed interaction is held out")
        self._check_leave_out(where, trained)
        if self.visible_objects == 2:
            _require_two_appearances(self.appearances(), f"{where} (visible_objects=2): the colour table")

    def _checked_colours(self, where: str) -> dict[str, tuple[str, ...]]:
        if not isinstance(self.colours, Mapping) or not self.colours:
            raise ValueError(f"{where}: colours must be a non-empty mapping object -> list of colours")
        objects = _word_list(self.colours.keys(), f"{where} colour-table objects", OBJECT_WORDS)
        return {o: _word_list(self.colours[o], f"{where} colours of {o!r}", COLOUR_WORDS) for o in objects}

    def _checked_interactions(self, kind: str, where: str) -> tuple[Interaction, ...]:
        """Interactions of ``kind``, each one this condition can actually show."""
        label = kind.replace("_", "-")
        items = getattr(self, kind)
        if isinstance(items, str) or not isinstance(items, Iterable):
            raise ValueError(f"{where}: {kind} must be a list of (action, colour, object) triples, got {items!r}")
        checked: list[Interaction] = []
        for item in items:
            try:
                i = Interaction.of(item)
            except ValueError as e:
                raise ValueError(f"{where}: {label} interaction {item!r}: {e}") from None
            if i.action not in self.actions:
                problem = f"action {i.action!r} is not among the condition's actions ({', '.join(self.actions)})"
            elif i.obj not in self.colours:
                problem = f"object {i.obj!r} is not in the colour table (objects: {', '.join(self.colours)})"
            elif i.colour not in self.colours[i.obj]:
                problem = f"{i.obj!r} cannot be {i.colour!r} (allowed colours: {', '.join(self.colours[i.obj])})"
            elif i in checked:
                problem = "listed more than once"
            else:
                checked.append(i)
                continue
            raise ValueError(f"{where}: {label} interaction {i.sentence!r}: {problem}")
        return tuple(sorted(checked, key=_by_ids))

    def _check_leave_out(self, where: str, trained: list[Interaction]) -> None:
        """The rules that make the held-out and constant sets a test of composition (besides
        each being allowed and the two disjoint): every word of a held-out interaction is still
        trained, so a failure is one of combining, not of a word never seen; and the constant
        set shows the held-out objects in the same colours, each as often, so the two test sets
        differ only in whether their combinations were trained. ``trained``: the condition's
        training combinations."""
        untrained = dict.fromkeys(f"the {kind} {word!r}" for i in self.held_out
                                  for slot, (kind, word) in enumerate(zip(SLOTS, i))
                                  if all(t[slot] != word for t in trained))
        if untrained:
            raise ValueError(
                f"{where}: no training combination is left with {', '.join(untrained)} once "
                f"{', '.join(h.sentence for h in self.held_out)} are held out (rule: every word of a held-out "
                "interaction still occurs in training); hold out fewer interactions with it")
        if self.held_out and self.constant:
            held, constant = (Counter(i.appearance for i in items) for items in (self.held_out, self.constant))
            if held != constant:
                shown = {kind: ", ".join(f"{c} {o}" + (f" x{n}" if n > 1 else "") for (c, o), n in sorted(counts.items()))
                         for kind, counts in (("held out", held), ("constant", constant))}
                raise ValueError(
                    f"{where}: the constant interactions must show the held-out objects in their colours, each as "
                    f"often (rule: the test sets are balanced, twins but for being trained): held out "
                    f"{shown['held out']}; constant {shown['constant']}")

    def appearances(self) -> list[Appearance]:
        """Every (colour, object) the colour table allows: the V2 training distractor pool."""
        return [(c, o) for o in self.colours for c in self.colours[o]]

    def test_appearances(self) -> list[Appearance]:
        """The test objects in their test colours: the V2 test-set distractor pool."""
        tested = {i.appearance for i in self.held_out + self.constant}
        return [a for a in self.appearances() if a in tested]

    def training_combinations(self) -> list[Interaction]:
        """All allowed (action, colour, object) triples except the held-out ones, in id order."""
        held_out = set(self.held_out)
        combos = (Interaction(a, c, o) for a in self.actions for c, o in self.appearances())
        return sorted((i for i in combos if i not in held_out), key=_by_ids)

    def to_dict(self) -> dict[str, Any]:
        """Plain, canonically ordered JSON-ready form; ``Condition(**d)`` rebuilds it."""
        return {
            "actions": list(self.actions),
            "colours": {o: list(self.colours[o]) for o in sorted(self.colours)},
            "constant": [list(i) for i in self.constant],
            "held_out": [list(i) for i in self.held_out],
            "name": self.name,
            "visible_objects": self.visible_objects,
        }


@dataclass(frozen=True)
class EpisodeSpec:
    """What one episode shows; ``distractor`` is the second object's (colour, object) in V2."""

    index: int
    split: str
    interaction: Interaction
    distractor: Appearance | None
    episode_seed: int


def _shuffled(interactions: Iterable[Interaction], *salt: Any) -> list[Interaction]:
    """A permutation fixed by ``salt``: sorted by a stable hash, so no RNG implementation matters."""
    return sorted(interactions, key=lambda i: (stable_hash(*salt, i.sentence), i.ids))


def test_draw_name(split: str, seed: int) -> str:
    """The name a further draw of the test set ``split`` (drawn with ``seed``) is served and
    reported under: ``test_generalization_v1_draw1``."""
    return f"{split}_draw{seed}"


def episode_seed(seed: int, split: str, index: int) -> int:
    """Seed of one episode's randomness, a function of (seed, split, index) only."""
    return stable_hash("episode", seed, split, index)


def _split_interactions(condition: Condition, split: str) -> list[Interaction]:
    if split in TRAINING_SPLITS:
        return condition.training_combinations()
    constant = split.startswith("test_constant")
    interactions = list(condition.constant if constant else condition.held_out)
    if not interactions:
        kind = "constant" if constant else "held-out"
        raise ValueError(f"condition {condition.name!r} has no {kind} interactions, so split {split!r} is empty")
    return interactions


def _distractor_pool(condition: Condition, split: str) -> list[Appearance] | None:
    """Where the split's distractors come from; None when only the target is visible."""
    if split in TRAINING_SPLITS:
        return condition.appearances() if condition.visible_objects == 2 else None
    if split.endswith("_v1"):
        return None
    pool = condition.test_appearances()
    _require_two_appearances(pool, f"condition {condition.name!r}: the test objects of split {split!r}")
    return pool


def plan_split(condition: Condition, split: str, n_episodes: int, seed: int) -> list[EpisodeSpec]:
    """The episodes of one split: balanced over its interactions, shuffled and seeded by ``seed``.

    Episodes come in rounds, each a seeded permutation of all the split's interactions, so any
    count is balanced to within one (the seed picks which interactions get the extra episode)
    and the plan for n episodes is the first n of any longer plan. Train/val use the condition's
    training combinations and its own visibility; test splits use its constant or held-out
    interactions and the visibility in their name, independent of the condition's.
    """
    if split not in SPLITS:
        raise ValueError(f"unknown split {split!r}; valid splits: {', '.join(SPLITS)}")
    seed, n_episodes = operator.index(seed), operator.index(n_episodes)
    if n_episodes < 0:
        raise ValueError(f"n_episodes must be >= 0, got {n_episodes}")
    interactions = _split_interactions(condition, split)
    pool = _distractor_pool(condition, split)
    order: list[Interaction] = []
    for round_ in range(-(-n_episodes // len(interactions))):
        order += _shuffled(interactions, "round", seed, split, round_)
    specs = []
    for index, interaction in enumerate(order[:n_episodes]):
        distractor = None
        if pool is not None:
            candidates = [a for a in pool if a != interaction.appearance]
            distractor = candidates[stable_hash("distractor", seed, split, index) % len(candidates)]
        specs.append(EpisodeSpec(index, split, interaction, distractor, episode_seed(seed, split, index)))
    if split in TRAINING_SPLITS:
        assert_no_held_out(condition, specs)
    return specs


def assert_no_held_out(condition: Condition, items: Iterable[EpisodeSpec | Iterable[Any]]) -> None:
    """Raise `HeldOutLeakError` if any item is one of the condition's held-out interactions.

    ``items`` may mix `EpisodeSpec`s, `Interaction`s, and (action, colour, object) triples of
    words or of word ids, so the loader can check data read back from disk as well as plans.
    """
    held_out = set(condition.held_out)
    counts = Counter(
        i for i in (item.interaction if isinstance(item, EpisodeSpec) else Interaction.of(item) for item in items)
        if i in held_out
    )
    if counts:
        leaks = ", ".join(f"{i.sentence} (x{n})" for i, n in sorted(counts.items(), key=lambda kv: _by_ids(kv[0])))
        raise HeldOutLeakError(f"held-out interactions of condition {condition.name!r} found: {leaks}")


def split_counts(specs: Iterable[EpisodeSpec]) -> dict[str, int]:
    """Episodes per interaction sentence, in id order: for metadata and dataset cards."""
    counts = Counter(s.interaction for s in specs)
    return {i.sentence: counts[i] for i in sorted(counts, key=_by_ids)}


# --------------------------------------------------------------------------- the study's names

#: The study's knobs, each ``code in condition names -> label in tables``, in the study's (and
#: its table's) order. A condition is named ``<visibility>_<colours>_<objects>_<actions>``,
#: e.g. ``v2_c6_o9_notx_a4``, and labelled ``V2 C6 O9-notX A4``.
VISIBILITIES: dict[str, str] = {"v1": "V1", "v2": "V2"}  # visible objects: the acted-on one, plus a distractor
COLOUR_TABLES: dict[str, str] = {"c1": "C1", "c6": "C6"}  # colours per object
OBJECT_SETS: dict[str, str] = {"o4": "O4-X", "o9_notx": "O9-notX", "o9_x": "O9-X"}  # objects; X: test colours exclusive
ACTION_SETS: dict[str, str] = {"a2": "A2", "a4": "A4"}
#: Prefix of a grid experiment without joint input: ``nojoints_v1_c1_o4_a2``.
NO_JOINTS_PREFIX = "nojoints_"
#: The visibilities whose conditions the study also runs without joints (its ablation).
NO_JOINTS_VISIBILITIES: tuple[str, ...] = ("v1",)


@dataclass(frozen=True)
class ConditionName:
    """One condition's knob codes; ``ConditionName.parse(name)`` reads a name back."""

    visibility: str
    colours: str
    objects: str
    actions: str

    def __post_init__(self) -> None:
        for knob, codes in (("visibility", VISIBILITIES), ("colours", COLOUR_TABLES),
                            ("objects", OBJECT_SETS), ("actions", ACTION_SETS)):
            if getattr(self, knob) not in codes:
                raise ValueError(f"unknown {knob} code {getattr(self, knob)!r}; codes: {', '.join(codes)}")

    @classmethod
    def parse(cls, name: str) -> ConditionName:
        """The codes of a condition name (``nojoints_`` excluded); ValueError if it is not one."""
        parts = str(name).split("_")
        if len(parts) >= 4:
            try:
                return cls(parts[0], parts[1], "_".join(parts[2:-1]), parts[-1])
            except ValueError:
                pass
        raise ValueError(f"{name!r} is not a condition name <visibility>_<colours>_<objects>_<actions> "
                         f"({'|'.join(VISIBILITIES)}, {'|'.join(COLOUR_TABLES)}, {'|'.join(OBJECT_SETS)}, "
                         f"{'|'.join(ACTION_SETS)}), e.g. v1_c1_o9_notx_a4")

    @property
    def name(self) -> str:
        return f"{self.visibility}_{self.colours}_{self.objects}_{self.actions}"

    @property
    def label(self) -> str:
        """The study's codes: ``V1 C1 O9-X A4``; ``V1 C6 O4 A4`` (under C6 the four objects
        share their colours, so O4 is not exclusive)."""
        return f"{VISIBILITIES[self.visibility]} {COLOUR_TABLES[self.colours]} {self.objects_label} {ACTION_SETS[self.actions]}"

    @property
    def objects_label(self) -> str:
        label = OBJECT_SETS[self.objects]
        return label.removesuffix("-X") if self.colours == "c6" and self.objects == "o4" else label

    @property
    def colour_table(self) -> str:
        """The colour table's config (``conf/data/colours/<colour_table>.yaml``)."""
        return f"{self.colours}_{self.objects}"

    @property
    def visible_objects(self) -> int:
        return int(self.visibility.removeprefix("v"))

    @property
    def in_study(self) -> bool:
        """C6-O9-X is not part of the study: with six colours per object none is exclusive."""
        return not (self.colours == "c6" and self.objects == "o9_x")


#: The study's 20 conditions (``conf/data/<name>.yaml``), in table order: visibility, colour
#: table, object set, actions.
STUDY_CONDITIONS: tuple[str, ...] = tuple(
    c.name for v in VISIBILITIES for t in COLOUR_TABLES for o in OBJECT_SETS for a in ACTION_SETS
    if (c := ConditionName(v, t, o, a)).in_study)
#: The conditions the study also runs without joints (``nojoints_<name>``), in table order.
NO_JOINTS_CONDITIONS: tuple[str, ...] = tuple(
    c for c in STUDY_CONDITIONS if ConditionName.parse(c).visibility in NO_JOINTS_VISIBILITIES)
#: The grid's 30 experiments (``conf/experiment/grid/<name>.yaml``), in sweep order: every
#: condition with joints, then the no-joints twins.
GRID_EXPERIMENTS: tuple[str, ...] = STUDY_CONDITIONS + tuple(NO_JOINTS_PREFIX + c for c in NO_JOINTS_CONDITIONS)
#: The architecture comparison's conditions (where the study's LSTM fails), in sweep order:
#: conf/comparison/small.yaml runs them in this order, its table shows them in study order.
COMPARISON_CONDITIONS: tuple[str, ...] = ("v1_c1_o4_a4", "v2_c6_o4_a4", "v1_c1_o9_notx_a4", "v1_c6_o4_a4",
                                          "v1_c1_o9_x_a4", "v2_c1_o9_notx_a4")
#: The comparison's tuning conditions (conf/comparison/tuning.yaml): of its six, the two whose
#: validation accuracy is far from the ceiling for every architecture (on the four V1 ones most
#: reach 92-100 %, so validation cannot tell trials apart there).
TUNING_CONDITIONS: tuple[str, ...] = ("v2_c6_o4_a4", "v2_c1_o9_notx_a4")
#: The conditions of the tuning on dev leave-outs (conf/comparison/dev_tuning.yaml), chosen by
#: generalization: the two failures the comparison is about, composing (V1-C1-O4-A4) and binding
#: the acted-on object under a distractor (V2-C6-O4-A4).
DEV_TUNING_CONDITIONS: tuple[str, ...] = ("v1_c1_o4_a4", "v2_c6_o4_a4")
#: The large scale's experiments (conf/grid/large.yaml: the study's episode counts): the
#: findings that differ from the study at the small scale (more objects at C6, notX against X at
#: C1-O9, the joints) and V2's overfitting, in sweep order (the default condition first).
_LARGE_V1: tuple[str, ...] = ("v1_c6_o4_a4", "v1_c6_o9_notx_a4", "v1_c1_o9_notx_a4", "v1_c1_o9_x_a4")
LARGE_EXPERIMENTS: tuple[str, ...] = (*_LARGE_V1, *(NO_JOINTS_PREFIX + c for c in _LARGE_V1), "v2_c6_o4_a4")
#: The learning curve's conditions (conf/grid/learning_curve.yaml): trained on the first n
#: episodes of the large scale's training split.
LEARNING_CURVE_CONDITIONS: tuple[str, ...] = ("v1_c6_o4_a4", "v2_c6_o4_a4", "v1_c1_o9_notx_a4")
#: What ``${mmlang.sweep:<name>}`` lists (conf/grid/, conf/comparison/).
SWEEPS: dict[str, tuple[str, ...]] = {"grid": GRID_EXPERIMENTS, "comparison": COMPARISON_CONDITIONS,
                                      "tuning": TUNING_CONDITIONS, "dev_tuning": DEV_TUNING_CONDITIONS,
                                      "large": LARGE_EXPERIMENTS,
                                      "learning_curve": LEARNING_CURVE_CONDITIONS}


def condition_label(name: str) -> str:
    """The study's label of a condition name: ``V1 C1 O9-X A4``, ``V1 C6 O4 A4``."""
    return ConditionName.parse(name).label


def in_study_order(names: Iterable[str]) -> tuple[str, ...]:
    """``names`` (study conditions) in the study's table order."""
    names = tuple(names)
    unknown = [n for n in names if n not in STUDY_CONDITIONS]
    if unknown:
        raise ValueError(f"not study conditions: {', '.join(unknown)}")
    return tuple(sorted(names, key=STUDY_CONDITIONS.index))


def sweep_experiments(sweep: str) -> str:
    """A sweep's ``experiment`` list as Hydra's sweeper reads it: ``grid/<name>,grid/<name>,...``.
    The ``${mmlang.sweep:<sweep>}`` resolver (registered by ``import mmlang``)."""
    if sweep not in SWEEPS:
        raise ValueError(f"unknown sweep {sweep!r}; sweeps: {', '.join(SWEEPS)}")
    return ",".join(f"grid/{name}" for name in SWEEPS[sweep])

"""Leave-outs: which interactions a study holds out of training, as a variable of the study.

A leave-out names its held-out interactions (never in a training or validation split: the
generalization test sets) and their constant twins (the same objects in the same colours, with
an action that is trained: the constant test sets). The study made one choice; mmlang ships two
families (conf/leave_out/, ``leave_out=<name>``), and `Condition` checks the rules that make any
leave-out a test of composition before a single episode is made:

- grid-wide: valid for all 20 conditions, so the whole grid can be rerun on it. Only pushes
  (A2) of the four test objects in their C1 colours qualify, one per object; with two pushed
  left and two pushed right there are six patterns (``GRID_LEAVE_OUTS``), the study's among them.
  Their test sets are shared by every condition, as the study's are.
- drawn (``leave_out=drawn leave_out.seed=<k>``): one held-out interaction per test object,
  drawn for the condition by a seed from every action it has and every colour its colour table
  gives the object (pick-ups and put-downs under A4, other colours under C6); the constant twin
  of each is the same object and colour with another of the condition's actions.

The protocol that keeps model choice off the reported numbers: *dev* leave-outs are read for
every choice that should reward generalization (architecture, learning rate, epoch, ...), *test*
leave-outs only for the report (``role``). ``dev_generalization`` is the one accessor choices
read generalization through; it refuses a test leave-out's run.
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping, Sequence
from typing import Any

from mmlang.data.conditions import TEST_GENERALIZATION_V1, TEST_GENERALIZATION_V2, Condition
from mmlang.seeding import stable_hash

#: The four test objects in their C1 colours (every condition's colour table allows these).
TEST_APPEARANCES: tuple[tuple[str, str], ...] = (("yellow", "banana"), ("white", "football"),
                                                  ("brown", "bottle"), ("red", "ring"))
LEFT, RIGHT = "pushed left", "pushed right"
#: The study's own leave-out, the default (``leave_out=study``).
STUDY = "study"
#: The drawn family's config (``leave_out=drawn``); a drawn leave-out is named ``drawn_<seed>``.
DRAWN = "drawn"
#: Drawn leave-outs with a seed below this are dev leave-outs, the others test ones.
FIRST_TEST_DRAW = 100


def _pushes(left: Sequence[str]) -> dict[str, list[list[str]]]:
    """The grid-wide leave-out holding out pushes left of the objects ``left`` and pushes right of
    the others; their opposite pushes are the constant set."""
    held_out = [[LEFT if o in left else RIGHT, c, o] for c, o in TEST_APPEARANCES]
    constant = [[RIGHT if a == LEFT else LEFT, c, o] for a, c, o in held_out]
    return {"held_out": held_out, "constant": constant}


def _grid_name(left: Sequence[str]) -> str:
    return STUDY if tuple(left) == ("banana", "football") else "left_" + "_".join(left)


#: The six grid-wide leave-outs, by name: ``study`` (the study's: banana and football pushed
#: left), then ``left_<a>_<b>``, the two objects whose push left is held out.
GRID_LEAVE_OUTS: dict[str, dict[str, list[list[str]]]] = {
    _grid_name(left): _pushes(left) for left in itertools.combinations([o for _, o in TEST_APPEARANCES], 2)}
#: The grid-wide dev leave-outs: a mirrored pair (one's pushes left are the other's pushes right),
#: neither the study's nor its mirror image; the other four are test leave-outs.
DEV_GRID_LEAVE_OUTS: tuple[str, ...] = ("left_banana_ring", "left_football_bottle")
DEV, TEST = "dev", "test"


def role(name: str) -> str:
    """``dev`` or ``test``: whether a leave-out may be read for model choice, or only reported."""
    if name in GRID_LEAVE_OUTS:
        return DEV if name in DEV_GRID_LEAVE_OUTS else TEST
    prefix, _, seed = name.rpartition("_")
    if prefix == DRAWN and seed.isdigit():
        return DEV if int(seed) < FIRST_TEST_DRAW else TEST
    raise ValueError(f"unknown leave-out {name!r}: the grid-wide ones are {', '.join(GRID_LEAVE_OUTS)}, "
                     f"drawn ones are {DRAWN}_<seed> (dev below seed {FIRST_TEST_DRAW}, test from it)")


def drawn(actions: Sequence[str], colours: Mapping[str, Sequence[str]], seed: int) -> dict[str, list[list[str]]]:
    """The drawn leave-out ``seed`` of a condition with these actions and colour table.

    Each test object gets one held-out interaction (an action and one of its colours, drawn) and
    a constant twin (the same look with another action, drawn). A draw that breaks a leave-out
    rule (say, every pick-up held out, so "picked up" is no longer trained) is replaced by the
    next draw of the same seed, so a seed always names one valid leave-out.
    """
    base = Condition("drawn", list(actions), 1, dict(colours))  # its own errors first; lists in vocabulary order
    actions, colours = list(base.actions), base.colours  # so that a seed names one leave-out however they are listed
    if len(actions) < 2:
        raise ValueError(f"a drawn leave-out needs two actions (a held-out one and its constant twin), got {actions}")
    missing = [o for _, o in TEST_APPEARANCES if o not in colours]
    if missing:
        raise ValueError(f"a drawn leave-out holds out one interaction of each test object, but the colour "
                         f"table lacks {', '.join(missing)}")
    for attempt in range(1000):
        held_out, constant = [], []
        for _, obj in TEST_APPEARANCES:
            pick = stable_hash("leave_out", seed, attempt, obj)
            colour = list(colours[obj])[pick % len(colours[obj])]
            action = actions[(pick >> 8) % len(actions)]
            others = [a for a in actions if a != action]
            held_out.append([action, colour, obj])
            constant.append([others[(pick >> 16) % len(others)], colour, obj])
        try:
            Condition("drawn", actions, 1, dict(colours), held_out, constant)
        except ValueError:
            continue
        return {"held_out": held_out, "constant": constant}
    raise ValueError(f"no valid leave-out in 1000 draws of seed {seed} for actions {actions}")


def drawn_for_config(kind: str, seed: int, *, _root_: Any) -> list[list[str]]:
    """``${mmlang.leave_out:held_out,<seed>}`` in conf/leave_out/drawn.yaml: the drawn
    leave-out's ``kind`` (held_out or constant) for the run's condition (``data.condition``)."""
    if kind not in ("held_out", "constant"):
        raise ValueError(f"${{mmlang.leave_out:{kind},...}}: the first argument is held_out or constant")
    condition = _root_.data.condition
    return drawn(list(condition.actions), {o: list(c) for o, c in condition.colours.items()}, int(seed))[kind]


def leave_out_of(run: Mapping[str, Any]) -> str:
    """The leave-out a run (results.json) was made with; the study's for runs recorded before
    leave-outs were configurable (their held-out set is the study's: checked)."""
    config = run["config"]
    if "leave_out" in config:
        return config["leave_out"]["name"]
    recorded = [list(i) for i in config["data"]["condition"]["held_out"]]
    if recorded != GRID_LEAVE_OUTS[STUDY]["held_out"]:
        raise ValueError(f"a run without a recorded leave-out holds out {recorded}, not the study's interactions")
    return STUDY


class ProtocolError(ValueError):
    """A choice tried to read a test leave-out's generalization."""


def dev_generalization(run: Mapping[str, Any], mode: str = "free_running", metric: str = "sentence_acc") -> float:
    """A run's generalization accuracy (on its condition's visibility), for model choice: only a
    dev leave-out's. A test leave-out's run raises `ProtocolError`, so no choice can read it."""
    name = leave_out_of(run)
    if role(name) != DEV:
        raise ProtocolError(f"model choice read the generalization of a run on the test leave-out {name!r}; "
                            f"choices read dev leave-outs only ({', '.join(DEV_GRID_LEAVE_OUTS)}, "
                            f"{DRAWN}_<seed below {FIRST_TEST_DRAW}>)")
    condition = run["config"]["data"]["condition"]
    split = TEST_GENERALIZATION_V1 if int(condition["visible_objects"]) == 1 else TEST_GENERALIZATION_V2
    return float(run["metrics"][split][mode][metric])

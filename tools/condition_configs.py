"""Write the study's per-condition config files from its naming scheme (mmlang.data.conditions):

    python tools/condition_configs.py           # writes what differs, removes files of no condition
    python tools/condition_configs.py --check   # only says what differs (exit status 1 if anything)

conf/data/<condition>.yaml (the 20 study conditions: colour table, actions, visible objects),
conf/experiment/grid/<experiment>.yaml (the grid's 30 experiments: each condition with joints,
and the no-joints twins) and conf/leave_out/<name>.yaml (the six grid-wide leave-outs and the
drawn family, mmlang.data.leave_outs) are files because Hydra reads config groups from disk;
their names and contents follow from ``STUDY_CONDITIONS``, ``GRID_EXPERIMENTS`` and
``GRID_LEAVE_OUTS``, so add or rename one there and rerun this. tests/test_conditions.py fails
while a file differs.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from mmlang.data.conditions import (
    ACTION_SETS,
    COLOUR_TABLES,
    GRID_EXPERIMENTS,
    NO_JOINTS_PREFIX,
    OBJECT_SETS,
    STUDY_CONDITIONS,
    VISIBILITIES,
    ConditionName,
)
from mmlang.data.leave_outs import DRAWN, FIRST_TEST_DRAW, GRID_LEAVE_OUTS, STUDY, role

CONF = Path(__file__).resolve().parents[1] / "conf"
DATA_DIR = CONF / "data"
GRID_DIR = CONF / "experiment" / "grid"
LEAVE_OUT_DIR = CONF / "leave_out"
#: What each visibility shows, in the data file's heading.
VISIBLE = {"v1": "only the acted-on object is visible.", "v2": "the acted-on object plus one distractor."}


def data_config(name: str) -> str:
    """conf/data/<name>.yaml: the study's common settings, the condition's colour table and actions."""
    c = ConditionName.parse(name)
    objects = "O4" if c.objects == "o4" else OBJECT_SETS[c.objects]  # the colour table's name: C1-O4, C1-O9-X
    heading = f"{VISIBILITIES[c.visibility]} {COLOUR_TABLES[c.colours]}-{objects} {ACTION_SETS[c.actions]}"
    return (f"# {heading}: {VISIBLE[c.visibility]}\n"
            "defaults:\n"
            "  - common@_here_: study\n"
            f"  - colours@condition: {c.colour_table}\n"
            f"  - actions@condition: {c.actions}\n"
            "  - _self_\n"
            "\n"
            "condition:\n"
            f"  name: {c.name}\n"
            f"  visible_objects: {c.visible_objects}\n")


def grid_experiment(experiment: str) -> str:
    """conf/experiment/grid/<experiment>.yaml: the default experiment on the condition, without
    the joint vector for ``nojoints_<condition>``."""
    condition = experiment.removeprefix(NO_JOINTS_PREFIX)
    label = ConditionName.parse(condition).label
    joints = condition == experiment
    heading = (f"# Study grid: {label} with joints; all else is the default experiment's.\n" if joints else
               f"# Study grid: {label} without joints (no joint vector); all else is the default\n# experiment's.\n")
    return ("# @package _global_\n"
            + heading
            + "defaults:\n"
            f"  - override /data: {condition}\n"
            "\n"
            f"experiment_name: {experiment}\n"
            + ("" if joints else "model:\n  encoders:\n    joints: null\n"))


def _interactions(key: str, interactions: list[list[str]]) -> str:
    return f"{key}:\n" + "".join(f"  - [{', '.join(i)}]\n" for i in interactions)


def grid_leave_out(name: str) -> str:
    """conf/leave_out/<name>.yaml: a grid-wide leave-out's held-out and constant interactions."""
    sets = GRID_LEAVE_OUTS[name]
    pushed_left = ", ".join(f"{c} {o}" for a, c, o in sets["held_out"] if a == "pushed left")
    what = "The study's leave-out" if name == STUDY else "A grid-wide leave-out"
    return (f"# {what}, a {role(name)} leave-out (mmlang.data.leave_outs). Held out: the pushes left of\n"
            f"# {pushed_left} and the pushes right of the other two test objects; their opposite\n"
            "# pushes are the constant set. Valid for all 20 conditions, which share its test sets.\n"
            f"name: {name}\n" + _interactions("held_out", sets["held_out"]) + _interactions("constant", sets["constant"]))


def drawn_leave_out() -> str:
    """conf/leave_out/drawn.yaml: the per-condition family, drawn by ``leave_out.seed``."""
    return ("# A leave-out drawn for the run's condition by a seed (mmlang.data.leave_outs.drawn): one held-out\n"
            "# interaction per test object (any of the condition's actions, any colour its table gives the\n"
            "# object), each with a constant twin (the same look, another action). Seeds below\n"
            f"# {FIRST_TEST_DRAW} are dev leave-outs (read for model choice), the others test ones (reported only):\n"
            f"#   python train.py experiment=grid/v1_c1_o4_a4 leave_out={DRAWN} leave_out.seed={FIRST_TEST_DRAW + 1}\n"
            f"seed: {FIRST_TEST_DRAW}\n"
            f"name: {DRAWN}_${{.seed}}\n"
            "held_out: ${mmlang.leave_out:held_out,${.seed}}\n"
            "constant: ${mmlang.leave_out:constant,${.seed}}\n")


def expected_files() -> dict[Path, str]:
    """Every per-condition config file and its content, as the naming scheme defines them."""
    files = {DATA_DIR / f"{name}.yaml": data_config(name) for name in STUDY_CONDITIONS}
    files |= {GRID_DIR / f"{name}.yaml": grid_experiment(name) for name in GRID_EXPERIMENTS}
    files |= {LEAVE_OUT_DIR / f"{name}.yaml": grid_leave_out(name) for name in GRID_LEAVE_OUTS}
    files[LEAVE_OUT_DIR / f"{DRAWN}.yaml"] = drawn_leave_out()
    return files


def differences() -> tuple[list[Path], list[Path], list[Path]]:
    """(missing, differing, extra) config files: extra ones are yaml files in conf/data/,
    conf/experiment/grid/ or conf/leave_out/ that name no condition, experiment or leave-out."""
    expected = expected_files()
    missing = [p for p in expected if not p.is_file()]
    differing = [p for p, text in expected.items() if p.is_file() and p.read_text() != text]
    extra = sorted(p for d in (DATA_DIR, GRID_DIR, LEAVE_OUT_DIR) for p in d.glob("*.yaml") if p not in expected)
    return missing, differing, extra


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--check", action="store_true", help="write nothing; exit 1 if any file differs")
    args = parser.parse_args()
    missing, differing, extra = differences()
    for kind, paths in (("missing", missing), ("differs", differing), ("extra", extra)):
        for path in paths:
            print(f"{kind}: {path.relative_to(CONF.parent)}")
    if args.check:
        sys.exit(1 if missing or differing or extra else 0)
    expected = expected_files()
    for path in missing + differing:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(expected[path])
    for path in extra:
        path.unlink()
    print(f"{len(missing) + len(differing)} written, {len(extra)} removed, {len(expected)} config files in all")


if __name__ == "__main__":
    main()

"""The numbers the documents quote, written from committed results rather than typed.

A Markdown file holds a generated block as

    <!-- generated: <name> -->
    ...
    <!-- end generated -->

and ``BLOCKS[<name>]`` writes what goes between the two lines, from the committed results.json
files through the same reports as the tables. ``tools/rebuild_tables.py`` rewrites every block
of ``DOCUMENTS`` (``--check`` lists the stale ones; tests/test_committed_tables.py fails on
any), so a quoted number cannot drift from the runs it summarizes.
"""

from __future__ import annotations

import re
from collections import Counter
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

from mmlang.files import PROJECT_ROOT
from mmlang.provenance import Commits, machine_label
from mmlang.records import differing_keys, load_runs, result_files
from mmlang.reporting.findings import AGREES, CONTRADICTS, FINDINGS, UNDECIDED, judge
from mmlang.reporting.leave_outs import READINGS, UNTESTED, build_leave_out_study
from mmlang.reporting.repeats import Spread
from mmlang.reporting.study_table import MODE, StudyTable, build_table

RESULTS = PROJECT_ROOT / "experiments" / "results"
#: The documents that hold generated blocks (relative to the project root).
DOCUMENTS = ("README.md",)
BLOCK = re.compile(r"(<!-- generated: (?P<name>[a-z_]+) -->\n)(?P<body>.*?)(<!-- end generated -->)", re.S)

#: The default experiment's committed runs: its three seeds on the comparison's machine, the
#: same seeds rerun on a machine with another CPU (experiments/reruns/), and the main job from
#: fresh clones (experiments/main_job/); all the same config.
DEFAULT_JOB_RUNS = ("experiments/main_job",
                    "experiments/architectures/tuning/small/spatial_attention/lr_0.003/v1_c6_o4_a4",
                    "experiments/reruns/small/spatial_attention_lr_0.003")
#: What the default job's block shows: (set, label).
DEFAULT_JOB_SETS = (("val_final", "val"), ("test_constant_v1", "constant V1"),
                    ("test_generalization_v1", "generalization V1"), ("test_generalization_v2", "generalization V2"))


def _percent_range(values: Iterable[float]) -> str:
    values = sorted(values)
    return f"{100 * values[0]:.1f}" if values[0] == values[-1] else f"{100 * values[0]:.1f}–{100 * values[-1]:.1f}"


def _kernels(run: dict[str, Any]) -> str:
    """How a run's CPU kernels were chosen: the pin mmlang set, or the CPU's own (runs recorded
    before the pin have no record of it and ran on the CPU's own)."""
    kernels = ((run.get("provenance") or {}).get("machine") or {}).get("kernels")
    if not kernels:
        return "CPU's own (before the pin)"
    return "CPU's own (opted out)" if kernels.get("native_requested") else "pinned to AVX2"


def default_job() -> str:
    """The default experiment's free-running sentence accuracy over its committed runs, by
    machine and kernels, and the range over all: what a user of the main job should expect."""
    files = result_files([PROJECT_ROOT / p for p in DEFAULT_JOB_RUNS])
    runs = load_runs(files)
    for file, run in zip(files, runs):
        differ = differing_keys(runs[0], run)
        if differ:
            raise ValueError(f"{file} is not a run of the default experiment as {files[0]}: it differs in {differ[:5]}")
    groups: dict[tuple[str, str], list[dict[str, Any]]] = {}
    for run in runs:
        machine = (run.get("provenance") or {}).get("machine") or {}
        groups.setdefault((machine_label(machine) if machine else "machine not recorded", _kernels(run)), []).append(run)
    header = "| runs | seeds | machine | CPU kernels | " + " | ".join(label for _, label in DEFAULT_JOB_SETS) + " |"
    lines = [header, "|---|---|---|---|" + "---|" * len(DEFAULT_JOB_SETS)]

    def row(name: str, group: list[dict[str, Any]], machine: str, kernels: str) -> str:
        seeds = ", ".join(str(s) for s in sorted({int(r["config"]["seed"]) for r in group}))
        cells = []
        for set_name, _ in DEFAULT_JOB_SETS:
            spread = Spread.of([r["metrics"][set_name][MODE]["sentence_acc"] for r in group])
            cells.append(f"{spread.percent()} ({_percent_range(spread.values)})" if spread.n > 1 else spread.percent())
        return f"| {name} | {seeds} | {machine} | {kernels} | " + " | ".join(cells) + " |"

    for (machine, kernels), group in sorted(groups.items(), key=lambda kv: -len(kv[1])):
        lines.append(row(str(len(group)), group, machine, kernels))
    lines.append(row(f"all {len(runs)}", runs, f"{len(groups)} groups", "–"))
    sizes = {s: runs[0]["metrics"][s][MODE]["n_sentences"] for s, _ in DEFAULT_JOB_SETS}
    lines += ["", "Free-running sentence accuracy (%), mean ± std over the runs (min–max); episodes per set: "
              + ", ".join(f"{label} {sizes[s]}" for s, label in DEFAULT_JOB_SETS) + ". "
              + f"Runs: {', '.join(f'`{p}/`' for p in DEFAULT_JOB_RUNS)}; {_provenance(Commits.of(runs))}."]
    return "\n".join(lines) + "\n"


def _provenance(commits: Commits) -> str:
    """Where runs came from, in a few words: ``39 runs at 18 commits on AMD EPYC, ... (39), 2026-12-17``."""
    recorded = sum(commits.runs.values())
    parts = [f"{recorded + commits.not_recorded} runs"]
    if recorded:
        parts[0] += f" at {len(commits.runs)} commit{'s' if len(commits.runs) > 1 else ''} on " + "; ".join(
            f"{m} ({n})" for m, n in sorted(commits.machines.items(), key=lambda kv: -kv[1]))
        parts.append(" to ".join(dict.fromkeys((commits.days[0], commits.days[-1]))) if commits.days else "day not recorded")
    if commits.not_recorded:
        parts.append(f"{commits.not_recorded} without provenance")
    return ", ".join(parts)


def _counts(pairs: list, finding_title: str) -> str:
    counts = Counter(p.verdict for p in pairs if p.finding.title == finding_title)
    total = sum(counts.values())
    return f"{counts[AGREES]} / {counts[CONTRADICTS]} / {counts[UNDECIDED]} of {total}" if total else "not run"


def _level(table: StudyTable, condition: str) -> str:
    """Finding 1's level: a C1-O4 cell's generalization, with train and val beside."""
    spreads = [table.spread(condition, True, s) for s in ("test_generalization_v1", "train_final", "val_final")]
    if spreads[0] is None:
        return "not run"
    return (f"{spreads[0].percent()} % (n={spreads[0].n}; train {spreads[1].percent()}, val {spreads[2].percent()})")


def findings() -> str:
    """One line per finding of the study: its verdicts on the small grid, at the study's episode
    counts and across other held-out sets, each from the committed runs."""
    small, large = build_table([RESULTS / "small"]), build_table([RESULTS / "large"])
    small_pairs, large_pairs = judge(small), judge(large)
    leave_outs = build_leave_out_study([RESULTS / "small"], [RESULTS / "small_leave_outs"])
    condition = "v1_c1_o4_a4"
    across = {lo: v for (lo, c, joints, _), v in leave_outs.values.items() if c == condition and joints}
    level_across = (f"{_percent_range(across.values())} % on {len(across)} leave-outs (seed 0)" if across else "not run")
    lines = ["| the study's finding | small grid (480 training episodes, 3 seeds) | the study's episode counts "
             "(`grid=large`) | other held-out sets (`grid=leave_outs`) |", "|---|---|---|---|",
             f"| 1. C1-O4 generalizes near 0 % (V1 C1 O4 A4) | {_level(small, condition)} | {_level(large, condition)} | "
             f"{level_across} |"]
    for finding in FINDINGS:
        readings = Counter(p.reading for p in leave_outs.pairs if p.title == finding.title)
        tested = {r: n for r, n in readings.items() if r != UNTESTED}
        across_text = (", ".join(f"{r} {tested[r]}" for r in READINGS if r in tested) + f" of {sum(readings.values())}"
                       if tested else f"not run ({sum(readings.values())} pairs)")
        lines.append(f"| {finding.title} | {_counts(small_pairs, finding.title)} | {_counts(large_pairs, finding.title)} | "
                     f"{across_text} |")
    lines += ["", f"Cells: pairs of conditions that differ in that knob alone, counted {AGREES} / {CONTRADICTS} / "
              f"{UNDECIDED} by Welch's test over seeds on generalization (p < 0.05; every pair in `findings.md` "
              f"beside each table); across held-out sets, by each pair's paired test over the leave-outs "
              f"(`experiments/tables/small_leave_outs/leave_outs.md`). Runs: small, {_provenance(small.commits)}; "
              f"large, {_provenance(large.commits)}; leave-outs, {_provenance(leave_outs.commits)}."]
    return "\n".join(lines) + "\n"


BLOCKS: dict[str, Callable[[], str]] = {"default_job": default_job, "findings": findings}


def filled(text: str, where: str = "document") -> str:
    """``text`` with every generated block rewritten; refuses a block no function writes."""
    def body(match: re.Match) -> str:
        name = match["name"]
        if name not in BLOCKS:
            raise ValueError(f"{where}: generated block {name!r} has no writer; blocks: {', '.join(BLOCKS)}")
        return match[1] + BLOCKS[name]() + match[4]
    return BLOCK.sub(body, text)


def stale_documents(root: Path = PROJECT_ROOT) -> list[str]:
    """The documents whose generated blocks differ from what the committed results give now."""
    return [name for name in DOCUMENTS if filled((root / name).read_text(), name) != (root / name).read_text()]


def write_documents(root: Path = PROJECT_ROOT) -> list[Path]:
    """Rewrite every generated block of ``DOCUMENTS``; returns the files that changed."""
    changed = []
    for name in DOCUMENTS:
        path = root / name
        text = path.read_text()
        new = filled(text, name)
        if new != text:
            path.write_text(new)
            changed.append(path)
    return changed

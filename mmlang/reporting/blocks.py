"""What the documents' generated blocks hold: each writer makes one block's Markdown from the
committed runs (results.json, analysis.json) through the same reports as the tables; a
document names it as ``<!-- generated: <name> [<argument>] -->`` (``mmlang.reporting.documents``,
which also has ``include`` and ``benchmark``)."""

from __future__ import annotations

import json
from collections import Counter
from collections.abc import Callable, Iterable
from typing import Any

from mmlang.data.conditions import ConditionName, condition_label
from mmlang.files import PROJECT_ROOT, minutes, read_json
from mmlang.provenance import Commits, machine_label
from mmlang.records import differing_keys, load_runs, result_files
from mmlang.reporting.findings import AGREES, CONTRADICTS, FINDINGS, UNDECIDED, judge
from mmlang.reporting.leave_outs import READINGS, UNTESTED, build_leave_out_study
from mmlang.reporting.repeats import Spread, p_text, welch
from mmlang.reporting.study_table import GENERALIZATION, MODE, StudyTable, build_table, cell_label, study_order, visibility

RESULTS = PROJECT_ROOT / "experiments" / "results"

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


def _feature_format(run: dict[str, Any]) -> str:
    """How the run's frozen features were computed (``FEATURE_FORMAT``): runs recorded before
    results.json named their features used format 1, several episodes per extractor call."""
    fingerprints = list((run.get("features") or {}).values())
    formats = {json.loads(f).get("format", 1) if f.startswith("{") else None for f in fingerprints} or {1}
    return ", ".join({1: "episodes batched (format 1)", 2: "one call per episode, one thread (format 2)"}.get(f, f"format {f}")
                     for f in sorted(formats, key=str))


def default_job() -> str:
    """The default experiment's free-running sentence accuracy over its committed runs, by
    machine and kernels, and the range over all: what a user of the main job should expect."""
    files = result_files([PROJECT_ROOT / p for p in DEFAULT_JOB_RUNS])
    runs = load_runs(files)
    for file, run in zip(files, runs):
        differ = differing_keys(runs[0], run)
        if differ:
            raise ValueError(f"{file} is not a run of the default experiment as {files[0]}: it differs in {differ[:5]}")
    groups: dict[tuple[str, str, str], list[dict[str, Any]]] = {}
    for run in runs:
        machine = (run.get("provenance") or {}).get("machine") or {}
        key = (machine_label(machine) if machine else "machine not recorded", _kernels(run), _feature_format(run))
        groups.setdefault(key, []).append(run)
    header = ("| runs | seeds | machine | CPU kernels | frozen features | "
              + " | ".join(label for _, label in DEFAULT_JOB_SETS) + " |")
    lines = [header, "|---|---|---|---|---|" + "---|" * len(DEFAULT_JOB_SETS)]

    def row(name: str, group: list[dict[str, Any]], machine: str, kernels: str, features: str) -> str:
        seeds = ", ".join(str(s) for s in sorted({int(r["config"]["seed"]) for r in group}))
        cells = []
        for set_name, _ in DEFAULT_JOB_SETS:
            spread = Spread.of([r["metrics"][set_name][MODE]["sentence_acc"] for r in group])
            cells.append(f"{spread.percent()} ({_percent_range(spread.values)})" if spread.n > 1 else spread.percent())
        return f"| {name} | {seeds} | {machine} | {kernels} | {features} | " + " | ".join(cells) + " |"

    for (machine, kernels, features), group in sorted(groups.items(), key=lambda kv: -len(kv[1])):
        lines.append(row(str(len(group)), group, machine, kernels, features))
    lines.append(row(f"all {len(runs)}", runs, f"{len(groups)} groups", "–", "–"))
    sizes = {s: runs[0]["metrics"][s][MODE]["n_sentences"] for s, _ in DEFAULT_JOB_SETS}
    lines += ["", "Free-running sentence accuracy (%), mean ± std over the runs (min–max); episodes per set: "
              + ", ".join(f"{label} {sizes[s]}" for s, label in DEFAULT_JOB_SETS) + ". "
              + f"Runs: {', '.join(f'`{p}/`' for p in DEFAULT_JOB_RUNS)}; {_provenance(Commits.of(runs))}."]
    return "\n".join(lines) + "\n"


#: The phases of a run's wall time in results.json ``seconds``.
PHASES = ("data", "features", "training", "evaluation")


def main_job_timings() -> str:
    """The main job's runs from fresh clones (experiments/main_job/): its wall time per phase,
    how much of the machine it had (its CPU time over cores x wall, where recorded) and what it
    gave, one row a run."""
    folder = PROJECT_ROOT / DEFAULT_JOB_RUNS[0]
    lines = ["| run | machine | " + " | ".join(PHASES) + " | CPU share | " + " | ".join(l for _, l in DEFAULT_JOB_SETS[:3])
             + " |", "|---|---|" + "---|" * (len(PHASES) + 1 + 3)]
    for file in result_files([folder]):
        run = load_runs([file])[0]
        cpu = run.get("cpu")
        share = f"{100 * cpu['seconds'] / (cpu['cores'] * cpu['wall_seconds']):.0f} %" if cpu else "not recorded"
        machine = machine_label(run["provenance"]["machine"])
        lines.append(f"| `{file.parent.name}` | {machine} | " + " | ".join(minutes(run["seconds"].get(p)) for p in PHASES)
                     + f" | {share} | " + " | ".join(f"{100 * run['metrics'][s][MODE]['sentence_acc']:.1f}"
                                                     for s, _ in DEFAULT_JOB_SETS[:3]) + " |")
    lines += ["", "Wall time per phase (results.json `seconds`; set-up and start-up not included), the share of the "
                  "machine's cores the run's processes used over its wall time (below the whole machine: other work "
                  "shared it), free-running sentence accuracy (%). Runs: "
                  f"`{DEFAULT_JOB_RUNS[0]}/<day>_<commit>/results.json`."]
    return "\n".join(lines) + "\n"


#: Below this, a run's data or features phase only found what an earlier run made.
MADE_SECONDS = 1.0


def _range(values: list[float], unit: Callable[[float], str]) -> str:
    return "–" if not values else unit(min(values)) if min(values) == max(values) else f"{unit(min(values))} – {unit(max(values))}"


def run_costs(folder: str) -> str:
    """What the runs of each experiment under ``folder`` cost, from their results.json: data and
    features where a run made them (the first run of a condition; later runs reuse them),
    training and evaluation over the runs, and the peak memory: resident (mapped dataset pages
    included; what older records call ``peak_memory_gib``) and owned where recorded."""
    lines = ["| experiment | runs | data | features | training | evaluation | peak resident | peak owned |",
             "|---|---|---|---|---|---|---|---|"]
    runs_of: dict[str, list[dict[str, Any]]] = {}
    for file in result_files([PROJECT_ROOT / folder]):
        runs_of.setdefault(file.parent.parent.name, []).append(load_runs([file])[0])
    everything = []
    for experiment, runs in sorted(runs_of.items()):
        everything += runs
        phase = {p: [r["seconds"][p] for r in runs if (r["seconds"].get(p) or 0) > MADE_SECONDS] for p in PHASES}
        resident = [r.get("peak_resident_gib", r.get("peak_memory_gib")) for r in runs]
        owned = [r["peak_memory_gib"] for r in runs if "peak_resident_gib" in r and r.get("peak_memory_gib") is not None]
        gib = lambda v: f"{v:.1f} GiB"  # noqa: E731
        lines.append(f"| {experiment} | {len(runs)} | " + " | ".join(_range(phase[p], minutes) for p in PHASES)
                     + f" | {_range([v for v in resident if v is not None], gib)} | {_range(owned, gib) if owned else 'not recorded'} |")
    lines += ["", "Wall time per phase over the runs (min – max; data and features only where a run made them: the "
                  f"others reused them, or they were made by `tools/generate.py` beforehand). Runs: `{folder}/`; "
                  f"{_provenance(Commits.of(everything))}."]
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


#: The reruns on another CPU (experiments/reruns/) and the runs they repeat: (network, reruns, originals).
RERUNS = (("default (spatial attention, lr 3e-3)", "experiments/reruns/small/spatial_attention_lr_0.003/v1_c6_o4_a4",
           "experiments/architectures/tuning/small/spatial_attention/lr_0.003/v1_c6_o4_a4"),
          ("the study's LSTM", "experiments/reruns/small/lstm/v1_c6_o4_a4", "experiments/results/small/v1_c6_o4_a4"))
RERUN_SETS = (("val_final", "val"), ("test_constant_v1", "constant V1"), ("test_generalization_v1", "generalization V1"),
              ("test_generalization_v2", "generalization V2"))


def reruns() -> str:
    """The default condition's runs repeated on a machine with another CPU: each network per
    machine, the machine's effect (Welch, reruns against originals, per set) and both networks
    pooled over the machines."""
    lines = ["| network | machine | runs | " + " | ".join(label for _, label in RERUN_SETS) + " |",
             "|---|---|---|" + "---|" * len(RERUN_SETS)]
    tests, pooled, everything = [], {}, []
    for network, rerun_dir, original_dir in RERUNS:
        groups = [_runs_of(d) for d in (original_dir, rerun_dir)]
        for runs in groups[1:]:
            differ = differing_keys(groups[0][0], runs[0])
            if differ:
                raise ValueError(f"{rerun_dir} does not repeat {original_dir}: their configs differ in {differ[:5]}")
        for runs in groups:
            everything += runs
            machine = (runs[0].get("provenance") or {}).get("machine") or {}
            cells = []
            for set_name, _ in RERUN_SETS:
                spread = _spread(runs, set_name)
                per_seed = ", ".join(f"{100 * v:.1f}" for v in spread.values)
                cells.append(f"{spread.percent()} ({per_seed})")
            lines.append(f"| {network} | {machine_label(machine) if machine else 'not recorded'} | {len(runs)} | "
                         + " | ".join(cells) + " |")
        for set_name, label in RERUN_SETS:
            test = welch(_spread(groups[1], set_name), _spread(groups[0], set_name))
            tests.append((test[1], f"{network}, {label}"))
        pooled[network] = groups[0] + groups[1]
    smallest = min(tests)
    (first, a), (second, b) = pooled.items()
    pooled_tests = []
    for set_name, label in RERUN_SETS:
        x, y = _spread(a, set_name), _spread(b, set_name)
        diff, pvalue = welch(x, y)
        pooled_tests.append(f"{label} {x.percent()} against {y.percent()} ({p_text(pvalue)})")
    lines += ["", "Free-running sentence accuracy (%), mean ± std over seeds 0, 1, 2 (each seed's value in "
              "brackets); 60 validation episodes, 250 per test set. The machine's effect, reruns against the runs "
              f"they repeat (Welch, per network and set, {len(tests)} tests): smallest p = {smallest[0]:.3f} "
              f"({smallest[1]}). Pooled over both machines ({len(a)} runs each), {first} against {second}: "
              + "; ".join(pooled_tests) + f". Runs: {_provenance(Commits.of(everything))}."]
    return "\n".join(lines) + "\n"


#: The analysed runs whose learned slot gates the architecture README shows.
GATED_ANALYSES = ("experiments/analysis/small/slots", "experiments/analysis/small/slots_mdl")


def slot_gates() -> str:
    """The learned gates (evaluation values) of each analysed slot-gated run: which modality each
    word slot reads, from the committed analysis.json files (``internals.gates``)."""
    from mmlang.language import SLOTS

    lines = []
    for folder in GATED_ANALYSES:
        for file in sorted((PROJECT_ROOT / folder).rglob("analysis.json")):
            analysis = read_json(file, "rerun tools/analyze.py on that run", required=("internals", "run"))
            run = load_runs([PROJECT_ROOT / analysis["run"]])[0]
            model = run["config"]["model"]
            gated = [n for n in model["encoders"] if model["encoders"][n] is not None and n not in model["always_read"]]
            if not lines:
                lines = ["| run | " + " | ".join(f"{slot}/{m}" for slot in SLOTS for m in gated) + " |",
                         "|---|" + "---|" * (len(SLOTS) * len(gated))]
            gates = analysis["internals"]["gates"]
            label = f"`{file.parent.relative_to(PROJECT_ROOT / 'experiments' / 'analysis')}`" + (
                " (retrained)" if analysis.get("retrained") else "")
            lines.append(f"| {label} | " + " | ".join(f"{g:.3f}" for row in gates for g in row) + " |")
    lines += ["", "Gate values at evaluation (1: the slot reads that modality, 0: closed), from each analysed run's "
                  "`analysis.json` (`internals.gates`); retrained: the analysis retrained the run from its recorded "
                  "config and seed (its checkpoint was not kept; the file holds its metrics beside the recorded run's)."]
    return "\n".join(lines) + "\n"


#: The grid's runs and the three more seeds of some of its conditions (experiments/README.md).
MORE_SEEDS = ("experiments/results/small", "experiments/results/small_more_seeds")


def seed_halves() -> str:
    """Generalization of each condition run on six seeds: seeds 0-2, seeds 3-5 and all six,
    from the grid's and the more-seeds study's committed runs."""
    more_dir = PROJECT_ROOT / MORE_SEEDS[1]
    first_dirs = [PROJECT_ROOT / MORE_SEEDS[0] / d.name for d in sorted(more_dir.iterdir()) if d.is_dir()]
    first, more, six = build_table(first_dirs), build_table([more_dir]), build_table([*first_dirs, more_dir])
    lines = ["| condition | seeds 0-2 | seeds 3-5 | six seeds |", "|---|---|---|---|"]
    for key in sorted(more.cells, key=study_order):
        spreads = [t.spread(*key, GENERALIZATION.format(v=visibility(key[0]))) for t in (first, more, six)]
        lines.append(f"| {cell_label(*key)} | " + " | ".join(f"{s.percent()}" for s in spreads) + " |")
    lines += ["", f"Free-running sentence accuracy (%) on the generalization set, mean ± std over the seeds. Runs: "
                  f"{_provenance(six.commits)}."]
    return "\n".join(lines) + "\n"


def _runs_of(folder: str, seeds: Iterable[int] | None = None) -> list[dict[str, Any]]:
    """The committed runs under ``folder`` (the given seeds only, if any), in seed order."""
    runs = sorted(load_runs(result_files([PROJECT_ROOT / folder])), key=lambda r: r["config"]["seed"])
    return runs if seeds is None else [r for r in runs if r["config"]["seed"] in set(seeds)]


def _spread(runs: list[dict[str, Any]], set_name: str, metric: str = "sentence_acc") -> Spread:
    return Spread.of([r["metrics"][set_name][MODE][metric] for r in runs])


def _versus(a: Spread, b: Spread) -> str:
    """``a`` against ``b`` with their difference and Welch's p, as the tables print them."""
    diff, p = welch(a, b)
    return f"{a.percent()} against {b.percent()} ({100 * diff:+.1f}, {p_text(p)})"


#: The 480-episode point of the learning curve and the small grid's runs of the same episodes.
CURVE_480 = "experiments/results/large_learning_curve/v1_c6_o4_a4/train_480"
SMALL_480 = (("the small grid", ("experiments/results/small/v1_c6_o4_a4",)),
             ("the small grid rerun on another CPU", ("experiments/reruns/small/lstm/v1_c6_o4_a4",)),
             ("both, pooled", ("experiments/results/small/v1_c6_o4_a4", "experiments/reruns/small/lstm/v1_c6_o4_a4")))


def schedule_at_480() -> str:
    """V1-C6-O4-A4's first 480 training episodes under the study's schedule (the learning
    curve) against the small grid's runs of the same episodes: what the schedule alone moves."""
    curve = _spread(_runs_of(CURVE_480), "test_generalization_v1")
    lines = ["| runs of the same 480 episodes | runs | generalization V1 | large schedule against them |",
             "|---|---|---|---|", f"| the study's schedule (learning curve) | {curve.n} | {curve.percent()} | |"]
    for label, folders in SMALL_480:
        small = _spread([r for f in folders for r in _runs_of(f)], "test_generalization_v1")
        diff, p = welch(curve, small)
        lines.append(f"| {label} | {small.n} | {small.percent()} | {100 * diff:+.1f} ({p_text(p)}) |")
    lines += ["", "Free-running sentence accuracy (%), mean ± std over seeds; Welch's two-sided test; the "
                  "learning curve's test sets have 1000 episodes, the small grid's 250."]
    return "\n".join(lines) + "\n"


#: The large scale's C1-O9 pair that differs in colour overlap, with and without joints.
LARGE = "experiments/results/large"
X_NOTX = (("with joints", "v1_c1_o9_x_a4", "v1_c1_o9_notx_a4"),
          ("without joints", "nojoints_v1_c1_o9_x_a4", "nojoints_v1_c1_o9_notx_a4"))


def interactions_x_notx() -> str:
    """Each held-out interaction's accuracy at the study's data size under X against notX: the
    seeds 0-2 that suggested where the difference sits, the seeds 3-5 that test it, all six."""
    interactions = sorted(k.removeprefix("interaction_acc/") for k in _runs_of(f"{LARGE}/v1_c1_o9_x_a4")[0]["metrics"]
                          ["test_generalization_v1"][MODE] if k.startswith("interaction_acc/"))
    lines = ["| interaction | joints | seeds 0-2: notX - X | seeds 3-5: notX - X | six seeds: notX against X |",
             "|---|---|---|---|---|"]
    for interaction in interactions:
        metric = f"interaction_acc/{interaction}"
        for joints, x, notx in X_NOTX:
            cells = []
            for seeds in ((0, 1, 2), (3, 4, 5), None):
                a, b = (_spread(_runs_of(f"{LARGE}/{c}", seeds), "test_generalization_v1", metric) for c in (notx, x))
                diff, p = welch(a, b)
                cells.append(_versus(a, b) if seeds is None else f"{100 * diff:+.1f} ({p_text(p)})")
            lines.append(f"| {interaction.replace('_', ' ')} | {joints} | " + " | ".join(cells) + " |")
    lines += ["", "Accuracy (%) of the free-running sentence on each held-out interaction of the V1 generalization "
                  f"set (1000 episodes), mean ± std over seeds (`{LARGE}/`); differences in points with Welch's "
                  "two-sided test."]
    return "\n".join(lines) + "\n"


#: The large scale's C1-O9-notX runs under the default read-out and the whole frame's global average.
READ_OUTS = (("grid of the table region (default), seeds 0-2", LARGE), ("whole frame, global average",
                                                                        "experiments/results/large_pooled"))
READ_OUT_SETS = (("train_final", "train"), ("val_final", "val"), ("test_generalization_v1", "generalization"))
SLOTS = ("action", "colour", "object")


def read_outs_large() -> str:
    """The default read-out against the whole frame's global average at the study's data size,
    on the same seeds 0-2, with and without joints: sentences and the slot that fails."""
    lines = ["| read-out | joints | " + " | ".join(label for _, label in READ_OUT_SETS)
             + " | generalization " + " / ".join(SLOTS) + " |", "|---|---|" + "---|" * (len(READ_OUT_SETS) + 1)]
    tests = []
    for joints, prefix in (("with", ""), ("without", "nojoints_")):
        groups = [_runs_of(f"{folder}/{prefix}v1_c1_o9_notx_a4", (0, 1, 2)) for _, folder in READ_OUTS]
        for (label, _), runs in zip(READ_OUTS, groups):
            slots = " / ".join(f"{100 * _spread(runs, 'test_generalization_v1', f'slot_acc/{s}').mean:.1f}" for s in SLOTS)
            lines.append(f"| {label} | {joints} | " + " | ".join(_spread(runs, s).percent() for s, _ in READ_OUT_SETS)
                         + f" | {slots} |")
        whole, grid = groups[1], groups[0]
        found = [f"sentence {_versus(_spread(whole, 'test_generalization_v1'), _spread(grid, 'test_generalization_v1'))}"]
        found += [f"{slot} slot {_versus(*(_spread(g, 'test_generalization_v1', f'slot_acc/{slot}') for g in (whole, grid)))}"
                  for slot in ("action", "object")]
        tests.append(f"{joints} joints: " + "; ".join(found))
    lines += ["", "Free-running accuracy (%), mean ± std over seeds 0-2 (slots: means); the whole frame against "
                  "the default on generalization (Welch, two-sided): " + ". ".join(tests) + "."]
    return "\n".join(lines) + "\n"


#: The analyses at the study's data size of the two C1-O9 conditions that differ in colour overlap.
LARGE_ANALYSES = "experiments/analysis/large/lstm"
#: The phases between which the held-out action's probe accuracy falls (``analysis.json``, ``probes``).
FALL_PHASES = ("before_action", "before_object")


def probe_falls() -> str:
    """How far a linear probe's reading of the held-out action falls between the frame before
    the action word and the frame before the object word, per analysed network at the study's
    data size, with Welch's test X against notX over the first two seeds and over all."""
    falls: dict[str, dict[int, float]] = {}
    lines = ["| condition | seed | " + " | ".join(f"probe, {p.replace('_', ' ')}" for p in FALL_PHASES) + " | fall |",
             "|---|---|---|---|---|"]
    for file in sorted((PROJECT_ROOT / LARGE_ANALYSES).glob("*/seed_*/analysis.json")):
        analysis = read_json(file, "rerun tools/analyze.py on that run", required=("probes",))
        condition, seed = file.parts[-3], int(file.parts[-2].removeprefix("seed_"))
        phases = analysis["probes"]["core"]["phases"]
        before, after = (100 * phases[p]["action"]["accuracy"]["test_generalization_v1"] for p in FALL_PHASES)
        falls.setdefault(condition, {})[seed] = before - after
        lines.append(f"| {condition_label(condition)} | {seed} | {before:.1f} | {after:.1f} | {before - after:.1f} |")
    x, notx = falls["v1_c1_o9_x_a4"], falls["v1_c1_o9_notx_a4"]
    tests = []
    for name, seeds in (("seeds 0-1", (0, 1)), (f"all {len(x) + len(notx)}", sorted(set(x) & set(notx)))):
        _, p = welch(Spread.of([x[s] for s in seeds]), Spread.of([notx[s] for s in seeds]))
        tests.append(f"{p_text(p)} over {name}")
    lines += ["", "Accuracy (%) of the probe of the LSTM's state on the held-out action, generalization set "
                  f"(`{LARGE_ANALYSES}/*/seed_*/analysis.json`, `probes`); Welch's test on the fall, X against "
                  f"notX: {', '.join(tests)}."]
    return "\n".join(lines) + "\n"


#: The analyses whose retraining the analysis README describes.
ANALYSES = "experiments/analysis/small"


def retrained_shifts() -> str:
    """How far a retrained network's metrics moved from the recorded run's, per architecture:
    the largest shift on its own generalization set and on validation, with the run."""

    shifts: dict[str, list[tuple[float, str, float, float, str]]] = {}
    for file in sorted((PROJECT_ROOT / ANALYSES).rglob("analysis.json")):
        analysis = read_json(file, "rerun tools/analyze.py on that run", required=("sets", "condition"))
        if not analysis.get("retrained"):
            continue
        condition = analysis["condition"].removeprefix("nojoints_")
        generalization = f"test_generalization_{ConditionName.parse(condition).visibility}"
        arch = file.relative_to(PROJECT_ROOT / ANALYSES).parts[0]
        label = condition_label(condition) + (", no joints" if analysis["condition"].startswith("nojoints_") else "")
        for set_name, kind in ((generalization, "generalization"), ("val_final", "val")):
            acc = analysis["retrained"][set_name]["sentence_acc"]
            shifts.setdefault(arch, []).append((abs(acc["retrained"] - acc["recorded"]), kind, acc["recorded"],
                                                acc["retrained"], label))
    lines = ["| architecture | retrained runs | largest shift, own generalization set | largest shift, val |",
             "|---|---|---|---|"]
    for arch, found in sorted(shifts.items()):
        cells = []
        for kind in ("generalization", "val"):
            shift, _, recorded, retrained, label = max(f for f in found if f[1] == kind)
            cells.append(f"{100 * shift:.1f} ({label}: {100 * recorded:.1f} recorded, {100 * retrained:.1f} retrained)")
        lines.append(f"| {arch} | {len(found) // 2} | " + " | ".join(cells) + " |")
    lines += ["", f"Free-running sentence accuracy (points); from each retrained analysis under `{ANALYSES}/` "
                  "(`analysis.json`, `retrained`: the recorded run's metrics beside the retrained network's)."]
    return "\n".join(lines) + "\n"


#: The writers by block name: ``name`` (no argument) or ``name <argument>``.
WRITERS: dict[str, Callable[..., str]] = {"default_job": default_job, "main_job_timings": main_job_timings,
                                          "run_costs": run_costs, "findings": findings, "reruns": reruns,
                                          "slot_gates": slot_gates, "seed_halves": seed_halves,
                                          "schedule_at_480": schedule_at_480, "interactions_x_notx": interactions_x_notx,
                                          "read_outs_large": read_outs_large, "probe_falls": probe_falls,
                                          "retrained_shifts": retrained_shifts}

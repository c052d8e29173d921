"""The tables of docs/performance.md, written from the benchmark records that
``tools/benchmark.py <benchmark> --record docs/benchmarks/<name>.json`` leaves (the result with
its commit, machine, day and the load beside it), so a figure cannot drift from its
measurement. A document shows one as the generated block ``benchmark <table>:<record>[,<record>]``
(``mmlang.reporting.documents``)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from mmlang.files import PROJECT_ROOT, human_bytes, minutes, read_json
from mmlang.provenance import machine_label

#: Where the records live (relative to the project root).
RECORDS_DIR = "docs/benchmarks"
RECORDS = PROJECT_ROOT / RECORDS_DIR


def measured_on(record: dict[str, Any]) -> str:
    """A recorded result's commit, day, machine and load, as the tables' caption says them."""
    origin = record["provenance"]
    dirty = " (with uncommitted changes)" if origin.get("dirty") else ""
    return (f"commit {origin['commit'][:7]}{dirty}, {origin['date']}, {machine_label(origin['machine'])}, "
            f"{record['threads']} threads, {record['load']}")


def kernels_table(record: dict[str, Any]) -> str:
    """The table of a ``kernels --record`` file."""
    same = {True: "same bytes", False: "differ"}
    rows = [f"Measured at {measured_on(record)}:", "",
            "| | ATen capability | threads | backbone frames/s | training steps/s | features as pinned | weights as pinned |",
            "|---|---|---|---|---|---|---|"]
    for name, label, threads in (("pinned", "pinned (default)", record["threads"]),
                                 ("native", "native (`MMLANG_NATIVE_KERNELS=1`)", record["threads"]),
                                 ("pinned_1_thread", "pinned, `OMP_NUM_THREADS=1`", 1)):
        kind = name.removeprefix("pinned_") if name != "pinned" else None
        same_cells = ("", "") if kind is None else (same[record[f"same_features_{kind}"]], same[record[f"same_weights_{kind}"]])
        rows.append(f"| {label} | {record[name + '_capability']} | {threads} | {record[name + '_backbone_frames_per_s']:.0f} | "
                    f"{record[name + '_train_steps_per_s']:.1f} | {same_cells[0]} | {same_cells[1]} |")
    rows.append(f"| pinned / native | | | {record['pinned_over_native_backbone_frames_per_s']:.2f} | "
                f"{record['pinned_over_native_train_steps_per_s']:.2f} | | |")
    return "\n".join(rows)


def backbone_table(pinned: dict[str, Any], native: dict[str, Any]) -> str:
    """The table of two ``backbone --record`` files: run as mmlang runs (kernels pinned) and with
    ``MMLANG_NATIVE_KERNELS=1``."""
    rows = [f"Pinned: {measured_on(pinned)}; native: {measured_on(native)}. The read-out: "
            f"{pinned['gflops_per_frame']:.3f} GFLOP a frame ({pinned['network_input']} network input); "
            f"ceiling {pinned['ceiling_frames_per_s']:.0f} frames/s (the cores' fp32 matrix-product peak, "
            f"{pinned['native_peak_gflops']:.0f} GFLOP/s, over it); the shared crop, normalising and resizing: "
            f"{pinned['preprocess_frames_per_s']:.0f} frames/s.", "",
            "| runtime | frames/s (pinned) | / eager | / ceiling | set-up s | max abs difference from eager (fp16) | "
            "values differing | native kernels change its bytes |",
            "|---|---|---|---|---|---|---|---|"]
    for name in ("eager", "torch_compile", "onnxruntime", "openvino"):
        moved = "yes" if pinned[f"{name}_features_digest"] != native[f"{name}_features_digest"] else "no"
        rows.append(f"| {name} | {pinned[name + '_frames_per_s']:.0f} | {pinned[name + '_over_eager']:.2f} | "
                    f"{pinned[name + '_of_ceiling']:.2f} | {pinned[name + '_setup_s']:.0f} | "
                    f"{pinned[name + '_max_abs_difference']:.2g} | {100 * pinned[name + '_share_of_values_differing']:.2f} % | {moved} |")
    return "\n".join(rows)


def _measured(records: tuple[dict[str, Any], ...]) -> str:
    return "Measured at " + "; ".join(dict.fromkeys(measured_on(r) for r in records)) + "."


def _one_row_each(header: list[str], row: Callable[[dict[str, Any]], str], records: tuple[dict[str, Any], ...],
                  before_measured: str = "") -> str:
    """A table with the columns ``header``, one ``row`` per record, and where they were measured."""
    rows = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header), *map(row, records)]
    return "\n".join(rows + ["", before_measured + _measured(records)])


def generation_table(*records: dict[str, Any]) -> str:
    """Recording against the renderer's ceiling, one row per ``generation --record`` file (a
    frame size each)."""
    return _one_row_each(
        ["size, episodes", "in step: recorded frames/s", "overlapped: recorded frames/s", "overlapped: interactions/s",
         "render-only frames/s", "overlapped / ceiling", "in step / ceiling"],
        lambda r: (f"| {r['size']}, {r['episodes']} | {r['in_step_frames_per_s']:.1f} | {r['overlapped_frames_per_s']:.1f} | "
                   f"{r['overlapped_interactions_per_s']:.2f} | {r['render_only_fps']:.1f} | "
                   f"{100 * r['overlapped_ratio_to_ceiling']:.0f} % | {100 * r['in_step_ratio_to_ceiling']:.0f} % |"),
        records)


def workers_table(*records: dict[str, Any]) -> str:
    """One and two worker processes on one split, one row per ``workers --record`` file."""
    return _one_row_each(
        ["size, episodes", "1 worker: episodes/s (cores busy)", "2 workers: episodes/s (cores busy)", "2 vs 1",
         "2 workers vs render-only ceiling"],
        lambda r: (f"| {r['size']}, {r['episodes']} | {r['episodes_per_s_1_worker']:.2f} ({r['cores_busy_1_worker']:.2f}) | "
                   f"{r['episodes_per_s_2_worker']:.2f} ({r['cores_busy_2_worker']:.2f}) | {r['scaling']:.2f}x | "
                   f"{r['frames_per_s_2_worker']:.0f} / {r['render_only_fps']:.0f} frames/s = "
                   f"{100 * r['ratio_2_workers_to_ceiling']:.0f} % |"),
        records)


def alongside_table(*records: dict[str, Any]) -> str:
    """A split's frozen features cached in a second pass or while it is generated, one row per
    ``alongside --record`` file."""
    return _one_row_each(
        ["size, episodes", "generation alone", "+ second pass", "= two passes", "features while generating", "speed-up",
         "while generating / generation alone", "same bytes"],
        lambda r: (f"| {r['size']}, {r['episodes']} | {r['generation_s']:.1f} s | {r['second_pass_s']:.1f} s | "
                   f"{r['generation_s'] + r['second_pass_s']:.1f} s | {r['alongside_s']:.1f} s | {r['speedup']:.2f}x | "
                   f"{r['alongside_over_generation_alone']:.2f} | {'yes' if r['same_bytes'] else 'no'} |"),
        records, "Mean of two rounds. ")


def profile_table(*records: dict[str, Any]) -> str:
    """Where a recorded frame's time goes, ms per frame, one column per ``profile --record`` file."""
    buckets = [k.removeprefix("ms/frame ") for k in records[0] if k.startswith("ms/frame ")]
    rows = ["| | " + " | ".join(f"{r['size']}, {r['episodes']} episodes" for r in records) + " |",
            "|---|" + "---|" * len(records)]
    rows += [f"| {b} | " + " | ".join(f"{r['ms/frame ' + b]:.2f}" for r in records) + " |" for b in buckets]
    rows.append("| total | " + " | ".join(f"{r['ms_per_frame']:.2f} ({r['frames_per_s']:.1f} frames/s)" for r in records) + " |")
    return "\n".join(rows + ["", _measured(records)])


def condition_table(*records: dict[str, Any]) -> str:
    """A condition's training and validation splits made with features and without pixels, one
    row per split and one for the condition, per ``condition --record`` file."""
    rows = []
    for r in records:
        for part, prefix in (("train", "train_"), ("val", "val_"), ("condition", "")):
            seconds, episodes, frames = r[prefix + "seconds"], r[prefix + "episodes"], r[prefix + "frames"]
            rows.append(f"| {r['experiment']}, {r['scale']}, {r['size']} | {part} | {episodes} | {minutes(seconds)} | "
                        f"{episodes / seconds:.2f} | {100 * frames / seconds / r['render_only_fps']:.0f} % | "
                        f"{r[prefix + 'cpu_seconds'] / seconds:.2f} | {human_bytes(r[prefix + 'disk_bytes'])} |")
    header = ["condition", "split", "episodes", "wall", "episodes/s", "recorded frames/s / render-only ceiling",
              "cores busy", "disk"]
    return "\n".join(["| " + " | ".join(header) + " |", "|" + "---|" * len(header), *rows, "", _measured(records)])


def suite_table(*records: dict[str, Any]) -> str:
    """The test tiers' wall times, one row per ``suite --record`` file."""

    def row(r: dict[str, Any]) -> str:
        return (f"| {r['tier']} | {minutes(r['seconds'])} | {r.get('passed', 0)} | {r.get('failed', 0)} | "
                f"{r.get('skipped', 0)} | {r.get('deselected', 0)} |")

    return _one_row_each(["tier", "wall", "passed", "failed", "skipped", "deselected"], row, records)


#: The tables a document can show: ``benchmark <name>:<record>[,<record>...]``.
TABLES: dict[str, Callable[..., str]] = {"kernels": kernels_table, "backbone": backbone_table,
                                         "generation": generation_table, "workers": workers_table,
                                         "alongside": alongside_table, "condition": condition_table,
                                         "profile": profile_table, "suite": suite_table}


def benchmark_table(reference: str) -> str:
    """The table ``<name>:<record>[,<record>...]`` names, from the records under ``RECORDS``."""
    name, _, records = reference.partition(":")
    if name not in TABLES or not records:
        raise ValueError(f"benchmark {reference!r}: give <table>:<record>[,<record>...]; tables: {', '.join(TABLES)}")
    files = [RECORDS / f"{record}.json" for record in records.split(",")]
    missing = [f.name for f in files if not f.is_file()]
    if missing:
        raise ValueError(f"benchmark {reference!r}: no record {', '.join(missing)} under {RECORDS}; make it with "
                         f"`python tools/benchmark.py {name} ... --record docs/benchmarks/<record>.json`")
    return TABLES[name](*(read_json(f, "run the benchmark again with --record") for f in files)) + "\n"

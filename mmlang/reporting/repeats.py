"""Repeated runs summarised: mean and standard deviation per set and language mode, as the
study reports each condition (three runs, mean and std). Runs are read from their
``results.json``; only runs of the same experiment (configs equal but for the seed and where
they write) are summarised together."""

from __future__ import annotations

import copy
import math
import statistics
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from scipy import stats

from mmlang.data.leave_outs import GRID_LEAVE_OUTS, STUDY
from mmlang.files import read_json
from mmlang.visualize import accuracy_bars

#: Config keys (dotted; a key covers everything below it) that may differ between repeats:
#: the seed, names and places, and settings that change how a run executes but not its numbers
#: (loader and generation processes; generated data are byte-identical for any worker count;
#: pixels dropped once the features that runs read are cached).
REPEAT_KEYS = ("seed", "experiment_name", "paths", "ckpt_path", "logger", "data.root", "grid",
               "data.num_workers", "data.pin_memory", "data.generation_workers", "data.verify", "data.keep_pixels",
               "callbacks.best_checkpoint.save_last", "callbacks.last_checkpoint", "arch")
#: Config keys added to ``conf/`` after runs were recorded, with the value the code then used
#: for every run: a results.json without the key is read as having that value, so moving a
#: setting from a Python default into the YAML does not orphan finished runs.
ADDED_KEYS: dict[str, Any] = {"data.max_frames": 40, "model.core.dropout": 0.0,
                             "model.encoders.vision.backbone.crop": None, "data.renderer": None,
                             "data.train_first": None, "data.test_seed": None, "data.more_test_seeds": [],
                             "data.keep_pixels": True,
                             "leave_out": {"name": STUDY, **GRID_LEAVE_OUTS[STUDY]}}
#: The rule a difference between two sets of runs is judged by: Welch's two-sided p below this.
SIGNIFICANCE = 0.05
#: Config values renamed after runs were recorded (key -> {old value: new value}): a results.json
#: with the old value is read as having the new one, which names the same code.
RENAMED_VALUES: dict[str, dict[str, str]] = {"model._target_": {"mmlang.models.FusionLSTM": "mmlang.models.FusionNetwork"}}


@dataclass(frozen=True)
class Spread:
    """One metric over ``n`` runs."""

    mean: float
    std: float  # sample standard deviation; nan for a single run
    n: int
    values: tuple[float, ...] = ()  # one per run, for tests between spreads

    @classmethod
    def of(cls, values: Sequence[float]) -> Spread:
        """Mean and sample standard deviation of one metric's values, one per run."""
        if not values:
            raise ValueError("a spread needs at least one run's value")
        std = statistics.stdev(values) if len(values) > 1 else math.nan
        return cls(statistics.fmean(values), std, len(values), tuple(values))

    def percent(self) -> str:
        if math.isnan(self.std):
            return f"{100 * self.mean:.1f}"
        return f"{100 * self.mean:.1f} ± {100 * self.std:.1f}"


def welch(a: Spread, b: Spread) -> tuple[float, float] | None:
    """``(mean of a - mean of b, two-sided p)`` of Welch's t-test over the runs' values; None
    when a side has fewer than two runs. Where the test is undefined (no variance on either
    side): p = 1 for equal means (e.g. both at 0 %), p = 0 for different ones (every run of a
    above every run of b by the same amount)."""
    if min(len(a.values), len(b.values)) < 2:
        return None
    if a.std == 0 and b.std == 0:
        return a.mean - b.mean, 1.0 if a.mean == b.mean else 0.0
    return a.mean - b.mean, float(stats.ttest_ind(a.values, b.values, equal_var=False).pvalue)


def p_text(p: float) -> str:
    """A p-value as the tables print it: ``p = 0.034``, or ``p < 0.001``."""
    return "p < 0.001" if p < 0.001 else f"p = {p:.3f}"


def load_runs(paths: list[str | Path]) -> list[dict[str, Any]]:
    """The ``results.json`` of each run directory (or the file itself)."""
    if not paths:
        raise ValueError("no runs given: pass run directories such as outputs/default/<time>/")
    runs = []
    for path in map(Path, paths):
        file = path / "results.json" if path.is_dir() else path
        if not file.is_file():
            raise FileNotFoundError(f"{file} does not exist: pass run directories that hold a results.json "
                                    "(written when a run finishes its evaluation)")
        runs.append(read_json(file, "it is not a finished run's results: delete it and rerun that run "
                              "(or leave its folder out)", required=("metrics", "config")))
    return runs


def config_differences(a: Any, b: Any, prefix: str = "") -> list[tuple[str, Any, Any]]:
    """``(dotted key, value in a, value in b)`` wherever two nested configs differ."""
    if isinstance(a, dict) and isinstance(b, dict):
        keys = sorted(set(a) | set(b))
        return [d for k in keys for d in config_differences(a.get(k), b.get(k), f"{prefix}{k}.")]
    return [] if a == b else [(prefix.rstrip("."), a, b)]


def differing_keys(reference: dict[str, Any], run: dict[str, Any], may_differ: Sequence[str] = ()) -> list[str]:
    """Dotted config keys in which ``run`` differs from ``reference`` (both results.json
    payloads), besides ``REPEAT_KEYS``, ``may_differ`` and paths inside each run's own output
    directory."""
    allowed_keys = (*REPEAT_KEYS, *may_differ)

    def own_path(value: Any, of: dict[str, Any]) -> bool:
        out = of["config"].get("paths", {}).get("output_dir")
        return isinstance(value, str) and bool(out) and value.startswith(out)

    def allowed(key: str, a: Any, b: Any) -> bool:
        if any(key == k or key.startswith(k + ".") for k in allowed_keys):
            return True
        return own_path(a, reference) and own_path(b, run)

    return [k for k, a, b in config_differences(normalized_config(reference["config"]), normalized_config(run["config"]))
            if not allowed(k, a, b)]


def normalized_config(config: dict[str, Any]) -> dict[str, Any]:
    """``config`` with every ``ADDED_KEYS`` entry it lacks (where its parent exists) and every
    ``RENAMED_VALUES`` old value replaced by its new one."""
    config = copy.deepcopy(config)
    for dotted in {*ADDED_KEYS, *RENAMED_VALUES}:
        *parents, leaf = dotted.split(".")
        node = config
        for key in parents:
            node = node.get(key) if isinstance(node, dict) else None
        if not isinstance(node, dict):
            continue
        if dotted in ADDED_KEYS:
            node.setdefault(leaf, copy.deepcopy(ADDED_KEYS[dotted]))
        renamed = RENAMED_VALUES.get(dotted, {})
        if isinstance(node.get(leaf), str) and node[leaf] in renamed:
            node[leaf] = renamed[node[leaf]]
    return config


def check_repeats(runs: list[dict[str, Any]]) -> None:
    """Refuse runs that are not repeats of one experiment, naming the config keys that differ.
    Besides ``REPEAT_KEYS``, values inside each run's own output directory may differ."""
    for i, run in enumerate(runs[1:], start=1):
        differ = differing_keys(runs[0], run)
        if differ:
            raise ValueError(f"run {i} is not a repeat of run 0: its config differs in {differ[:5]}; "
                             f"only {list(REPEAT_KEYS)} and paths inside each run's output directory "
                             "may differ between repeats")


def summarize(runs: list[dict[str, Any]], metric: str = "sentence_acc") -> dict[str, dict[str, Spread]]:
    """``{set: {mode: Spread}}`` of ``metric`` over the runs (sets and modes all runs have)."""
    check_repeats(runs)
    sets = [s for s in runs[0]["metrics"] if all(s in r["metrics"] for r in runs)]
    out: dict[str, dict[str, Spread]] = {}
    for s in sets:
        modes = [m for m in runs[0]["metrics"][s] if all(m in r["metrics"][s] for r in runs)]
        for m in modes:
            out.setdefault(s, {})[m] = Spread.of([r["metrics"][s][m][metric] for r in runs])
    return out


def markdown_table(summary: dict[str, dict[str, Spread]]) -> str:
    """One row per language mode, one column per set, cells ``mean ± std`` in percent."""
    sets = list(summary)
    modes = list(dict.fromkeys(m for s in sets for m in summary[s]))
    lines = ["| mode | " + " | ".join(sets) + " |", "|---|" + "---|" * len(sets)]
    for m in modes:
        cells = [summary[s][m].percent() if m in summary[s] else "" for s in sets]
        lines.append(f"| {m} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def plot_summary(summary: dict[str, dict[str, Spread]], path: str | Path, metric: str = "sentence_acc") -> Path:
    """Bar chart of the means with the standard deviation as error bars, one bar per set and mode."""
    cells = [(f"{s}\n{m}", v) for s, modes in summary.items() for m, v in modes.items()]
    errors = [0 if math.isnan(v.std) else v.std for _, v in cells]
    n = cells[0][1].n if cells else 0
    return accuracy_bars(path, [label for label, _ in cells], [v.mean for _, v in cells],
                         [v.percent() for _, v in cells], f"{metric} (mean ± std over {n} runs)", errors)

"""The run record: what a finished run writes (``results.json``: its metrics, its resolved
config, its provenance) and what everything downstream reads from it.

Training writes records (mmlang.callbacks.report), the grid compares a finished run's record
with its config before skipping it (mmlang.grid), reports and analyses read them
(mmlang.reporting, mmlang.analysis): this module is what they share, so none of them imports
another's. Old records stay readable: ``normalized_config`` fills keys added to ``conf/``
after they were written and renames values whose code was renamed.
"""

from __future__ import annotations

import copy
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

from mmlang.architectures import BASELINE
from mmlang.data.leave_outs import GRID_LEAVE_OUTS, STUDY
from mmlang.files import read_json

#: The record's file name, in the run's output directory (and copied by the grid).
RESULTS_FILE = "results.json"

#: Config keys (dotted; a key covers everything below it) that may differ between repeats:
#: the seed, names and places, and settings that change how a run executes but not its numbers
#: (loader and generation processes; generated data are byte-identical for any worker count;
#: pixels dropped once the features that runs read are cached).
REPEAT_KEYS = ("seed", "experiment_name", "paths", "ckpt_path", "logger", "data.root", "grid",
               "data.num_workers", "data.pin_memory", "data.generation_workers", "data.verify", "data.keep_pixels",
               "callbacks.best_checkpoint.save_last", "callbacks.last_checkpoint", "arch")
#: Config keys added to ``conf/`` after runs were recorded, with the value the code then used
#: for every run: a record without the key is read as having that value, so moving a setting
#: from a Python default into the YAML does not orphan finished runs.
ADDED_KEYS: dict[str, Any] = {"data.max_frames": 40, "model.core.dropout": 0.0,
                             "model.encoders.vision.backbone.crop": None, "data.renderer": None,
                             "data.train_first": None, "data.test_seed": None, "data.more_test_seeds": [],
                             "data.keep_pixels": True, "model.modality_dropout": None,
                             "model.encoders.vision.backbone.runtime": "eager",
                             "leave_out": {"name": STUDY, **GRID_LEAVE_OUTS[STUDY]}}
#: Config values renamed after runs were recorded (key -> {old value: new value}): a record with
#: the old value is read as having the new one, which names the same code.
RENAMED_VALUES: dict[str, dict[str, str]] = {"model._target_": {"mmlang.models.FusionLSTM": "mmlang.models.FusionNetwork"}}


def result_files(paths: Iterable[str | Path]) -> list[Path]:
    """Every record under the given folders (searched recursively), and the given files."""
    files: list[Path] = []
    for path in map(Path, paths):
        found = sorted(path.rglob(RESULTS_FILE)) if path.is_dir() else [path]
        if not found:
            raise FileNotFoundError(f"no {RESULTS_FILE} under {path}: pass folders of finished runs, "
                                    "e.g. experiments/results/small")
        files += found
    if not files:
        raise ValueError("no runs given: pass folders of finished runs, e.g. experiments/results/small")
    return files


def load_runs(paths: Sequence[str | Path]) -> list[dict[str, Any]]:
    """The record of each run directory (or the file itself)."""
    if not paths:
        raise ValueError("no runs given: pass run directories such as outputs/default/<time>/")
    runs = []
    for path in map(Path, paths):
        file = path / RESULTS_FILE if path.is_dir() else path
        if not file.is_file():
            raise FileNotFoundError(f"{file} does not exist: pass run directories that hold a {RESULTS_FILE} "
                                    "(written when a run finishes its evaluation)")
        runs.append(read_json(file, "it is not a finished run's results: delete it and rerun that run "
                              "(or leave its folder out)", required=("metrics", "config")))
    return runs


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


def config_differences(a: Any, b: Any, prefix: str = "") -> list[tuple[str, Any, Any]]:
    """``(dotted key, value in a, value in b)`` wherever two nested configs differ."""
    if isinstance(a, dict) and isinstance(b, dict):
        keys = sorted(set(a) | set(b))
        return [d for k in keys for d in config_differences(a.get(k), b.get(k), f"{prefix}{k}.")]
    return [] if a == b else [(prefix.rstrip("."), a, b)]


def differing_keys(reference: dict[str, Any], run: dict[str, Any], may_differ: Sequence[str] = ()) -> list[str]:
    """Dotted config keys in which ``run`` differs from ``reference`` (both records), besides
    ``REPEAT_KEYS``, ``may_differ`` and paths inside each run's own output directory."""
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


def check_repeats(runs: Sequence[dict[str, Any]]) -> None:
    """Refuse runs that are not repeats of one experiment, naming the config keys that differ.
    Besides ``REPEAT_KEYS``, values inside each run's own output directory may differ."""
    for i, run in enumerate(runs[1:], start=1):
        differ = differing_keys(runs[0], run)
        if differ:
            raise ValueError(f"run {i} is not a repeat of run 0: its config differs in {differ[:5]}; "
                             f"only {list(REPEAT_KEYS)} and paths inside each run's output directory "
                             "may differ between repeats")


def uses_joints(config: dict[str, Any]) -> bool:
    """Whether a run's (resolved) config gives the network the joint vector."""
    return config["model"]["encoders"].get("joints") is not None


def architecture_of(run: dict[str, Any]) -> str:
    """A run's architecture label (``arch.name``; the grid's runs, which have none, are the
    study's LSTM, the baseline)."""
    return (run["config"].get("arch") or {}).get("name", BASELINE)

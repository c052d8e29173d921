"""A finished run as the analysis's input (``analysis.run=<folder with its results.json>``,
e.g. experiments/results/small/v1_c1_o4_a4/seed_0): the checkpoint the run left, or, where it
is gone (a grid's committed results outlive its outputs/), the run retrained on the spot from
the config its results.json recorded, into ``analysis.retrained_dir``, and checked against the
metrics it recorded (training is deterministic per seed on one machine kind; the comparison
says how far the retrained network is from the analysed one's numbers)."""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from omegaconf import OmegaConf

from mmlang.files import PROJECT_ROOT, anchored
from mmlang.language import SLOTS
from mmlang.records import RESULTS_FILE, architecture_of, load_runs, normalized_config
from mmlang.reporting.study_table import MODE

log = logging.getLogger(__name__)
#: Where a finished run's analysis goes, under the project root (``<run_name>`` below it).
ANALYSIS_DIR = Path("experiments") / "analysis"


def read_run(run: str | Path) -> dict[str, Any]:
    """The results.json of a finished run (its folder, or the file; relative to the project root)."""
    return load_runs([anchored(run)])[0]


def run_name(results: dict[str, Any]) -> Path:
    """``<grid>/<architecture>/<experiment>/[<variant>/]seed_<k>``: a run's name in the retrained
    and analysis folders. ``<grid>`` is the folder its grid publishes to (``grid.results_dir``:
    ``small``, ``large``, ``large_learning_curve``...; ``adhoc`` outside a grid) and the variant
    whatever else its ``grid.run`` names (``train_480``, ``lr_0.003``), so that no two runs share
    a name."""
    config = results["config"]
    architecture, experiment, seed = architecture_of(results), config["experiment_name"], f"seed_{config['seed']}"
    grid = config.get("grid")
    if not grid:
        return Path("adhoc") / architecture / experiment / seed
    variant = [part for part in Path(grid["run"]).parts if part not in (architecture, experiment, seed)]
    return Path(Path(grid["results_dir"]).name, architecture, experiment, *variant, seed)


def analysis_dir(run: str | None, otherwise: str) -> str:
    """The analysis's output folder: the run's own, absolute, under experiments/analysis/ when
    ``analysis.run`` is given, else ``otherwise``. The ``${mmlang.analysis_dir:...}`` resolver of
    conf/analyze.yaml (absolute, so that a sweep's job also lands there: Hydra joins the sweep's
    folder and an absolute subdir to the subdir)."""
    return otherwise if run in (None, "None") else str(PROJECT_ROOT / ANALYSIS_DIR / run_name(read_run(run)))


@dataclass(frozen=True)
class RunCheckpoint:
    path: Path
    retrained: dict[str, Any] | None  # what the retraining reproduced, or None when the run's own checkpoint was used


def run_checkpoint(run: str | Path, retrained_dir: str | Path) -> RunCheckpoint:
    """The final checkpoint of the finished run ``run``: the run's own ``last.ckpt`` (the final
    model, which its test sets evaluated), else that of its retrained copy in
    ``<retrained_dir>/<run_name>``, retraining it first (resuming an interrupted retraining) when
    that copy has not finished."""
    results = read_run(run)
    config = results["config"]
    own = Path(config["paths"]["output_dir"]) / "checkpoints" / "last.ckpt"
    if own.is_file():
        return RunCheckpoint(own, None)
    into = anchored(retrained_dir) / run_name(results)
    if not (into / RESULTS_FILE).is_file():
        log.info("analysis: %s has no checkpoint (%s is gone); retraining it into %s", run, own, into)
        _retrain(config, into)
    return RunCheckpoint(into / "checkpoints" / "last.ckpt", _reproduction(results, read_run(into)))


def _retrain(config: dict[str, Any], into: Path) -> None:
    from mmlang.training import run as train_run

    old = config["paths"]["output_dir"]
    relocated = _relocate(normalized_config(config), old, str(into))
    cfg = OmegaConf.create(relocated)
    cfg.train, cfg.ckpt_path = True, None
    train_run(cfg)


def _relocate(node: Any, old: str, new: str) -> Any:
    """``node`` with every string under the run folder ``old`` moved under ``new``."""
    if isinstance(node, dict):
        return {k: _relocate(v, old, new) for k, v in node.items()}
    if isinstance(node, list):
        return [_relocate(v, old, new) for v in node]
    return new + node[len(old):] if isinstance(node, str) and node.startswith(old) else node


#: What the retraining is checked on (free-running), and what the summary reads of the analysed network.
REPRODUCED = ("sentence_acc", "frame_acc", *(f"slot_acc/{slot}" for slot in SLOTS))


def _reproduction(recorded: dict[str, Any], retrained: dict[str, Any]) -> dict[str, Any]:
    """``{set: {metric: {recorded, retrained}}}`` for the ``REPRODUCED`` metrics, free-running."""
    sets = [s for s in recorded["metrics"] if MODE in recorded["metrics"][s] and MODE in retrained["metrics"].get(s, {})]
    return {s: {m: {"recorded": recorded["metrics"][s][MODE][m], "retrained": retrained["metrics"][s][MODE][m]}
                for m in REPRODUCED} for s in sets}

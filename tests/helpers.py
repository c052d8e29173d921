"""What several test files share: the project's configs, composed the way train.py composes
them, and components built with the YAML's values (their one source) where a test changes
only a few."""

from __future__ import annotations

import json
import os
import runpy
import signal
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import lightning as L
from hydra import compose, initialize_config_dir
from hydra._internal.callbacks import Callbacks
from hydra._internal.core_plugins.basic_sweeper import BasicSweeper
from hydra.core.global_hydra import GlobalHydra
from hydra.core.override_parser.overrides_parser import OverridesParser
from hydra.core.plugins import Plugins
from hydra.types import HydraContext, RunMode
from hydra.core.hydra_config import HydraConfig
from hydra.utils import instantiate
from omegaconf import DictConfig, OmegaConf, open_dict

from mmlang.training import resolved_config

ROOT = Path(__file__).resolve().parents[1]
CONF = ROOT / "conf"
#: A researcher's own core and encoder, outside mmlang (the README's example).
PLUGINS = ROOT / "experiments" / "plugins"


def composed(*overrides: str, config_name: str | None = "train", hydra: bool = False) -> DictConfig:
    """The config ``config_name`` with ``overrides``; ``hydra=True`` keeps Hydra's own node."""
    with initialize_config_dir(str(CONF), version_base="1.3"):
        return compose(config_name, overrides=list(overrides), return_hydra_config=hydra)


def compose_run(output_dir: Path, data_dir: Path, *overrides: str, config_name: str = "train") -> DictConfig:
    """The config train.py (or eval.py) would run, writing into ``output_dir`` and caching data
    in ``data_dir``."""
    cfg = composed(*overrides, config_name=config_name, hydra=True)
    HydraConfig().set_config(cfg)
    with open_dict(cfg):
        cfg.paths.output_dir = str(output_dir)
        cfg.paths.data_dir = str(data_dir)
    return cfg


def swept_jobs(*overrides: str) -> list[list[str]]:
    """The jobs Hydra's sweeper makes of a multirun with ``overrides``, through its own path:
    the sweeper instantiated from the config (which resolves ``${mmlang.sweep:...}``), its
    params and the command line parsed and expanded; nothing is launched."""
    with initialize_config_dir(str(CONF), version_base="1.3"):
        hydra = GlobalHydra.instance().hydra
        cfg = hydra.compose_config("train", list(overrides), run_mode=RunMode.MULTIRUN, with_log_configuration=False)
        sweeper = Plugins.instance().instantiate_sweeper(
            hydra_context=HydraContext(config_loader=hydra.config_loader, callbacks=Callbacks(cfg)),
            task_function=lambda _: None, config=cfg)
        parser = OverridesParser.create(config_loader=hydra.config_loader)
        parsed = parser.parse_overrides([*sweeper._parse_config(), *cfg.hydra.overrides.task])
        return [list(job) for batch in BasicSweeper.split_arguments(parsed, None) for job in batch]


SET_OFFSETS = {"train_final": 0.3, "val_final": 0.2, "test_constant_v1": 0.1, "test_generalization_v1": 0.0,
               "test_constant_v2": -0.1, "test_generalization_v2": -0.2}
SIZES = {"train_final": 480, "val_final": 60}


def fabricate_run(root: Path, experiment: str, seed: int, accuracy: float, *overrides: str) -> Path:
    """A results.json as a grid run writes it: the real resolved config of the grid experiment,
    fabricated metrics (each set ``accuracy`` + its offset; per held-out interaction k/4; on the
    generalization sets the action slot ``accuracy``, colour 1, object ``accuracy`` / 2)."""
    out = root / experiment / f"seed_{seed}"
    cfg = compose_run(out, Path("data"), f"experiment=grid/{experiment}", "grid=small", f"seed={seed}", *overrides)
    interactions = {"interaction_acc/" + " ".join(i).replace(" ", "_"): k / 4
                    for k, i in enumerate(cfg.data.condition.held_out)}
    interactions |= {"slot_acc/action": accuracy, "slot_acc/colour": 1.0, "slot_acc/object": accuracy / 2}
    metrics = {s: {"free_running": {"sentence_acc": accuracy + offset, "n_sentences": SIZES.get(s, 40),
                                    **(interactions if "generalization" in s else {})}}
               for s, offset in SET_OFFSETS.items()}
    out.mkdir(parents=True)
    (out / "results.json").write_text(json.dumps({"metrics": metrics, "config": resolved_config(cfg)}))
    return out


def config_arguments(node: str, *overrides: str, without: Sequence[str] = ()) -> dict[str, Any]:
    """The arguments the YAML gives the component at ``node`` (dotted, in the training config
    composed with ``overrides``), instantiated where they are components themselves, minus
    ``without``: ``Component(**{**config_arguments(...), "changed": value})`` builds it as a run
    would, but for what the test changes."""
    cfg = OmegaConf.to_container(OmegaConf.select(composed(*overrides), node), resolve=True)
    arguments = {k: v for k, v in cfg.items() if k != "_target_" and k not in without}
    return instantiate(OmegaConf.create(arguments), _convert_="all")


def run_cli(script: str, *args: str) -> None:
    """``python <script> <args>`` (a path from the repository root), run in this process so the
    test session's imports are reused; the working directory the entry point moves to (the
    project root) is left again afterwards."""
    argv, cwd = sys.argv, os.getcwd()
    sys.argv = [str(ROOT / script), *args]
    try:
        runpy.run_path(str(ROOT / script), run_name="__main__")
    finally:
        sys.argv = argv
        os.chdir(cwd)


class KillAtBatch(L.Callback):
    """Kills its own process with SIGKILL (no clean-up, no handlers) when training reaches
    ``batch`` of ``epoch``: a crash in the middle of an epoch, at a reproducible point."""

    def __init__(self, epoch: int, batch: int) -> None:
        self.epoch, self.batch = epoch, batch

    def on_train_batch_start(self, trainer: L.Trainer, pl_module: L.LightningModule, batch: Any, batch_idx: int) -> None:
        if trainer.current_epoch == self.epoch and batch_idx == self.batch:
            os.kill(os.getpid(), signal.SIGKILL)

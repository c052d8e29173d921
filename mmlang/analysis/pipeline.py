"""What ``tools/analyze.py`` does: rebuild a checkpoint's model and its run's data, record the
free-running state on every analysed set, probe it phase by phase and frame by frame, score its
factorization, and write analysis.json (with its provenance) and the figures (stamped with it)
into the output folder."""

from __future__ import annotations

import json
import logging
from pathlib import Path
from typing import Any

import torch
from omegaconf import DictConfig, OmegaConf, open_dict
from tqdm import tqdm

from mmlang.analysis.figures import attention_sheet, curve_figure, pca_figure
from mmlang.analysis.probes import as_json, curve_probes, distractor_probes, factorization, factorization_summary, phase_probes
from mmlang.analysis.runs import RunCheckpoint, run_checkpoint
from mmlang.analysis.states import PHASES, Recording, record
from mmlang.callbacks import ConfigInCheckpoint
from mmlang.data.conditions import SPLITS, TEST_SPLITS, TRAIN, VAL
from mmlang.data.datamodule import StudyDataModule
from mmlang.data.storage import require_pixels
from mmlang.files import write_json_atomic
from mmlang.keys import DISTRACTOR, PIXELS
from mmlang.language import NA, Interaction
from mmlang.models import LanguageLearner
from mmlang.provenance import Commits, git_state, provenance
from mmlang.records import normalized_config
from mmlang.training import ConfigError, build_data_for, build_model, check_checkpoint_fits, checkpoint_to_load, read_checkpoint
from mmlang.visualize import stamp_figure

log = logging.getLogger(__name__)
#: Where a run records its whole config, in the order they are read.
RUN_CONFIGS = ("results.json", ".hydra/config.yaml")
DATA_SOURCES = ("run", "config")


def check_settings(cfg: DictConfig) -> list[str]:
    """The analysed sets, after refusing settings that cannot work (before any slow step)."""
    settings = cfg.analysis
    if (cfg.ckpt_path is None) == (settings.run is None):
        raise ConfigError(f"ckpt_path={cfg.ckpt_path} analysis.run={settings.run}: give exactly one, a checkpoint "
                          "(ckpt_path=<file.ckpt>) or a finished run's folder (analysis.run=<folder with results.json>)")
    sets = list(settings.sets)
    unknown = [s for s in sets if s not in SPLITS]
    if unknown or len(set(sets)) < len(sets):
        raise ConfigError(f"analysis.sets={sets}: name each set once, from {', '.join(SPLITS)}")
    if TRAIN not in sets or VAL not in sets:
        raise ConfigError(f"analysis.sets={sets} must hold {TRAIN} (the probes are fitted on it) and {VAL} "
                          "(the factorization's reference)")
    if settings.data not in DATA_SOURCES:
        raise ConfigError(f"analysis.data={settings.data!r}: choose {' or '.join(DATA_SOURCES)}")
    if settings.pca_phase not in PHASES:
        raise ConfigError(f"analysis.pca_phase={settings.pca_phase!r}: choose one of {', '.join(PHASES)}")
    if settings.offsets.before < 1 or settings.offsets.after < 1:
        raise ConfigError(f"analysis.offsets={dict(settings.offsets)}: before and after must be at least 1 frame")
    return sets


def run_config(checkpoint: Path) -> dict[str, Any]:
    """The whole config of the run that wrote ``checkpoint`` (``<run>/checkpoints/<file>.ckpt``)."""
    run_dir = checkpoint.resolve().parent.parent
    for name in RUN_CONFIGS:
        if (run_dir / name).is_file():
            text = (run_dir / name).read_text()
            return json.loads(text)["config"] if name.endswith(".json") else OmegaConf.to_container(OmegaConf.create(text))
    raise ConfigError(f"{checkpoint} lies in no run folder with {' or '.join(RUN_CONFIGS)} (looked in {run_dir}); "
                      "give analysis.data=config with the run's data overrides (e.g. experiment=<its experiment>)")


def build_for_analysis(cfg: DictConfig) -> tuple[LanguageLearner, StudyDataModule, RunCheckpoint]:
    """The checkpoint's model, weights loaded, and the DataModule of the analysed sets."""
    sets = check_settings(cfg)
    checkpoint = (RunCheckpoint(checkpoint_to_load(cfg), None) if cfg.ckpt_path
                  else run_checkpoint(cfg.analysis.run, cfg.analysis.retrained_dir))
    path = checkpoint.path
    saved = read_checkpoint(path).get(ConfigInCheckpoint.KEY)
    with open_dict(cfg):
        if saved is not None:
            cfg.model = OmegaConf.create(saved)
        if cfg.analysis.data == "run":
            cfg.data = OmegaConf.create(normalized_config(run_config(path))["data"])  # a run of any age
        cfg.data.test_sets = [s for s in sets if s in TEST_SPLITS]
        cfg.data.more_test_seeds = []  # the analysed sets only
        cfg.data.report_training_sets = False
    model = build_model(cfg)
    state = check_checkpoint_fits(path, model, OmegaConf.to_container(cfg.model, resolve=True))
    model.load_state_dict(state["state_dict"])
    datamodule = build_data_for(cfg, model)
    return model.to(cfg.analysis.device), datamodule, checkpoint


def analyze(cfg: DictConfig) -> dict[str, Any]:
    """Everything ``python tools/analyze.py`` does; returns what analysis.json holds. A finished
    run's analysis (``analysis.run``) that is already in its folder is not redone: a sweep over
    runs resumes where it stopped (delete the analysis.json to redo one)."""
    out = Path(cfg.paths.output_dir)
    if cfg.analysis.run is not None and (out / "analysis.json").is_file():
        check_settings(cfg)
        log.info("analysis: %s is done (%s), skipped", cfg.analysis.run, out / "analysis.json")
        return json.loads((out / "analysis.json").read_text())
    code = git_state()  # the commit the analysis started from
    model, datamodule, checkpoint = build_for_analysis(cfg)
    settings, sets = cfg.analysis, list(cfg.analysis.sets)
    datamodule.prepare_data()  # missing splits and features, as training would make them
    recordings: dict[str, Recording] = {}
    for name in tqdm(sets, desc="recording the free-running state", unit="set"):
        recordings[name] = record(model, datamodule.evaluation_loader(name))
    train, scored = recordings[TRAIN], {n: r for n, r in recordings.items() if n != TRAIN}
    held_out = {i.ids for i in datamodule.condition.held_out}
    offsets = range(-settings.offsets.before, settings.offsets.after)
    # The distractor's words where every scene of a set has one (V2); none when train has none.
    distractors = {n: d for n in sets if not bool(((d := datamodule.data[n][DISTRACTOR].clone()) == NA).any())}
    if TRAIN not in distractors:
        distractors = {}
    probes, scores, figures = {}, {}, []
    for state in tqdm(list(train.states), desc="probing the states", unit="state"):
        phases = phase_probes(train, scored, state, settings.steps, settings.motion_every)
        curve = curve_probes(train, scored, state, offsets, settings.steps)
        probes[state] = {"phases": as_json(phases), "frames": as_json(curve)}
        if distractors:
            with_one = {n: r for n, r in scored.items() if n in distractors}
            probes[state]["distractor"] = as_json({"before": distractor_probes(train, with_one, state, distractors,
                                                                               settings.steps)})["before"]
        by_phase = factorization(phases)
        scores[state] = {"summary": factorization_summary(by_phase), "by_phase": by_phase}
        figures.append(curve_figure(out / "figures" / f"probe_frames_{state}.png", curve, state))
        figures.append(pca_figure(out / "figures" / f"pca_{state}.png", recordings, TRAIN, state,
                                  settings.pca_phase, held_out))
    for encoder in train.attention:
        figures.append(attention_sheet(out / "figures" / f"attention_{encoder}.png",
                                       _attention_episodes(datamodule, scored, encoder, settings.attention_episodes),
                                       model.encoders[encoder].backbone.cell_boxes()))
    analysis = {
        "checkpoint": str(checkpoint.path), "run": cfg.analysis.run, "retrained": checkpoint.retrained,
        "architecture": type(model).__name__, "condition": datamodule.condition.name,
        "sets": {n: {"episodes": len(r.interaction), "frames": len(r.episode)} for n, r in recordings.items()},
        "states": {n: s.shape[1] for n, s in train.states.items()},
        "attention": list(train.attention), "internals": {n: v.tolist() for n, v in train.constants.items()},
        "phases": list(PHASES), "probes": probes, "factorization": scores,
        "figures": [str(f.relative_to(out)) for f in figures],
        "settings": OmegaConf.to_container(settings, resolve=True),
        "provenance": provenance((spec.renderer for spec in datamodule.specs.values()), code),
    }
    stamp = Commits.of([analysis]).stamp()
    for figure in figures:
        stamp_figure(figure, stamp)
    write_json_atomic(out / "analysis.json", analysis)
    log.info("analysis: %s (%d figures)", out / "analysis.json", len(figures))
    return analysis


def _attention_episodes(datamodule: StudyDataModule, recordings: dict[str, Recording], encoder: str,
                        per_set: int) -> list[tuple[str, Any, torch.Tensor, list[int]]]:
    """The first ``per_set`` episodes of each scored set: title, frames, attention, words."""
    episodes = []
    for name, r in recordings.items():
        require_pixels(datamodule.split_paths()[name], "the attention contact sheet")
        pixels = datamodule.data[name][PIXELS]
        for i in range(min(per_set, len(r.interaction))):
            rows = r.episode == i
            sentence = Interaction.of(r.interaction[i].tolist()).sentence
            episodes.append((f"{name} {i}: {sentence}", pixels[i, : int(rows.sum())].numpy(),
                             r.attention[encoder][rows], r.word[rows].tolist()))
    return episodes

"""The analysis of trained networks (mmlang/analysis/, tools/analyze.py): probes read what a
state holds and nothing else, the factorization score tells an additive code from a
combination-only one, the phases sit on the teacher's words of real episodes, and the tool
analyses tiny real runs, drawing attention only for a model that has some."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import pytest
import torch

from helpers import compose_run, run_cli
from test_architectures import ARCHITECTURES, build, fabricated_batch
from mmlang.analysis import PHASES, Recording, factorization, phase_masks
from mmlang.analysis.pipeline import analyze, build_for_analysis
from mmlang.analysis.probes import distractor_probes, probe_rows
from mmlang.analysis.runs import run_name
from mmlang.analysis.states import record
from mmlang.analysis.summary import AnalysisSummary, RunAnalysis, summarize
from mmlang.data.conditions import VAL
from mmlang.keys import INTERACTION, LENGTH, MASK, WORD
from mmlang.language import ACTION_WORDS, COLOUR_WORDS, OBJECT_WORDS, SLOT_OF_WORD, SLOTS, WORD_ID
from mmlang.training import ConfigError, build_data, run

#: Overrides that keep a tiny run and its analysis to seconds.
TINY = ["experiment=tiny", "trainer.max_epochs=1", "data.test_sets=[test_generalization_v1]",
        "data.report_training_sets=false"]
QUICK_ANALYSIS = ["analysis.steps=60", "analysis.offsets.before=2", "analysis.offsets.after=2",
                  "analysis.attention_episodes=1", "analysis.sets=[train,val,test_generalization_v1]"]


def fabricated(states: torch.Tensor, interaction: torch.Tensor, frames: int) -> Recording:
    """A recording of ``frames`` frames per episode whose state is ``states[episode]`` plus noise,
    every frame in every phase (the probes only read states, labels, episodes and phases)."""
    episodes = len(interaction)
    episode = torch.arange(episodes).repeat_interleave(frames)
    noisy = states[episode] + 0.3 * torch.randn(len(episode), states.shape[1])
    every = torch.ones(len(episode), dtype=torch.bool)
    zeros = torch.zeros(len(episode), dtype=torch.long)
    return Recording(states={"core": noisy}, attention={}, constants={}, episode=episode,
                     frame=torch.arange(frames).repeat(episodes), offset=zeros, phase=dict.fromkeys(PHASES, every),
                     word=zeros, predicted=zeros, interaction=interaction)


def words_of(kind: tuple[str, ...], index: torch.Tensor) -> torch.Tensor:
    return torch.tensor([WORD_ID[w] for w in kind])[index]


@pytest.mark.long
def test_a_probe_reads_a_planted_factor_and_an_absent_one_at_chance() -> None:
    """The object is in the state's first four values, the colour (four values, drawn
    independently) in none: the object is read at > 95 %, the colour at chance 25 % +- 8 points."""
    def split(episodes: int) -> Recording:
        objects, colours = torch.randint(0, 4, (episodes,)), torch.randint(0, 4, (episodes,))
        state = 0.5 * torch.randn(episodes, 12)
        state[:, :4] += 3 * torch.nn.functional.one_hot(objects, 4)
        interaction = torch.stack([words_of(ACTION_WORDS, torch.zeros(episodes, dtype=torch.long)),
                                   words_of(COLOUR_WORDS, colours), words_of(OBJECT_WORDS, objects)], dim=1)
        return fabricated(state, interaction, frames=2)

    train, val = split(200), split(400)
    action, colour, obj = probe_rows(train, {VAL: val}, "core", lambda r: r.phase["motion"], steps=200)
    assert obj.accuracy[VAL] > 0.95 and obj.frames[VAL] == 800 and obj.train_frames == 400
    assert colour.chance == 0.25 and abs(colour.accuracy[VAL] - 0.25) < 0.08
    assert action.accuracy[VAL] == 1.0 and action.chance == 1.0  # one action: nothing to tell apart


@pytest.mark.long
def test_distractor_probes_read_the_other_object_s_words_where_the_state_holds_them() -> None:
    """V2 scenes: the state holds the target's colour and the distractor's object, not the
    distractor's colour (drawn independently): the distractor's object is read at > 95 %, its
    colour at chance, on the frames where the network is about to say the target's."""
    def split(episodes: int) -> tuple[Recording, torch.Tensor]:
        colours, others, objects = (torch.randint(0, 4, (episodes,)) for _ in range(3))
        state = 0.5 * torch.randn(episodes, 12)
        state[:, :4] += 3 * torch.nn.functional.one_hot(colours, 4)
        state[:, 4:8] += 3 * torch.nn.functional.one_hot(objects, 4)
        interaction = torch.stack([words_of(ACTION_WORDS, torch.zeros(episodes, dtype=torch.long)),
                                   words_of(COLOUR_WORDS, colours), words_of(OBJECT_WORDS[4:], others)], dim=1)
        distractor = torch.stack([words_of(COLOUR_WORDS[4:], torch.randint(0, 2, (episodes,))),
                                  words_of(OBJECT_WORDS, objects)], dim=1)
        return fabricated(state, interaction, frames=2), distractor

    (train, train_d), (val, val_d) = split(200), split(400)
    colour, obj = distractor_probes(train, {VAL: val}, "core", {"train": train_d, VAL: val_d}, steps=200)
    assert (colour.slot, obj.slot) == ("distractor_colour", "distractor_object")
    assert obj.accuracy[VAL] > 0.95 and colour.chance == 0.5 and abs(colour.accuracy[VAL] - 0.5) < 0.08
    target_colour = probe_rows(train, {VAL: val}, "core", lambda r: r.phase["before_colour"], steps=200)[1]
    assert target_colour.accuracy[VAL] > 0.95


@pytest.mark.long
def test_factorization_tells_an_additive_code_from_a_combination_code() -> None:
    """Four actions x four objects, the diagonal held out. A state that adds an action code and
    an object code reads the object of unseen combinations (score near 1); one that gives every
    combination its own random code does not (near 0). (Train pairs action k never with object
    k, a shortcut a probe fitted too briefly leans on: the tool's 500 steps are needed here.)"""
    codes = torch.randn(16, 16)
    combos = [(a, o) for a in range(4) for o in range(4)]
    trained, held_out = [c for c in combos if c[0] != c[1]], [c for c in combos if c[0] == c[1]]

    def split(pairs: list[tuple[int, int]], repeats: int, additive: bool) -> Recording:
        actions = torch.tensor([a for a, _ in pairs] * repeats)
        objects = torch.tensor([o for _, o in pairs] * repeats)
        one_hot = torch.nn.functional.one_hot
        state = (torch.cat([one_hot(actions, 4), one_hot(objects, 4)], dim=1).float() * 2 if additive
                 else codes[actions * 4 + objects])
        interaction = torch.stack([words_of(ACTION_WORDS[:4], actions),
                                   words_of(COLOUR_WORDS, torch.zeros_like(actions)), words_of(OBJECT_WORDS, objects)], 1)
        return fabricated(state, interaction, frames=1)

    scores = {}
    for additive in (True, False):
        train = split(trained, 20, additive)
        scored = {VAL: split(trained, 5, additive), "test_generalization_v1": split(held_out, 10, additive)}
        probes = probe_rows(train, scored, "core", lambda r: r.phase["before_object"], steps=500)
        scores[additive] = factorization({"before_object": probes})["test_generalization_v1"]["before_object"]
    assert scores[True]["object"] > 0.8 and scores[True]["action"] > 0.8
    assert scores[False]["object"] < 0.3 and scores[False]["action"] < 0.3
    assert scores[True]["colour"] is None  # one colour: val is at chance, nothing to transfer


@pytest.mark.long
def test_phases_follow_the_teachers_words_of_real_episodes(tmp_path: Path, data_dir: Path) -> None:
    """motion: every frame before the first word; before_<slot>: the one frame before the
    slot's word; at_<slot>: exactly the frames saying the interaction's word of that slot."""
    datamodule = build_data(compose_run(tmp_path, data_dir, *TINY))
    datamodule.prepare_data()
    batch = next(iter(datamodule.evaluation_loader(VAL)))
    phases = phase_masks(batch[WORD], batch[MASK])
    assert set(phases) == set(PHASES)
    for i in range(len(batch[LENGTH])):
        length, words = int(batch[LENGTH][i]), batch[WORD][i].tolist()
        first = next(t for t, w in enumerate(words) if w != 0)
        frames = {p: m[i].nonzero().flatten().tolist() for p, m in phases.items()}
        assert frames["motion"] == list(range(first)) and first > 5
        start = first
        for k, slot in enumerate(SLOTS):
            said = frames[f"at_{slot}"]
            assert said == list(range(start, start + len(said))) and len(said) >= 2
            assert {words[t] for t in said} == {int(batch[INTERACTION][i, k])} and SLOT_OF_WORD[words[said[0]]] == k
            assert frames[f"before_{slot}"] == [start - 1]
            start += len(said)
        assert start == length  # the sentence ends the episode; padding is in no phase


@pytest.mark.long
@pytest.mark.parametrize("name", ARCHITECTURES)
def test_every_architecture_s_state_is_recorded_frame_by_frame(name: str) -> None:
    """Each state module's output at every frame, free-running, as many frames as the pass has;
    the recorded pass says the words an unhooked pass says; attention only where an encoder has it."""
    model = build(*ARCHITECTURES[name])
    batch = fabricated_batch(model)
    with torch.no_grad():
        unhooked = model(batch, "free_running").argmax(dim=-1)
    recording = record(model, [batch])
    frames = int(batch[MASK].sum())
    assert set(recording.states) == set(model.state_modules()) and recording.states
    assert all(s.shape == (frames, model.state_modules()[n].out_features) for n, s in recording.states.items())
    assert torch.equal(recording.predicted, unhooked[batch[MASK]])
    attends = [n for n, e in model.encoders.items() if hasattr(e, "last_attention")]
    assert list(recording.attention) == attends and all(a.shape[0] == frames for a in recording.attention.values())


@pytest.fixture(scope="module")
def tiny_runs(tmp_path_factory: pytest.TempPathFactory, data_dir: Path) -> dict[str, Path]:
    """Checkpoints of a tiny run of the study's network and of one reading the image through attention."""
    checkpoints = {}
    for arch in ("lstm", "spatial_attention"):
        out = tmp_path_factory.mktemp(f"run_{arch}")
        run(compose_run(out, data_dir, *TINY, f"arch={arch}"))
        checkpoints[arch] = out / "checkpoints" / "last.ckpt"
    return checkpoints


@pytest.mark.long
def test_recorded_states_are_what_the_head_reads(tiny_runs: dict[str, Path], tmp_path: Path) -> None:
    """The core outputs caught frame by frame in free-running give the network's own words."""
    cfg = compose_run(tmp_path, tmp_path / "unused", f"ckpt_path={tiny_runs['lstm']}", *QUICK_ANALYSIS,
                      config_name="analyze")
    model, datamodule, _ = build_for_analysis(cfg)
    recording = record(model, datamodule.evaluation_loader(VAL))
    assert set(recording.states) == {"core"} and recording.attention == {}
    with torch.no_grad():
        said = model.head(recording.states["core"]).argmax(dim=-1)
    assert torch.equal(said, recording.predicted) and len(recording.episode) == int(recording.phase["motion"].sum()) + \
        sum(int(recording.phase[f"at_{s}"].sum()) for s in SLOTS)


@pytest.mark.long
@pytest.mark.parametrize("arch, attention", [("lstm", False), ("spatial_attention", True)])
def test_the_tool_analyses_a_tiny_run(arch: str, attention: bool, tiny_runs: dict[str, Path], tmp_path: Path) -> None:
    run_cli("tools/analyze.py", f"ckpt_path={tiny_runs[arch]}", f"hydra.run.dir={tmp_path}", *QUICK_ANALYSIS)
    analysis = json.loads((tmp_path / "analysis.json").read_text())
    assert analysis["architecture"] == "FusionNetwork" and analysis["condition"] == "v1_c6_o4_a4"
    assert analysis["sets"]["train"]["episodes"] == 16 and set(analysis["sets"]) == {"train", "val", "test_generalization_v1"}
    phases = analysis["probes"]["core"]["phases"]
    assert list(phases) == list(PHASES) and all(set(p) == set(SLOTS) for p in phases.values())
    assert all(0 <= phases["motion"][s]["accuracy"][VAL] <= 1 for s in SLOTS)
    assert set(analysis["probes"]["core"]["frames"]) == {"-2", "-1", "0", "1"}
    assert set(analysis["factorization"]["core"]["summary"]["test_generalization_v1"]) == set(SLOTS)
    figures = {p.name for p in (tmp_path / "figures").iterdir()}
    assert {"pca_core.png", "probe_frames_core.png"} <= figures
    assert ("attention_vision.png" in figures) == attention and (analysis["attention"] == ["vision"]) == attention
    assert sorted(analysis["figures"]) == sorted(f"figures/{f}" for f in figures)
    made = analysis["provenance"]  # what the analysis ran at, as a run's results.json records it
    assert len(made["commit"]) == 40 and made["machine"]["cpu_cores"] >= 1 and made["date"]


@pytest.mark.long
def test_a_finished_run_whose_checkpoint_is_gone_is_retrained_and_checked(tiny_runs: dict[str, Path],
                                                                         tmp_path: Path) -> None:
    """analysis.run names a run by its results.json; with its outputs gone, the run is retrained
    from the recorded config into analysis.retrained_dir (same seed: the same network, so the
    same numbers), analysed; a second analysis reuses the retrained checkpoint, and one whose
    analysis.json is already written is skipped."""
    out = tiny_runs["lstm"].parent.parent
    finished = tmp_path / "committed" / "seed_0"
    finished.mkdir(parents=True)
    (finished / "results.json").write_text((out / "results.json").read_text().replace(str(out), str(tmp_path / "gone")))
    overrides = [f"analysis.run={finished}", f"analysis.retrained_dir={tmp_path / 'retrained'}", *QUICK_ANALYSIS]
    analysis = analyze(compose_run(tmp_path / "analysis", tmp_path / "unused", *overrides, config_name="analyze"))
    retrained = next((tmp_path / "retrained").rglob("last.ckpt"))
    assert analysis["checkpoint"] == str(retrained) and not (tmp_path / "gone").exists()
    reproduced = analysis["retrained"]["test_generalization_v1"]["frame_acc"]
    assert reproduced["retrained"] == reproduced["recorded"] > 0
    assert (tmp_path / "analysis" / "analysis.json").is_file()
    stamp = retrained.stat().st_mtime_ns
    again = analyze(compose_run(tmp_path / "again", tmp_path / "unused", *overrides, config_name="analyze"))
    assert again["checkpoint"] == str(retrained) and retrained.stat().st_mtime_ns == stamp
    summary = summarize([tmp_path / "analysis"])
    (row,) = summary.runs
    reproduced = analysis["retrained"]["test_generalization_v1"]
    core = analysis["probes"]["core"]["phases"]
    assert row.retrained and row.said == {s: reproduced[f"slot_acc/{s}"]["retrained"] for s in SLOTS}
    assert row.decodable == {s: core[f"before_{s}"][s]["accuracy"]["test_generalization_v1"] for s in SLOTS}
    assert row.distractor == {} and summary.correlation("action") is None  # V1; one run
    assert all(p.is_file() for p in summary.write(tmp_path / "summary"))
    written = (tmp_path / "again" / "analysis.json").stat().st_mtime_ns
    assert analyze(compose_run(tmp_path / "again", tmp_path / "unused", *overrides, config_name="analyze")) == again
    assert (tmp_path / "again" / "analysis.json").stat().st_mtime_ns == written  # done: skipped


def test_the_summary_ranks_runs_by_what_their_state_holds() -> None:
    """Spearman's rho over runs: +1 where generalization rises with a factor's decodability,
    per architecture and over all runs; none under four runs."""
    def run(arch: str, k: int) -> RunAnalysis:
        level = {s: 0.2 * k for s in SLOTS}
        return RunAnalysis(arch, "v1_c1_o4_a4", k, 0.1 * k + (0.5 if arch == "b" else 0), level, level,
                           dict.fromkeys(SLOTS, "core"), dict.fromkeys(SLOTS, None), {}, False, None)

    summary = AnalysisSummary([run("a", k) for k in range(4)] + [run("b", k) for k in range(3)])
    rho, p, n = summary.correlation("object", "a")
    assert rho == pytest.approx(1.0) and n == 4 and summary.correlation("object", "b") is None
    assert summary.correlation("action")[2] == 7 and "- a, object: rho = 1.00" in summary.markdown()
    assert summary.correlation("weakest", "a")[0] == pytest.approx(1.0)
    assert "| a V1 C1 O4-X A4 s0 |" in summary.markdown()  # one grid: no grid in the labels
    both = AnalysisSummary([dataclasses.replace(run("a", 0), grid=g) for g in ("large", "large_pooled")])
    assert "| a V1 C1 O4-X A4 s0 (large) |" in both.markdown() and "s0 (large_pooled) |" in both.markdown()
    twins = AnalysisSummary([run("a", 0), dataclasses.replace(run("a", 0), joints=False)]).markdown()
    assert "| a V1 C1 O4-X A4 s0 |" in twins and "| a V1 C1 O4-X A4, no joints s0 |" in twins  # a no-joints twin is told apart
    apart = dataclasses.replace(run("a", 1), said={**run("a", 1).said, "colour": 0.35})  # said 15 points off
    assert ("less than 10 points apart: 5 of 6." in AnalysisSummary([run("a", 0), apart]).markdown())


def test_no_two_finished_runs_share_an_analysis_folder() -> None:
    """The grid's runs, a learning-curve point, a tuning trial, a grid published elsewhere (another
    read-out) and a run outside any grid of the same condition and seed each get their own name."""
    def results(grid: dict | None, arch: str | None = None) -> dict:
        return {"config": {"experiment_name": "v1_c1_o9_notx_a4", "seed": 0, "grid": grid,
                           **({"arch": {"name": arch}} if arch else {})}}

    runs = {
        "small/lstm/v1_c1_o9_notx_a4/seed_0": results({"run": "v1_c1_o9_notx_a4/seed_0", "results_dir": "/p/experiments/results/small"}),
        "large/lstm/v1_c1_o9_notx_a4/seed_0": results({"run": "v1_c1_o9_notx_a4/seed_0", "results_dir": "experiments/results/large"}),
        "large_pooled/lstm/v1_c1_o9_notx_a4/seed_0": results({"run": "v1_c1_o9_notx_a4/seed_0",
                                                               "results_dir": "experiments/results/large_pooled"}),
        "large_learning_curve/lstm/v1_c1_o9_notx_a4/train_480/seed_0": results(
            {"run": "v1_c1_o9_notx_a4/train_480/seed_0", "results_dir": "/p/experiments/results/large_learning_curve"}),
        "small/gru/v1_c1_o9_notx_a4/seed_0": results({"run": "gru/v1_c1_o9_notx_a4/seed_0",
                                                       "results_dir": "/p/experiments/architectures/results/small"}, "gru"),
        "small/gru/v1_c1_o9_notx_a4/lr_0.003/seed_0": results({"run": "gru/lr_0.003/v1_c1_o9_notx_a4/seed_0",
                                                                "results_dir": "/p/experiments/architectures/tuning/small"}, "gru"),
        "adhoc/lstm/v1_c1_o9_notx_a4/seed_0": results(None),
    }
    assert [str(run_name(r)) for r in runs.values()] == list(runs)


@pytest.mark.parametrize("overrides, message", [
    ([], "give exactly one"),
    (["ckpt_path={ckpt}", "analysis.run=experiments/results/small/v1_c1_o4_a4/seed_0"], "give exactly one"),
    (["ckpt_path=/no/such/file.ckpt"], "is not a file"),
    (["ckpt_path={ckpt}", "analysis.sets=[train,val,test_generalisation_v1]"],
     r"analysis.sets=\['train', 'val', 'test_generalisation_v1'\]: name each set once, from train, val, test_constant_v1"),
    (["ckpt_path={ckpt}", "analysis.sets=[val,test_constant_v1]"], "must hold train"),
    (["ckpt_path={ckpt}", "analysis.data=mine"], "analysis.data='mine': choose run or config"),
])
def test_bad_settings_fail_before_any_data_work(overrides: list[str], message: str, tiny_runs: dict[str, Path],
                                                tmp_path: Path) -> None:
    cfg = compose_run(tmp_path, tmp_path / "data", *(o.format(ckpt=tiny_runs["lstm"]) for o in overrides),
                      config_name="analyze")
    with pytest.raises(ConfigError, match=message):
        analyze(cfg)
    assert not (tmp_path / "data").exists()

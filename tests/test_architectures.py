"""Every architecture in conf/model/ (and every core of conf/model/core/ in the study's network):
it sees only what the study's network sees, free-running is teacher forcing on its own words,
what it reads can be read out, and it trains and evaluates end to end through train.py."""

from __future__ import annotations

import json
from collections.abc import Iterator, Mapping
from pathlib import Path

import pytest
import torch
from hydra.errors import InstantiationException
from hydra.utils import instantiate
from tensordict import TensorDict
from torch import Tensor

from helpers import CONF, ROOT, compose_run, composed
from mmlang.architectures import architectures
from mmlang.data.conditions import COMPARISON_CONDITIONS, TUNING_CONDITIONS
from mmlang.keys import DISTRACTOR, INTERACTION, JOINTS, LENGTH, MASK, PIXELS, WORD
from mmlang.language import NA, SLOT_OF_WORD, SLOTS, WORD_ID
from mmlang.models import LanguageLearner, SlotModularNetwork
from mmlang.reporting.architecture_table import CONDITIONS, build_architecture_table
from mmlang.reporting.repeats import p_text
from mmlang.reporting.tuning import build_tuning_table
from mmlang.training import run

#: The architectures of the comparison: conf/arch/ but ``default``, the default experiment's pick
#: among them (spatial attention at its kept learning rate).
COMPARED = sorted(p.stem for p in (CONF / "arch").glob("*.yaml") if p.stem != "default")
#: Every architecture of the comparison and every whole model of conf/model/ (a new file in
#: either is tested here without a change to this file); the cores' own contract is
#: tests/test_cores.py.
ARCHITECTURES = {
    **{f"arch={name}": [f"arch={name}"] for name in COMPARED},
    **{f"model={p.stem}": [f"model={p.stem}"] for p in sorted((CONF / "model").glob("*.yaml"))},
}
#: What a model may read in a forward pass: pixels or their cached features, joints, and the
#: teacher's words only when they are fed (teacher forcing); never the interaction label, the
#: distractor, or anything else the simulator knows.
PERCEPTION = {PIXELS, JOINTS, "vision_features", MASK}


class GuardedBatch(Mapping[str, Tensor]):
    """A batch that refuses (and records) every read of a key outside ``allowed``."""

    def __init__(self, batch: TensorDict, allowed: set[str]) -> None:
        self.batch, self.allowed = batch, allowed

    def __getitem__(self, key: str) -> Tensor:
        if key not in self.allowed:
            raise AssertionError(f"the model read {key!r}, which it must not see")
        return self.batch[key]

    def __iter__(self) -> Iterator[str]:
        return iter(k for k in self.batch.keys() if k in self.allowed)

    def __len__(self) -> int:
        return sum(1 for _ in self)

    def keys(self):  # noqa: ANN201  (a Mapping's view)
        return [k for k in self.batch.keys() if k in self.allowed]


def build(*overrides: str) -> LanguageLearner:
    model = instantiate(composed(*overrides).model, _convert_="all")
    assert isinstance(model, LanguageLearner)
    return model.eval()


def fabricated_batch(model: LanguageLearner, batch_size: int = 3, frames: int = 12) -> TensorDict:
    """Random perception, real word timing: motion frames, then action/colour/object words."""
    features = {key: torch.randn(batch_size, frames, extractor.feature_size)
                for key, extractor in model.cached_features().items()}
    sentence = [WORD_ID["pushed left"], WORD_ID["yellow"], WORD_ID["banana"]]
    word = torch.full((batch_size, frames), NA)
    word[:, -8:] = torch.tensor(sentence).repeat_interleave(torch.tensor([3, 2, 3]))
    return TensorDict({
        **features,
        JOINTS: torch.randn(batch_size, frames, 6) * 30,
        WORD: word, MASK: torch.ones(batch_size, frames, dtype=torch.bool),
        INTERACTION: torch.tensor(sentence).expand(batch_size, 3).clone(),
        DISTRACTOR: torch.tensor([WORD_ID["red"], WORD_ID["ring"]]).expand(batch_size, 2).clone(),
        LENGTH: torch.full((batch_size,), frames),
    }, batch_size=[batch_size])


@pytest.mark.long
@pytest.mark.parametrize("name", ARCHITECTURES)
def test_a_model_reads_only_what_the_study_network_sees(name: str) -> None:
    model = build(*ARCHITECTURES[name])
    batch = fabricated_batch(model)
    for mode, allowed in (("free_running", PERCEPTION), ("no_language", PERCEPTION),
                          ("teacher_forced", PERCEPTION | {WORD})):
        model(GuardedBatch(batch, allowed), mode)
    reads = {k for e in model.encoders.values() for k in e.in_keys}
    assert reads <= PERCEPTION | {"word_input", "slot_mask"}, reads


@pytest.mark.long
@pytest.mark.parametrize("name", ARCHITECTURES)
def test_free_running_is_teacher_forcing_on_the_model_s_own_words(name: str) -> None:
    """Stepped frame by frame with its own previous word, a model gives what the whole-sequence
    pass gives when that word sequence is fed in: readout keeps the core contract."""
    torch.manual_seed(0)
    model = build(*ARCHITECTURES[name])
    batch = fabricated_batch(model)
    free = model(batch, "free_running")
    own = batch.clone()
    own[WORD] = free.argmax(dim=-1)
    torch.testing.assert_close(model(own, "teacher_forced"), free, atol=1e-4, rtol=1e-4)


@pytest.mark.long
def test_slot_network_says_a_word_only_through_its_slot() -> None:
    """The output is a distribution (log-probabilities summing to 1) that factorizes as
    p(slot speaking) x p(word | slot); a slot's gates, fixed by the named prior, are exactly 0/1
    and readable; the learned ones carry the L0 penalty in training."""
    model = build("arch=slots_prior")
    assert isinstance(model, SlotModularNetwork)
    log_p = model(fabricated_batch(model), "free_running")
    torch.testing.assert_close(log_p.logsumexp(dim=-1), torch.zeros(log_p.shape[:2]), atol=1e-5, rtol=0)
    gates = model.readable_internals()["gates"]
    expected = {"action": {"joints": 1.0, "vision": 0.0}, "colour": {"joints": 0.0, "vision": 1.0},
                "object": {"joints": 0.0, "vision": 1.0}}
    for k, slot in enumerate(SLOTS):
        assert {n: float(gates[k, m]) for m, n in enumerate(model.gated)} == expected[slot]
    assert model.penalty() is None  # nothing is learned
    learned = build("arch=slots").train()
    assert learned.penalty() is not None and float(learned.penalty().detach()) > 0
    batch = fabricated_batch(learned)
    with torch.no_grad():  # a slot's words move with that slot's head only
        before = learned.eval()(batch, "no_language")
        learned.slot_heads[SLOTS.index("colour")].bias[0] += 5.0
        after = learned(batch, "no_language")
    slot_of = torch.tensor(SLOT_OF_WORD)
    changed = (after - before).abs().amax(dim=(0, 1)) > 1e-6
    assert changed[slot_of == SLOTS.index("colour")].all() and not changed[slot_of != SLOTS.index("colour")].any()


def test_width_cost_charges_each_gate_by_its_modality_s_width() -> None:
    """``gate_cost: width``: an open vision gate (32 features) costs 32/6 an open joints gate,
    the costs average 1 over the gated modalities, and an unknown cost is refused by name."""
    plain, charged = build("arch=slots").train(), build("arch=slots_mdl").train()
    widths = {n: charged.encoders[n].out_features for n in charged.gated}
    assert widths == {"vision": 32, "joints": 6}
    costs = {n: float(charged.gate_costs[0, m]) for m, n in enumerate(charged.gated)}
    assert costs["vision"] / costs["joints"] == pytest.approx(32 / 6) and sum(costs.values()) == pytest.approx(2)
    charged.gates.load_state_dict(plain.gates.state_dict())
    expected = plain.penalty_weight * (plain.gates.expected_open() * charged.gate_costs).sum()
    torch.testing.assert_close(charged.penalty(), expected)
    with pytest.raises(InstantiationException, match=r"gate_cost='bits': choose one of gate, width"):
        build("arch=slots", "+model.gate_cost=bits")


@pytest.mark.long
@pytest.mark.parametrize("name", [n for n in ARCHITECTURES if n.startswith("arch=") and n != "arch=lstm"])
def test_every_architecture_trains_and_evaluates_through_train_py(name: str, tmp_path: Path, data_dir: Path) -> None:
    # two rounds of route epochs, then training; route epochs, training, the fit check, training again
    epochs = {"arch=slots_inner_two_folds_attention": 3, "arch=slots_inner_covering_restart_refit_attention": 4}.get(name, 2)
    cfg = compose_run(tmp_path, data_dir, "experiment=tiny", *ARCHITECTURES[name], f"trainer.max_epochs={epochs}")
    metrics = run(cfg)
    results = json.loads((tmp_path / "results.json").read_text())
    assert results["metrics"] == metrics
    assert {"train_final", "val_final", "test_generalization_v1"} <= set(metrics)
    assert 0 <= metrics["test_generalization_v1"]["free_running"]["sentence_acc"] <= 1
    assert results["epochs_trained"] == epochs


def test_the_comparison_runs_every_architecture_into_its_own_committed_place() -> None:
    """comparison=small sweeps every architecture of conf/arch/ but the baseline (whose runs are
    the grid's) over its six conditions and three seeds; each run has its own folder and
    committed copy, so the comparison resumes and skips like the grid."""
    cfg = composed("comparison=small", "arch=slots_prior", "experiment=grid/v1_c1_o4_a4", "seed=1", hydra=True)
    assert cfg.grid.run == "slots_prior/v1_c1_o4_a4/seed_1"
    assert cfg.grid.results_dir == str(ROOT / "experiments" / "architectures" / "results" / "small")
    params = cfg.hydra.sweeper.params
    swept = {a.strip() for a in params.arch.split(",")}
    assert swept == set(COMPARED) - {"lstm"}
    assert [e.strip().removeprefix("grid/") for e in params.experiment.split(",")] == list(COMPARISON_CONDITIONS)
    assert set(COMPARISON_CONDITIONS) == set(CONDITIONS)  # the table's columns, in study order
    assert cfg.model._target_ == "mmlang.models.SlotModularNetwork" and cfg.arch.name == "slots_prior"
    with pytest.raises(ValueError, match="unknown selection of architectures 'every'; selections: all, compared"):
        architectures("every")


@pytest.mark.long
def test_architecture_table_tests_each_cell_against_the_lstm(tmp_path: Path) -> None:
    """From real results.json files: the grid's LSTM runs, and the same runs relabelled as
    another architecture with generalization raised by 30 points in one condition (Welch:
    significant there, not where nothing changed); a seed given twice is refused."""
    grid = ROOT / "experiments" / "results" / "small"
    for condition in ("v1_c1_o4_a4", "v2_c6_o4_a4"):
        for seed_dir in sorted((grid / condition).glob("seed_*")):
            run = json.loads((seed_dir / "results.json").read_text())
            run["config"]["arch"] = {"name": "better"}
            if condition == "v1_c1_o4_a4":
                run["metrics"]["test_generalization_v1"]["free_running"]["sentence_acc"] += 0.3 + 0.01 * run["config"]["seed"]
            else:  # validation lower by 20 points on V2-C6-O4
                run["metrics"]["val_final"]["free_running"]["sentence_acc"] -= 0.2 + 0.01 * run["config"]["seed"]
            out = tmp_path / "better" / condition / seed_dir.name / "results.json"
            out.parent.mkdir(parents=True)
            out.write_text(json.dumps(run))
    table = build_architecture_table([tmp_path], [grid])
    assert table.architectures[0] == "lstm" and "better" in table.architectures
    diff, p = table.welch("better", "v1_c1_o4_a4")
    assert diff == pytest.approx(0.31, abs=0.01) and p < 0.05
    assert table.welch("better", "v2_c6_o4_a4") == (0.0, 1.0)
    assert table.welch("better", "v1_c6_o4_a4") is None  # no runs of it
    text = table.markdown()
    assert f"Δ {100 * diff:+.1f}, {p_text(p)} *" in text and "missing" in text
    better = next(line for line in table.summary_markdown().splitlines() if line.startswith("| better |"))
    assert better.count("↑") == 1 and better.count("–") == len(CONDITIONS) - 2  # two conditions run
    # Validation, what a choice of architecture may read, tested per cell the same way.
    diff, p = table.welch("better", "v2_c6_o4_a4", "val")
    assert diff == pytest.approx(-0.21, abs=0.01) and p < 0.05 and table.welch("better", "v1_c1_o4_a4", "val") == (0.0, 1.0)
    validation = next(line for line in table.validation_markdown().splitlines() if line.startswith("| better |"))
    assert validation.count(" *") == 1 and f"Δ {100 * diff:+.1f}, {p_text(p)} *" in validation
    assert validation.endswith("| – |")  # a mean over the six conditions only where all six ran
    assert all(p.is_file() for p in table.write(tmp_path / "table"))
    duplicate = tmp_path / "better" / "v2_c6_o4_a4" / "seed_9" / "results.json"
    duplicate.parent.mkdir()
    duplicate.write_text((tmp_path / "better" / "v2_c6_o4_a4" / "seed_0" / "results.json").read_text())
    with pytest.raises(ValueError, match="both seed 0"):
        build_architecture_table([tmp_path], [grid])


def test_an_architecture_at_a_tuned_learning_rate_has_a_row_of_its_own(tmp_path: Path) -> None:
    """The tuning's kept learning rate, run on the six conditions, sits beside the YAML's."""
    grid = ROOT / "experiments" / "results" / "small"
    for lr in (1e-3, 3e-3):
        for seed_dir in sorted((grid / "v1_c1_o4_a4").glob("seed_*")):
            run = json.loads((seed_dir / "results.json").read_text())
            run["config"]["arch"] = {"name": "other"}
            run["config"]["model"]["optimizer"]["lr"] = lr
            out = tmp_path / f"lr_{lr}" / seed_dir.name / "results.json"
            out.parent.mkdir(parents=True)
            out.write_text(json.dumps(run))
    table = build_architecture_table([tmp_path], [grid])
    assert table.architectures == ["lstm", "other", "other (lr 0.003)"]
    assert table.cells[("other (lr 0.003)", "v1_c1_o4_a4")].seeds == (0, 1, 2)


def test_architecture_table_lists_the_commits_of_its_runs(tmp_path: Path) -> None:
    """Under the table: the commits of the runs in its cells (an architecture's and the LSTM's of
    the comparison's conditions, not the grid's other runs) with their number of runs, dirty
    ones counted, and the runs recorded without provenance."""
    grid, comparison, commit = tmp_path / "grid", tmp_path / "comparison", "c" * 40

    def write(root: Path, condition: str, seed: str, run: dict) -> None:
        out = root / condition / seed / "results.json"
        out.parent.mkdir(parents=True)
        out.write_text(json.dumps(run))

    for condition in (*CONDITIONS, "nojoints_v1_c1_o4_a4"):
        for seed_dir in sorted((ROOT / "experiments" / "results" / "small" / condition).glob("seed_*")):
            run = json.loads((seed_dir / "results.json").read_text())
            run.pop("provenance", None)
            write(grid, condition, seed_dir.name, run)
            if condition == "v1_c1_o4_a4":
                write(comparison, condition, seed_dir.name,
                      run | {"config": run["config"] | {"arch": {"name": "better"}},
                             "provenance": {"commit": commit, "dirty": seed_dir.name == "seed_1"}})
    text = build_architecture_table([comparison], [grid]).markdown()
    assert text.endswith("\n\nCommits the runs were made with (results.json provenance; dirty: with uncommitted "
                         f"changes):\n\n- `{commit}`: 3 runs (1 dirty, in no branch of this repository)\n"
                         "- not recorded: 18 runs\n")  # the made-up commit is in no branch


def test_the_tuning_trials_give_every_architecture_the_same_budget() -> None:
    """comparison=tuning runs every architecture, the baseline too, at the same two extra
    learning rates on seed 0 of the tuning conditions, each trial in its own committed place."""
    cfg = composed("comparison=tuning", "arch=gru", "experiment=grid/v2_c6_o4_a4", "model.optimizer.lr=3.0e-3", hydra=True)
    assert cfg.grid.run == "gru/lr_0.003/v2_c6_o4_a4/seed_0"
    assert cfg.grid.results_dir == str(ROOT / "experiments" / "architectures" / "tuning" / "small")
    params = cfg.hydra.sweeper.params
    assert {a.strip() for a in params.arch.split(",")} == set(COMPARED)
    assert [e.strip().removeprefix("grid/") for e in params.experiment.split(",")] == list(TUNING_CONDITIONS)
    assert str(params.seed) == "0" and "0.001" not in str(params["model.optimizer.lr"])


def test_tuning_keeps_the_learning_rate_best_on_validation(tmp_path: Path) -> None:
    """From the grid's real seed-0 LSTM runs as the default trial and fabricated trials beside
    them: the kept learning rate is the one with the best mean validation accuracy, the
    default's on a tie; a trial that differs in anything else is refused, a run of another seed
    is no trial."""
    grid, trials = ROOT / "experiments" / "results" / "small", tmp_path / "trials"

    def trial(condition: str, lr: float, val: float, **config: object) -> Path:
        run = json.loads((grid / condition / "seed_0" / "results.json").read_text())
        run["config"]["model"]["optimizer"]["lr"] = lr
        run["config"].update(config)
        run["metrics"]["val_final"]["free_running"]["sentence_acc"] = val
        out = trials / f"lr_{lr}" / condition / f"seed_{run['config']['seed']}" / "results.json"
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(json.dumps(run))
        return out

    default = {c: json.loads((grid / c / "seed_0" / "results.json").read_text())["metrics"]["val_final"]
               ["free_running"]["sentence_acc"] for c in TUNING_CONDITIONS}
    trial(TUNING_CONDITIONS[0], 3e-4, default[TUNING_CONDITIONS[0]] + 0.2)
    table = build_tuning_table([trials], [grid])
    assert table.chosen("lstm") is None and "not all run" in table.markdown()  # one condition missing
    trial(TUNING_CONDITIONS[1], 3e-4, default[TUNING_CONDITIONS[1]] - 0.1)  # mean +0.05: better
    for condition in TUNING_CONDITIONS:
        trial(condition, 3e-3, default[condition])  # a tie with the default
    table = build_tuning_table([trials], [grid])
    assert table.learning_rates == [3e-4, 1e-3, 3e-3]
    assert table.score("lstm", 3e-4) == pytest.approx(sum(default.values()) / 2 + 0.05)
    assert table.chosen("lstm") == 3e-4
    assert all(p.is_file() for p in table.write(tmp_path / "table"))
    assert "| 0.0003 |" in (tmp_path / "table" / "tuning_table.md").read_text()
    trial(TUNING_CONDITIONS[0], 3e-4, default[TUNING_CONDITIONS[0]])  # back below the default
    assert build_tuning_table([trials], [grid]).chosen("lstm") == 1e-3  # the 3e-3 tie keeps the default
    bad = trial(TUNING_CONDITIONS[0], 1e-2, 0.5, experiment_name="x", data={**json.loads(
        (grid / TUNING_CONDITIONS[0] / "seed_0" / "results.json").read_text())["config"]["data"], "batch_size": 3})
    with pytest.raises(ValueError, match="data.batch_size"):
        build_tuning_table([trials], [grid])
    bad.unlink()
    trial(TUNING_CONDITIONS[0], 1e-2, 0.5, seed=1)  # a kept rate's other seeds: no trial
    assert 1e-2 not in build_tuning_table([trials], [grid]).learning_rates


@pytest.mark.long
def test_encoder_decoder_says_its_decoded_sentence_on_the_last_frames() -> None:
    """The decoder's three words lie on each episode's last 3-2-3 frames, n/a before; what lies
    after an episode's end (padding) changes nothing; teacher forcing feeds the teacher's words."""
    model = build("arch=encoder_decoder")
    batch = fabricated_batch(model, frames=14)
    batch[MASK][0, -2:] = False  # episode 0 ends two frames early
    logits = model(batch, "free_running")
    words = model.decode(model.summarize(batch), None).argmax(dim=-1)
    said = logits.argmax(dim=-1)
    assert (said[1, :-8] == NA).all() and said[1, -8:].tolist() == words[1].repeat_interleave(torch.tensor([3, 2, 3])).tolist()
    assert said[0, -10:-2].tolist() == words[0].repeat_interleave(torch.tensor([3, 2, 3])).tolist()
    padded = batch.clone()
    padded["vision_features"][0, -2:] += 100
    torch.testing.assert_close(model(padded, "free_running")[0, :-2], logits[0, :-2])
    teacher = model.decode(model.summarize(batch), batch[INTERACTION])
    torch.testing.assert_close(model(batch, "teacher_forced")[1, -8:], teacher[1].repeat_interleave(torch.tensor([3, 2, 3]), dim=0))


@pytest.mark.parametrize("name, internal, shape", [("arch=spatial_attention", "vision", (3, 12, 2, 12)),
                                                   ("arch=slots", "gates", (3, 2)),
                                                   ("arch=gru", None, None)])
def test_what_a_model_chose_to_read_can_be_read_out(name: str, internal: str | None, shape: tuple | None) -> None:
    """Attention over the image's cells (per frame) and slot gates are exposed for analysis; a
    model with neither exposes nothing, rather than an empty placeholder."""
    model = build(name)
    model(fabricated_batch(model), "no_language")
    internals = model.readable_internals()
    if internal is None:
        assert internals == {}
    else:
        assert set(internals) == {internal} and tuple(internals[internal].shape) == shape

"""InnerHeldOutRouting (arch=slots_inner_held_out_attention): it holds out sentences of its own
training set that are new combinations of heard words, its cores learn from the others only,
each slot keeps the route its words are most likely under on the held-out ones, and on
episodes where only the joints say the action that route is the joints'; with restart it then
trains again from its initial parameters (arch=slots_inner_held_out_restart_attention)."""

from __future__ import annotations

import itertools
from pathlib import Path

import lightning as L
import pytest
from lightning.pytorch.callbacks import ModelCheckpoint
import torch
from hydra.errors import InstantiationException
from tensordict import TensorDict
from torch.utils.data import DataLoader

from mmlang.callbacks import RandomStateResume
from mmlang.data.datamodule import EpisodeDataset, collate_trimmed
from mmlang.keys import INTERACTION, JOINTS, LENGTH, MASK, WORD
from mmlang.language import NA, SLOTS, WORD_ID
from mmlang.models import InnerHeldOutRouting
from mmlang.models.inner_held_out import hold_out_sentences, partition_sentences, sentences_of
from test_architectures import build, fabricated_batch

ARCH = "arch=slots_inner_held_out_attention"
#: V1-C1-O4-A4 without the study's four held-out pushes: 12 sentences, one colour per object.
OBJECTS = {"banana": "yellow", "football": "white", "bottle": "brown", "ring": "red"}
ACTIONS = ("pushed left", "pushed right", "picked up", "put down")
STUDY_HELD_OUT = {("pushed left", "banana"), ("pushed left", "football"), ("pushed right", "bottle"),
                  ("pushed right", "ring")}
TRAINED = [(WORD_ID[a], WORD_ID[OBJECTS[o]], WORD_ID[o]) for a, o in itertools.product(ACTIONS, OBJECTS)
           if (a, o) not in STUDY_HELD_OUT]


def test_the_held_out_sentences_are_new_combinations_of_heard_words() -> None:
    held = hold_out_sentences(TRAINED, 0.25, torch.Generator().manual_seed(0))
    assert len(held) == 3 and held <= set(TRAINED)
    kept = [s for s in TRAINED if s not in held]
    for sentence in held:
        for k, word in enumerate(sentence):
            assert any(s[k] == word for s in kept), (sentence, SLOTS[k])
    assert held == hold_out_sentences(list(reversed(TRAINED)), 0.25, torch.Generator().manual_seed(0))
    # each word in one sentence only: none can be held out
    assert hold_out_sentences(TRAINED[:1], 0.5, torch.Generator().manual_seed(0)) == set()


def test_a_covering_draw_holds_out_every_kind_of_word_it_can() -> None:
    """Three of the twelve sentences say three actions and three objects, each still heard in the
    others; a uniform draw (seed 1's, which failed on V1-C1-O4-A4) may hold out no push at all."""
    pushes = {WORD_ID["pushed left"], WORD_ID["pushed right"]}
    uniform = [hold_out_sentences(TRAINED, 0.25, torch.Generator().manual_seed(seed)) for seed in range(20)]
    assert any(not {s[0] for s in held} & pushes for held in uniform)
    for seed in range(20):
        held = hold_out_sentences(TRAINED, 0.25, torch.Generator().manual_seed(seed), cover_words=True)
        assert len(held) == 3 and held <= set(TRAINED)
        assert len({s[0] for s in held}) == 3 and len({s[2] for s in held}) == 3 and {s[0] for s in held} & pushes
        kept = [s for s in TRAINED if s not in held]
        assert all(any(s[k] == word for s in kept) for sentence in held for k, word in enumerate(sentence))
    covering = [hold_out_sentences(TRAINED, 0.25, torch.Generator().manual_seed(seed), cover_words=True)
                for seed in range(20)]
    assert len({frozenset(h) for h in covering}) > 5  # still a draw, not one fixed set
    model = build("arch=slots_inner_covering_attention")
    assert isinstance(model, InnerHeldOutRouting) and model.cover_words
    with pytest.raises(InstantiationException, match="cover_words=true with folds=2"):
        build("arch=slots_inner_two_folds_attention", "+model.cover_words=true")


def two_sentence_batch(model: InnerHeldOutRouting) -> tuple[dict, tuple, tuple]:
    """Four episodes: two say ``pushed left yellow banana``'s sentence, two say it of the football."""
    batch = fabricated_batch(model, batch_size=4)
    words = batch[WORD]
    words[2:][words[2:] == WORD_ID["banana"]] = WORD_ID["football"]
    first, second = (tuple(s) for s in sentences_of(words, batch["mask"])[[0, 2]].tolist())
    assert first != second
    return batch, first, second


@pytest.mark.parametrize("held_out", ["none", "one", "all"])
def test_the_cores_learn_from_the_other_sentences_and_the_held_out_ones_score_the_routes(held_out: str) -> None:
    torch.manual_seed(0)
    model = build(ARCH).train()
    assert isinstance(model, InnerHeldOutRouting) and model.gates is None and model.penalty() is None
    batch, first, second = two_sentence_batch(model)
    model.route_epochs = model.round_epochs = 1  # epoch 0 is the last route epoch: held-out episodes are scored
    model.held_out_sets = [{"none": set(), "one": {first}, "all": {first, second}}[held_out]]
    loss = model.training_step(batch, 0)
    assert (loss is None) == (held_out == "all")  # nothing left to learn from
    if loss is not None:
        loss.backward()
        gates = model.readable_internals()["gates"]  # the cores' episodes read a drawn route each
        assert gates.shape == (4 - 2 * (held_out == "one"), len(SLOTS), len(model.gated))
        assert bool((gates.sum(dim=-1) >= 1).all())
    frames = {"none": 0, "one": 2, "all": 4}[held_out]  # episodes scored, each saying 3 / 2 / 3 frames
    assert model._frames.tolist() == [3.0 * frames, 2.0 * frames, 3.0 * frames]
    assert bool((model._scores < 0).all()) == (held_out != "none")


def test_each_slot_keeps_the_route_its_words_are_most_likely_under() -> None:
    model = build(ARCH).train()
    names = model.route_names()
    assert names[0] == "vision+joints" and sorted(names) == ["joints", "vision", "vision+joints"]
    torch.testing.assert_close(model.kept_routes(), torch.ones(len(SLOTS), 2))  # everything until chosen
    model._frames[:] = 10.0
    model._scores[:] = torch.tensor([[-5.0 if n == "joints" else -20.0 for n in names],    # action: the joints
                                     [-1.0 if n != "joints" else -30.0 for n in names],    # colour: a tie -> widest
                                     [-2.0 if n == "vision" else -9.0 for n in names]])    # object: vision
    model.choose_routes()
    kept = {slot: names[int(model.kept[k])] for k, slot in enumerate(SLOTS)}
    assert kept == {"action": "joints", "colour": "vision+joints", "object": "vision"}
    assert model.choices()["routes"] == kept and model.choices()["route_scores"]["action"]["joints"] == -0.5
    assert model._frames.sum() == 0 and model._scores.abs().sum() == 0  # ready for another fit
    assert "kept" in model.state_dict()  # the choice travels with the checkpoint
    fixed = build(ARCH, "+model.prior.action=[joints]")  # a named slot reads its route whatever is kept
    assert fixed.kept_routes()[0].tolist() == [float(n == "joints") for n in fixed.gated]
    with pytest.raises(InstantiationException, match="gates=null"):
        build(ARCH, "model.gates={init_open: 0.9, temperature: 0.667}")


class SyntheticSentences(L.LightningDataModule):
    """Episodes whose joints say the action and whose vision says the object, with one random
    code per (action, object) combination on top: vision also names the action, but only for
    combinations it has seen. The joints' route is the one that composes."""

    def __init__(self, model: InnerHeldOutRouting, repeats: int = 4, frames: int = 12) -> None:
        super().__init__()
        generator = torch.Generator().manual_seed(0)
        (key, extractor), = model.cached_features().items()
        width = extractor.feature_size
        action_code = {a: torch.randn(6, generator=generator) * 30 for a in ACTIONS}
        object_code = {o: torch.randn(width, generator=generator) for o in OBJECTS}
        combination_code = {(a, o): 3 * torch.randn(width, generator=generator) for a in ACTIONS for o in OBJECTS}
        episodes = [(a, o) for a, o in itertools.product(ACTIONS, OBJECTS) if (a, o) not in STUDY_HELD_OUT] * repeats
        n = len(episodes)
        word = torch.full((n, frames), NA)
        for i, (a, o) in enumerate(episodes):
            word[i, -8:] = torch.tensor([WORD_ID[a], WORD_ID[OBJECTS[o]], WORD_ID[o]]).repeat_interleave(
                torch.tensor([3, 2, 3]))
        vision = torch.stack([object_code[o] + combination_code[a, o] for a, o in episodes])
        self.td = TensorDict({
            key: vision[:, None] + 0.1 * torch.randn(n, frames, width, generator=generator),
            JOINTS: torch.stack([action_code[a] for a, _ in episodes])[:, None].expand(n, frames, 6).clone(),
            WORD: word, MASK: torch.ones(n, frames, dtype=torch.bool),
            INTERACTION: word[:, [-8, -5, -3]].clone(), LENGTH: torch.full((n,), frames),
        }, batch_size=[n])

    def dataset(self, split: str) -> EpisodeDataset:
        return EpisodeDataset(self.td, list(self.td.keys()))

    def train_dataloader(self) -> DataLoader:
        return DataLoader(self.dataset("train"), batch_size=8, shuffle=True, collate_fn=collate_trimmed)


@pytest.mark.long
def test_trained_on_synthetic_episodes_the_action_slot_keeps_the_route_that_composes(tmp_path: Path) -> None:
    L.seed_everything(0)
    model = build("model=slots_inner_held_out", "model.scheduler=null").train()  # no validation here
    trainer = L.Trainer(max_epochs=20, logger=False, enable_checkpointing=False, enable_progress_bar=False,
                        enable_model_summary=False, default_root_dir=tmp_path, limit_val_batches=0)
    trainer.fit(model, datamodule=SyntheticSentences(model))
    assert model.route_epochs == 10 and len(model.held_out) == 3
    kept = {slot: model.route_names()[int(model.kept[k])] for k, slot in enumerate(SLOTS)}
    assert "vision" not in kept["action"].split("+") and "vision" in kept["colour"].split("+"), kept


RESTART = "arch=slots_inner_held_out_restart_attention"


class RecordRestart(L.Callback):
    """The parameters at the fit's start, and what the first step after the route epochs sees."""

    def __init__(self) -> None:
        self.initial: dict[str, torch.Tensor] = {}
        self.first_step: dict[str, object] = {}

    def on_fit_start(self, trainer: L.Trainer, model: InnerHeldOutRouting) -> None:
        self.initial = {n: p.detach().clone() for n, p in model.named_parameters()}

    def on_train_epoch_start(self, trainer: L.Trainer, model: InnerHeldOutRouting) -> None:
        if trainer.current_epoch == model.route_epochs:  # before the model's own hook restarts it
            self.first_step["kept"] = model.kept.clone()
            self.first_step["old optimizer"] = trainer.optimizers[0]

    def on_train_batch_start(self, trainer: L.Trainer, model: InnerHeldOutRouting, batch: object, batch_idx: int) -> None:
        if trainer.current_epoch == model.route_epochs and batch_idx == 0:
            optimizer = trainer.optimizers[0]
            self.first_step.update(parameters={n: p.detach().clone() for n, p in model.named_parameters()},
                                   kept_now=model.kept.clone(), state=len(optimizer.state),
                                   new_optimizer=optimizer is not self.first_step["old optimizer"])


def fit_synthetic(model: InnerHeldOutRouting, root: Path, max_epochs: int, *callbacks: L.Callback,
                  ckpt_path: Path | None = None) -> L.Trainer:
    trainer = L.Trainer(max_epochs=max_epochs, logger=False, enable_progress_bar=False, enable_model_summary=False,
                        default_root_dir=root, limit_val_batches=0, callbacks=list(callbacks))
    trainer.fit(model, datamodule=SyntheticSentences(model, repeats=2), ckpt_path=ckpt_path)
    return trainer


@pytest.mark.long
def test_with_restart_the_network_trains_again_from_its_initial_parameters_through_the_kept_routes(
        tmp_path: Path) -> None:
    """After the route epochs: the fit's initial parameters, an empty new optimizer, the kept
    routes; and a run resumed from the last route epoch's checkpoint ends where an uninterrupted
    one does."""
    L.seed_everything(0)
    model = build(RESTART, "model.scheduler=null", "model.route_fraction=0.5").train()
    assert model.restart
    record = RecordRestart()
    every_epoch = ModelCheckpoint(dirpath=tmp_path / "whole", filename="{epoch}", save_top_k=-1)
    fit_synthetic(model, tmp_path, 4, record, every_epoch, RandomStateResume())
    assert model.route_epochs == 2
    for name, value in record.first_step["parameters"].items():
        assert torch.equal(value, record.initial[name]), name
    assert record.first_step["state"] == 0 and record.first_step["new_optimizer"]
    assert torch.equal(record.first_step["kept_now"], record.first_step["kept"])  # the choice survives
    assert not all(torch.equal(p, record.initial[n]) for n, p in model.named_parameters())  # and it trained on
    L.seed_everything(1)  # the resumed run's states come from the checkpoint, not from here
    resumed = build(RESTART, "model.scheduler=null", "model.route_fraction=0.5").train()
    fit_synthetic(resumed, tmp_path, 4, RandomStateResume(), ckpt_path=tmp_path / "whole" / "epoch=1.ckpt")
    for (name, a), b in zip(model.state_dict().items(), resumed.state_dict().values()):
        assert torch.equal(a, b), name


def test_a_restart_needs_an_epoch_after_the_route_epochs(tmp_path: Path) -> None:
    model = build(RESTART, "model.scheduler=null", "model.route_fraction=0.9").train()
    with pytest.raises(ValueError, match="no epoch for the restarted training"):
        fit_synthetic(model, tmp_path, 1)


FOLDS = "arch=slots_inner_two_folds_attention"


def test_two_folds_deal_every_sentence_into_halves_whose_words_the_other_half_says() -> None:
    parts = partition_sentences(TRAINED, 2, torch.Generator().manual_seed(0))
    assert [len(p) for p in parts] == [6, 6] and parts[0] | parts[1] == set(TRAINED) and not parts[0] & parts[1]
    for part, other in (parts, parts[::-1]):
        for sentence in part:
            for k, word in enumerate(sentence):
                assert any(s[k] == word for s in other), (sentence, SLOTS[k])
    assert parts == partition_sentences(TRAINED, 2, torch.Generator().manual_seed(0))
    # a sentence with a word no other says stays out of every part (it is always trained on)
    lonely = (WORD_ID["pushed left"], WORD_ID["green"], WORD_ID["banana"])  # no other sentence says green
    parts = partition_sentences([*TRAINED, lonely], 2, torch.Generator().manual_seed(0))
    assert parts and lonely not in parts[0] | parts[1] and parts[0] | parts[1] == set(TRAINED)
    assert partition_sentences(TRAINED[:3], 2, torch.Generator().manual_seed(0)) == []  # no deal can work
    with pytest.raises(InstantiationException, match="needs restart=true"):
        build(FOLDS, "model.restart=false")


class RecordRounds(L.Callback):
    """At the first step of each round after the first and of the final training: whether the
    parameters are the fit's initial ones, the optimizer a new one, and which sentences are held out."""

    def __init__(self) -> None:
        self.initial: dict[str, torch.Tensor] = {}
        self.optimizer: object = None
        self.starts: dict[int, tuple[bool, bool, frozenset]] = {}

    def on_fit_start(self, trainer: L.Trainer, model: InnerHeldOutRouting) -> None:
        self.initial = {n: p.detach().clone() for n, p in model.named_parameters()}

    def on_train_batch_start(self, trainer: L.Trainer, model: InnerHeldOutRouting, batch: object, batch_idx: int) -> None:
        if batch_idx == 0:
            if trainer.current_epoch % model.round_epochs == 0 and 0 < trainer.current_epoch <= model.route_epochs:
                same = all(torch.equal(p, self.initial[n]) for n, p in model.named_parameters())
                self.starts[trainer.current_epoch] = (same, trainer.optimizers[0] is not self.optimizer,
                                                      frozenset(model.held_out))
            self.optimizer = trainer.optimizers[0]


@pytest.mark.long
def test_two_folds_score_every_sentence_in_rounds_from_the_initial_parameters_and_resume_exactly(
        tmp_path: Path) -> None:
    L.seed_everything(0)
    model = build(FOLDS, "model.scheduler=null", "model.route_fraction=0.5").train()
    record = RecordRounds()
    every_epoch = ModelCheckpoint(dirpath=tmp_path / "whole", filename="{epoch}", save_top_k=-1)
    fit_synthetic(model, tmp_path, 8, record, every_epoch, RandomStateResume())
    assert (model.round_epochs, model.route_epochs) == (2, 4)
    first, second = model.held_out_sets
    assert record.starts[2] == (True, True, frozenset(second)) and record.starts[4][:2] == (True, True)
    assert sorted(model.choices()["held_out"]) == sorted(model.choices()["held_out_folds"][0]
                                                         + model.choices()["held_out_folds"][1])
    assert len(model.choices()["held_out"]) == len(TRAINED)  # every training sentence scored once
    kept = {slot: model.route_names()[int(model.kept[k])] for k, slot in enumerate(SLOTS)}
    assert "vision" not in kept["action"].split("+"), kept
    L.seed_everything(1)
    resumed = build(FOLDS, "model.scheduler=null", "model.route_fraction=0.5").train()
    fit_synthetic(resumed, tmp_path, 8, RandomStateResume(), ckpt_path=tmp_path / "whole" / "epoch=1.ckpt")
    assert resumed.choices() == model.choices()  # the first round's scores travelled with the checkpoint
    for (name, a), b in zip(model.state_dict().items(), resumed.state_dict().values()):
        assert torch.equal(a, b), name


VETO = "arch=slots_inner_covering_restart_veto_attention"


def test_the_validation_veto_keeps_a_slot_from_a_route_that_cannot_name_trained_combinations() -> None:
    """V1-C1-O9-notX-A4, seed 2: the held-out sentences preferred the joints for the object, whose
    validation words the joints could not name; the veto keeps vision there and the joints for an
    action they name as well as vision does."""
    model = build(VETO).train()
    assert model.validation_margin == pytest.approx(0.6931)
    names = model.route_names()
    held_out = {"action": {"vision+joints": -0.9, "joints": -0.2, "vision": -0.9},
                "colour": {"vision+joints": -0.2, "joints": -1.1, "vision": -0.2},
                "object": {"vision+joints": -1.3, "joints": -1.0, "vision": -1.3}}
    validation = {"action": {"vision+joints": -0.05, "joints": -0.1, "vision": -0.05},
                  "colour": {"vision+joints": -0.01, "joints": -2.0, "vision": -0.01},
                  "object": {"vision+joints": -0.1, "joints": -1.5, "vision": -0.02}}

    def choose(margin: float | None) -> dict[str, str]:
        model.validation_margin = margin
        for scores, frames, per_frame in ((model._scores, model._frames, held_out),
                                          (model._val_scores, model._val_frames, validation)):
            frames[:] = 10.0
            scores[:] = torch.tensor([[10.0 * per_frame[slot][n] for n in names] for slot in SLOTS])
        model.choose_routes()
        return {slot: names[int(model.kept[k])] for k, slot in enumerate(SLOTS)}

    assert choose(None) == {"action": "joints", "colour": "vision+joints", "object": "joints"}
    assert choose(0.6931) == {"action": "joints", "colour": "vision+joints", "object": "vision+joints"}
    assert model.choices()["validation_scores"]["object"]["joints"] == pytest.approx(-1.5)
    assert choose(0.0) == {"action": "vision+joints", "colour": "vision+joints", "object": "vision"}
    assert model._val_frames.sum() == 0 and model._val_scores.abs().sum() == 0  # ready for another fit
    model._frames[:] = 10.0
    with pytest.raises(RuntimeError, match="run validation in that epoch"):
        model.validation_margin = 0.5
        model.choose_routes()
    with pytest.raises(InstantiationException, match="validation_margin=-1.0"):
        build(VETO, "model.validation_margin=-1.0")


class SyntheticWithValidation(SyntheticSentences):
    """The synthetic episodes, validated on themselves (trained combinations, as the study's val)."""

    def val_dataloader(self) -> DataLoader:
        return DataLoader(self.dataset("val"), batch_size=8, collate_fn=collate_trimmed)


@pytest.mark.long
def test_a_veto_that_vetoes_nothing_trains_the_same_network_as_no_veto(tmp_path: Path) -> None:
    """The validation episodes are scored in eval mode and draw nothing: where the veto leaves
    every route, the network is bit for bit the one without it, and its evidence is recorded."""
    fitted = {}
    for margin in ("null", "1.0e9"):
        L.seed_everything(0)
        model = build(VETO, "model.scheduler=null", "model.route_fraction=0.5",
                      f"model.validation_margin={margin}").train()
        trainer = L.Trainer(max_epochs=4, logger=False, enable_checkpointing=False, enable_progress_bar=False,
                            enable_model_summary=False, default_root_dir=tmp_path / margin)
        trainer.fit(model, datamodule=SyntheticWithValidation(model, repeats=2))
        fitted[margin] = model
    assert "validation_scores" not in fitted["null"].choices()
    evidence = fitted["1.0e9"].choices()["validation_scores"]
    assert set(evidence) == set(SLOTS) and all(v < 0 for slot in evidence.values() for v in slot.values())
    assert fitted["1.0e9"].choices()["routes"] == fitted["null"].choices()["routes"]
    for (name, a), b in zip(fitted["null"].state_dict().items(), fitted["1.0e9"].state_dict().values()):
        assert torch.equal(a, b), name


REFIT = "arch=slots_inner_covering_restart_refit_attention"


def test_a_slot_that_does_not_fit_its_training_words_reads_its_next_route() -> None:
    """V1-C1-O9-notX-A4, seed 2: through the joints the object slot named too few of its own
    training words; the fit check gives it the next route by the held-out sentences (the widest
    on a tie), keeps the slots that fit, and records both."""
    model = build(REFIT).train()
    assert (model.refit_below, model.refit_after) == (0.8, 0.5)
    names = model.route_names()
    model.route_scores = {"action": {"vision+joints": -0.9, "joints": -0.2, "vision": -0.9},
                          "colour": {"vision+joints": -0.2, "joints": -1.1, "vision": -0.2},
                          "object": {"vision+joints": -1.3, "joints": -1.0, "vision": -1.3}}
    model.kept[:] = torch.tensor([names.index("joints"), names.index("vision+joints"), names.index("joints")])
    model._fit_said[:] = 100.0
    model._fit_named[:] = torch.tensor([100.0, 97.0, 60.0])
    model.check_fit()
    assert {slot: names[int(model.kept[k])] for k, slot in enumerate(SLOTS)} == \
        {"action": "joints", "colour": "vision+joints", "object": "vision+joints"}
    assert model.refitted == {"object": ["joints", "vision+joints"]}
    assert model.choices()["fit"] == pytest.approx({"action": 1.0, "colour": 0.97, "object": 0.6})
    assert model._fit_said.sum() == 0 and bool(model.vetoed[2, names.index("joints")])
    with pytest.raises(InstantiationException, match="needs an accuracy in"):
        build(REFIT, "model.restart=false")


def fitted_synthetic(root: Path, epochs: int, *overrides: str, callbacks: tuple[L.Callback, ...] = ()
                     ) -> InnerHeldOutRouting:
    L.seed_everything(0)
    model = build(REFIT, "model.scheduler=null", *overrides).train()
    fit_synthetic(model, root, epochs, *callbacks)
    return model


@pytest.mark.long
def test_the_fit_check_starts_a_slot_that_does_not_fit_again_and_changes_nothing_where_all_fit(tmp_path: Path) -> None:
    """Over 20 epochs (routes chosen after 4, the check after 8 more): with a bound no slot misses
    the network is bit for bit the one without the check. Over 12 (3 route epochs, the check at
    the end of epoch 7) with a bound every slot misses, each gives up its route and epoch 8 starts
    from the initial parameters with a new optimizer."""
    schedule = ("model.route_fraction=0.2", "model.refit_after=0.5")
    plain = fitted_synthetic(tmp_path / "plain", 20, *schedule, "model.refit_below=null")
    fitting = fitted_synthetic(tmp_path / "fitting", 20, *schedule, "model.refit_below=1.0e-9")
    assert fitting.check_epoch == 11 and fitting.refitted == {} and min(fitting.fit.values()) > 0
    for (name, a), b in zip(plain.state_dict().items(), fitting.state_dict().values()):
        assert torch.equal(a, b), name
    record = RecordEpochStart(8)
    model = fitted_synthetic(tmp_path / "refit", 12, "model.route_fraction=0.25", "model.refit_after=0.5",
                             "model.refit_below=1.0", callbacks=(record,))
    assert model.check_epoch == 7 and model.refitted
    assert set(model.refitted) == {s for s in SLOTS if model.fit[s] < 1.0}
    for slot, (old, new) in model.refitted.items():
        assert old != new and model.choices()["routes"][slot] == new
    assert record.same_as_initial and record.new_optimizer


@pytest.mark.long
def test_a_run_resumed_after_its_fit_check_ends_where_an_uninterrupted_one_does(tmp_path: Path) -> None:
    """The check's verdict, the vetoed routes and the initial parameters travel with the
    checkpoint of the check's epoch: resumed from it, the refit starts as it would have."""
    schedule = ("model.route_fraction=0.25", "model.refit_after=0.5", "model.refit_below=1.0")
    every_epoch = ModelCheckpoint(dirpath=tmp_path / "whole", filename="{epoch}", save_top_k=-1)
    whole = fitted_synthetic(tmp_path, 12, *schedule, callbacks=(every_epoch, RandomStateResume()))
    assert whole.refitted
    L.seed_everything(1)  # the resumed run's states come from the checkpoint, not from here
    resumed = build(REFIT, "model.scheduler=null", *schedule).train()
    fit_synthetic(resumed, tmp_path, 12, RandomStateResume(), ckpt_path=tmp_path / "whole" / "epoch=7.ckpt")
    assert resumed.choices() == whole.choices()
    for (name, a), b in zip(whole.state_dict().items(), resumed.state_dict().values()):
        assert torch.equal(a, b), name


class RecordEpochStart(L.Callback):
    """Whether the first step of ``epoch`` starts from the fit's initial parameters with a new optimizer."""

    def __init__(self, epoch: int) -> None:
        self.epoch, self.initial, self.optimizer = epoch, {}, None
        self.same_as_initial = self.new_optimizer = False

    def on_fit_start(self, trainer: L.Trainer, model: InnerHeldOutRouting) -> None:
        self.initial = {n: p.detach().clone() for n, p in model.named_parameters()}

    def on_train_batch_start(self, trainer: L.Trainer, model: InnerHeldOutRouting, batch: object, batch_idx: int) -> None:
        if batch_idx == 0 and trainer.current_epoch == self.epoch:
            self.same_as_initial = all(torch.equal(p, self.initial[n]) for n, p in model.named_parameters())
            self.new_optimizer = trainer.optimizers[0] is not self.optimizer
        self.optimizer = trainer.optimizers[0]

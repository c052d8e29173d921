"""InnerHeldOutRouting (arch=slots_inner_held_out_attention): it holds out sentences of its own
training set that are new combinations of heard words, its gates learn from those sentences
only and its cores from the others only, and after the route epochs each slot reads one route."""

from __future__ import annotations

import itertools
from pathlib import Path

import lightning as L
import pytest
import torch
from hydra.errors import InstantiationException
from tensordict import TensorDict
from torch.utils.data import DataLoader

from mmlang.data.datamodule import EpisodeDataset, collate_trimmed
from mmlang.keys import INTERACTION, JOINTS, LENGTH, MASK, WORD
from mmlang.language import NA, SLOTS, WORD_ID
from mmlang.models import InnerHeldOutRouting
from mmlang.models.inner_held_out import hold_out_sentences, sentences_of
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


def two_sentence_batch(model: InnerHeldOutRouting) -> tuple[dict, tuple, tuple]:
    """Four episodes: two say ``pushed left yellow banana``'s sentence, two say it of the football."""
    batch = fabricated_batch(model, batch_size=4)
    words = batch[WORD]
    words[2:][words[2:] == WORD_ID["banana"]] = WORD_ID["football"]
    first, second = (tuple(s) for s in sentences_of(words, batch["mask"])[[0, 2]].tolist())
    assert first != second
    return batch, first, second


@pytest.mark.parametrize("held_out", ["none", "one", "all"])
def test_the_gates_learn_from_held_out_sentences_and_the_cores_from_the_others(held_out: str) -> None:
    torch.manual_seed(0)
    model = build(ARCH).train()
    assert isinstance(model, InnerHeldOutRouting) and model.penalty() is None
    batch, first, second = two_sentence_batch(model)
    model.route_epochs = 1  # epoch 0 chooses routes
    model.held_out = {"none": set(), "one": {first}, "all": {first, second}}[held_out]
    model.training_step(batch, 0).backward()
    gate_grad = model.gates.log_alpha.grad
    core_grads = [p.grad for core in model.slot_cores for p in core.parameters()]
    assert (gate_grad is not None and bool(gate_grad.abs().sum() > 0)) == (held_out != "none")
    assert any(g is not None and bool(g.abs().sum() > 0) for g in core_grads) == (held_out != "all")
    if held_out == "one":  # the cores' episodes read a route each: every slot reads at least one modality
        gates = model.readable_internals()["gates"]
        assert gates.shape == (2, len(SLOTS), len(model.gated)) and bool((gates.sum(dim=-1) >= 1).all())


def test_after_the_route_epochs_each_slot_reads_its_most_probable_route() -> None:
    model = build(ARCH).train()
    vision, joints = model.gated.index("vision"), model.gated.index("joints")
    with torch.no_grad():
        model.gates.log_alpha[:, vision] = torch.tensor([-2.0, 2.0, 2.0])  # action: vision closed
        model.gates.log_alpha[:, joints] = torch.tensor([2.0, -2.0, 2.0])  # colour: joints closed
    weights = model.route_log_weights().exp()
    torch.testing.assert_close(weights.sum(dim=-1), torch.ones(len(SLOTS)))
    expected = {"action": {"vision": 0.0, "joints": 1.0}, "colour": {"vision": 1.0, "joints": 0.0},
                "object": {"vision": 1.0, "joints": 1.0}}
    assert not model.choosing_routes  # route_epochs is 0 outside a fit: the kept routes
    gates = model.gate_values()
    for k, slot in enumerate(SLOTS):
        assert {n: float(gates[k, m]) for m, n in enumerate(model.gated)} == expected[slot]
    fixed = build(ARCH, "+model.prior.action=[joints]")  # a named slot has its route only
    only_joints = [float(r[vision] == 0 and r[joints] == 1) for r in fixed.routes.tolist()]
    assert fixed.route_log_weights().exp()[0].tolist() == only_joints
    with pytest.raises(InstantiationException, match="penalty_weight=0.01"):
        build(ARCH, "model.penalty_weight=0.01")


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
def test_trained_on_synthetic_episodes_each_slot_moves_to_the_route_that_composes(tmp_path: Path) -> None:
    L.seed_everything(0)
    model = build("model=slots_inner_held_out", "model.scheduler=null").train()  # no validation here
    trainer = L.Trainer(max_epochs=20, logger=False, enable_checkpointing=False, enable_progress_bar=False,
                        enable_model_summary=False, default_root_dir=tmp_path, limit_val_batches=0)
    trainer.fit(model, datamodule=SyntheticSentences(model))
    assert model.route_epochs == 10 and len(model.held_out) == 3
    names = ["+".join(n for n, g in zip(model.gated, route) if g) for route in model.routes.tolist()]
    start, end = (dict(zip(SLOTS, (dict(zip(names, row)) for row in m.route_log_weights().exp().tolist())))
                  for m in (build("model=slots_inner_held_out"), model))
    # the action moves to the joints, away from vision alone; colour and object the other way
    assert end["action"]["joints"] > 2 * start["action"]["joints"] and end["action"]["vision"] < start["action"]["vision"]
    for slot in ("colour", "object"):
        assert end[slot]["vision"] > start[slot]["vision"] and end[slot]["joints"] < start[slot]["joints"], end

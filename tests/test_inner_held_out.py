"""InnerHeldOutRouting (arch=slots_inner_held_out_attention): it holds out sentences of its own
training set that are new combinations of heard words, its gates learn from those sentences
only and its cores from the others only, and after the route epochs each slot reads one route."""

from __future__ import annotations

import itertools

import pytest
import torch
from hydra.errors import InstantiationException

from mmlang.keys import WORD
from mmlang.language import SLOTS, WORD_ID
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

"""The core contract (mmlang/models/cores.py) for every core of the config group conf/model/core/
(a new YAML there is covered without touching this file) and for the README's plug-in core:
stepping equals the whole sequence, the state carries a sequence on and keeps the batch's
sequences apart, gradients reach every parameter, and ``model/core=<name>`` builds the fusion
network around it."""

from __future__ import annotations

from collections.abc import Callable

import pytest
import torch
from hydra.utils import get_class, instantiate
from omegaconf import OmegaConf

from helpers import CONF, PLUGINS, composed
from mmlang.keys import JOINTS, MASK, WORD
from mmlang.models import RecurrentCore

GROUP = sorted((CONF / "model" / "core").glob("*.yaml"))
#: Each core's overrides of the training config: the group's, and the plug-in by ``_target_``.
CORES = {p.stem: [f"model/core={p.stem}"] for p in GROUP} | {
    "plugin_feedforward": ["model.core._target_=feedforward_core.FeedForwardCore"]}
#: Cores that bound a sequence's length.
LIMITED = [p.stem for p in GROUP if "max_frames" in OmegaConf.load(p)]
IN_FEATURES, BATCH, FRAMES = 10, 2, 12

CoreFactory = Callable[..., RecurrentCore]


@pytest.fixture(scope="module", params=list(CORES))
def make_core(request: pytest.FixtureRequest) -> CoreFactory:
    """The core's config, instantiated as the fusion network gets it (a partial of in_features)."""
    with pytest.MonkeyPatch.context() as patch:
        patch.syspath_prepend(str(PLUGINS))
        return instantiate(composed(*CORES[request.param]).model.core)


def _steps(core: RecurrentCore, x: torch.Tensor, sizes: list[int], state: object = None) -> tuple[torch.Tensor, object]:
    """``core`` over ``x`` in consecutive calls of ``sizes`` frames each, chaining the state."""
    outputs = []
    for chunk in x.split(sizes, dim=1):
        y, state = core(chunk, state)
        outputs.append(y)
    return torch.cat(outputs, dim=1), state


@pytest.mark.long
@torch.no_grad()
def test_steps_and_chunks_equal_the_whole_sequence(make_core: CoreFactory) -> None:
    core = make_core(in_features=IN_FEATURES).eval()
    x = torch.randn(BATCH, FRAMES, IN_FEATURES)
    whole, _ = core(x)
    assert core.in_features == IN_FEATURES and whole.shape == (BATCH, FRAMES, core.out_features)
    for sizes in ([1] * FRAMES, [5] + [1] * (FRAMES - 5), [4, 1, 5, 2]):
        assert torch.allclose(_steps(core, x, sizes)[0], whole, atol=1e-5), sizes


@pytest.mark.long
@torch.no_grad()
def test_state_continues_a_sequence_and_keeps_sequences_apart(make_core: CoreFactory) -> None:
    core = make_core(in_features=IN_FEATURES).eval()
    x = torch.randn(BATCH, FRAMES, IN_FEATURES)
    whole, _ = core(x)
    _, state = core(x[:, :7])
    # fed back twice: a call must not change the state it was given
    for _ in range(2):
        assert torch.allclose(_steps(core, x[:, 7:], [1] * (FRAMES - 7), state)[0], whole[:, 7:], atol=1e-5)
    stepped, _ = _steps(core, x, [1] * FRAMES)
    for i in range(BATCH):  # each sequence of the batch stepped alone gives what it gave in the batch
        assert torch.allclose(_steps(core, x[i : i + 1], [1] * FRAMES)[0], stepped[i : i + 1], atol=1e-5)


def test_gradients_reach_every_parameter(make_core: CoreFactory) -> None:
    """A random weighting of the outputs, not their plain sum: a final layer norm's outputs sum
    to a constant, which would hide every parameter below it."""
    core = make_core(in_features=IN_FEATURES).train()
    y, _ = core(torch.randn(BATCH, FRAMES, IN_FEATURES))
    (y * torch.randn_like(y)).sum().backward()
    missing = [n for n, p in core.named_parameters() if p.grad is None or not p.grad.any()]
    assert not missing, f"no gradient reaches {missing}"


@pytest.mark.parametrize("name", LIMITED)
@torch.no_grad()
def test_too_long_sequences_are_refused(name: str) -> None:
    cfg = composed(f"model/core={name}").model.core
    core = instantiate(cfg)(in_features=IN_FEATURES).eval()
    x = torch.randn(1, cfg.max_frames + 1, IN_FEATURES)
    _, state = core(x[:, :-1])  # max_frames itself is allowed
    with pytest.raises(ValueError, match=f"max_frames={cfg.max_frames}"):
        core(x)
    with pytest.raises(ValueError, match="max_frames"):  # the cached frames count
        core(x[:, -1:], state)


@pytest.mark.long
@pytest.mark.parametrize("name", [p.stem for p in GROUP])
@torch.no_grad()
def test_core_group_swaps_the_fusion_networks_core(name: str) -> None:
    """``model/core=<name>`` through train.py's config: the fusion network gets that core, and
    free-running (the core stepped frame by frame) gives what teacher forcing the network's own
    words gives."""
    cfg = composed(f"model/core={name}", "~model.encoders.vision").model  # joints and words: fast
    model = instantiate(cfg).eval()
    assert type(model.core) is get_class(cfg.core._target_)
    assert model.core.in_features == 6 + 24 and model.head.in_features == model.core.out_features
    batch = {JOINTS: 90 * torch.randn(BATCH, FRAMES, 6), WORD: torch.zeros(BATCH, FRAMES, dtype=torch.long),
             MASK: torch.ones(BATCH, FRAMES, dtype=torch.bool)}
    free = model(batch, "free_running")
    forced = model({**batch, WORD: free.argmax(dim=-1)}, "teacher_forced")
    assert torch.allclose(free, forced, atol=1e-5)


def test_default_core_is_the_study_lstm_and_takes_overrides() -> None:
    assert OmegaConf.to_container(composed().model.core) == OmegaConf.to_container(OmegaConf.load(CONF / "model/core/lstm.yaml"))
    assert composed("model.core.hidden_size=128").model.core.hidden_size == 128

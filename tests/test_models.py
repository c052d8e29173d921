"""Encoders, curriculum, language modes, Hydra configs and a real tiny training of the fusion network."""

from __future__ import annotations

from functools import partial

import lightning as L
import pytest
import torch
from hydra.errors import InstantiationException
from hydra.utils import instantiate
from tensordict import TensorDict
from torch import nn
from torch.nn import functional as F
from torch.utils.data import BatchSampler, DataLoader, RandomSampler, SequentialSampler

from mmlang.language import NA, SLOT_OF_WORD, SLOTS, WORD_ID
from mmlang.metrics import decode_sentences, sentence_match
from helpers import PLUGINS, composed, config_arguments
from test_architectures import fabricated_batch
from mmlang.models import FusionNetwork, LSTMCore, ModalityDropout, SlotCurriculum, mask_words
from mmlang.models.curriculum import MASK_NEURON_INDEX, MASK_NEURON_SLOTS
from mmlang.models.encoders import (
    ConvEncoder,
    FrozenVisionEncoder,
    JointEncoder,
    LanguageEncoder,
)
from mmlang.models.encoders.vision import random_shift

ACTIONS = (WORD_ID["pushed left"], WORD_ID["pushed right"])
COLOURS = {WORD_ID["red"]: (240, 20, 20), WORD_ID["green"]: (20, 240, 20), WORD_ID["blue"]: (20, 20, 240)}
OBJECTS = (WORD_ID["banana"], WORD_ID["ring"])


def synthetic_data(n: int, seed: int = 0, frames: int = 10, size: tuple[int, int] = (16, 16)) -> TensorDict:
    """Learnable interactions: the joint trajectory gives action (j1) and object (j2), the
    pixels' colour the colour word; 3-4 motion frames, then 2 frames per word, then padding."""
    g = torch.Generator().manual_seed(seed)
    data = TensorDict(
        pixels=torch.zeros(n, frames, *size, 3, dtype=torch.uint8),
        joints=torch.zeros(n, frames, 6),
        word=torch.full((n, frames), NA),
        mask=torch.zeros(n, frames, dtype=torch.bool),
        interaction=torch.zeros(n, 3, dtype=torch.long),
        batch_size=[n],
    )
    colours = list(COLOURS)
    for i in range(n):
        a, c, o = (int(torch.randint(k, (1,), generator=g)) for k in (2, 3, 2))
        sentence = (ACTIONS[a], colours[c], OBJECTS[o])
        motion = int(torch.randint(3, 5, (1,), generator=g))
        length = motion + 6
        steps = torch.arange(1, length + 1).clamp(max=motion).float()
        data["joints"][i, :length, 0] = (1 if a else -1) * 20 * steps
        data["joints"][i, :length, 1] = (1 if o else -1) * 15 * steps
        noise = torch.randint(0, 30, (length, *size, 3), generator=g)
        data["pixels"][i, :length] = (torch.tensor(COLOURS[colours[c]]) + noise - 15).clamp(0, 255).to(torch.uint8)
        data["word"][i, motion:length] = torch.tensor(sentence).repeat_interleave(2)
        data["mask"][i, :length] = True
        data["interaction"][i] = torch.tensor(sentence)
    return data


def loader(data: TensorDict, batch_size: int = 32, shuffle: bool = False) -> DataLoader:
    sampler = (RandomSampler if shuffle else SequentialSampler)(range(len(data)))
    return DataLoader(data, sampler=BatchSampler(sampler, batch_size, drop_last=False), batch_size=None, collate_fn=lambda b: b)


def encoders(joints: bool = True, dropout: float = 0.0) -> dict[str, nn.Module]:
    out = {"vision": conv_encoder(channels=(8, 16), pool_size=(2, 2), dropout=dropout)}
    if joints:
        out["joints"] = JointEncoder()
    out["language"] = LanguageEncoder()
    return out


def small_model(**kwargs) -> FusionNetwork:
    kwargs.setdefault("encoders", encoders())
    kwargs.setdefault("core", partial(LSTMCore, hidden_size=32, num_layers=1, dropout=0.0))
    return FusionNetwork(**{**config_arguments("model", "arch=lstm", without=("encoders", "core")), **kwargs})


def conv_encoder(**changes) -> ConvEncoder:
    """The conv encoder of ``model/encoders/vision=conv``, but for ``changes``."""
    return ConvEncoder(**{**config_arguments("model.encoders.vision", "model/encoders/vision=conv"), **changes})


def curriculum(seed: int) -> SlotCurriculum:
    """The configured curriculum (the study's 15/45/40 %), with its own seed."""
    return SlotCurriculum(**{**config_arguments("model.curriculum"), "seed": seed})


class TinyData(L.LightningDataModule):
    """Named test sets, the way the project's DataModule provides them."""

    test_set_names = ["test_a", "test_b"]

    def __init__(self) -> None:
        super().__init__()
        self.train, self.val = synthetic_data(384, seed=1), synthetic_data(96, seed=2)
        self.tests = [synthetic_data(48, seed=3), synthetic_data(32, seed=4)]

    def train_dataloader(self) -> DataLoader:
        return loader(self.train, shuffle=True)

    def val_dataloader(self) -> DataLoader:
        return loader(self.val, batch_size=96)

    def test_dataloader(self) -> list[DataLoader]:
        return [loader(t) for t in self.tests]


# --------------------------------------------------------------------------- encoders


@pytest.mark.parametrize("size", [(72, 128), (32, 32), (16, 24)])
def test_conv_encoder_shapes(size: tuple[int, int]) -> None:
    encoder = conv_encoder()
    assert encoder.in_keys == ("pixels",) and encoder.out_features == 32
    assert encoder(torch.zeros(2, 3, *size, 3, dtype=torch.uint8)).shape == (2, 3, 32)


def test_random_shift_moves_whole_episodes_within_bounds() -> None:
    """Each episode moves by one offset of at most max_shift pixels; nothing else changes."""
    frames = torch.zeros(4, 3, 1, 20, 20)
    frames[:, :, :, 10, 10] = 1.0  # one bright pixel, in every frame
    for _ in range(5):
        shifted = random_shift(frames, 3)
        for episode in shifted:
            spots = [tuple(torch.nonzero(frame[0]).squeeze(0).tolist()) for frame in episode]
            assert len(set(spots)) == 1  # same offset for every frame of the episode
            assert all(abs(v - 10) <= 3 for v in spots[0])
    with pytest.raises(ValueError, match="max_shift"):
        conv_encoder(max_shift=-1)


def test_conv_encoder_shifts_only_in_training() -> None:
    encoder = conv_encoder(max_shift=4, dropout=0.0)
    pixels = torch.randint(0, 256, (2, 3, 24, 24, 3), dtype=torch.uint8)
    encoder.eval()
    assert torch.equal(encoder(pixels), encoder(pixels))
    encoder.train()
    assert not torch.allclose(encoder(pixels), encoder(pixels))


def test_joint_encoder_maps_joint_ranges_to_unit_interval() -> None:
    encoder = JointEncoder()
    assert encoder.in_keys == ("joints",) and encoder.out_features == 6
    low = torch.tensor([-180.0, -90, -90, -180, -90, -180])
    high = torch.tensor([180.0, 90, 135, 180, 90, 180])
    out = encoder(torch.stack([low, high]).view(1, 2, 6))
    assert out.shape == (1, 2, 6)
    assert torch.allclose(out[0, 0], -torch.ones(6)) and torch.allclose(out[0, 1], torch.ones(6))


def test_language_encoder_one_hot_and_mask_neurons() -> None:
    encoder = LanguageEncoder()
    assert encoder.out_features == 24
    slot_mask = torch.tensor([[[True, False, True]] * 2])  # action and object active
    out = encoder(torch.tensor([[WORD_ID["red"], -1]]), slot_mask)
    assert out.shape == (1, 2, 24)
    assert out[0, 0, :21].argmax() == WORD_ID["red"] and out[0, 0, :21].sum() == 1
    assert out[0, 1, :21].sum() == 0  # no word input at all
    assert MASK_NEURON_SLOTS == ("object", "colour", "action")
    assert out[0, 0, 21:].tolist() == [1.0, 0.0, 1.0]
    neurons = encoder(torch.zeros(1, 1, dtype=torch.long), torch.tensor([[[True, False, False]]]))[0, 0, 21:]
    assert neurons.tolist() == [0.0, 0.0, 1.0]  # the action slot is the last neuron
    assert [SLOTS[i] for i in MASK_NEURON_INDEX] == list(MASK_NEURON_SLOTS)


# --------------------------------------------------------------------------- curriculum


def test_curriculum_frequencies() -> None:
    n = 60_000
    mask = curriculum(seed=0).draw(n)
    counts = torch.bincount(mask.sum(dim=1), minlength=4).float() / n
    assert counts[0] == 0
    assert torch.allclose(counts[1:], torch.tensor([0.15, 0.45, 0.40]), atol=0.01)
    for k, p in ((1, 0.15), (2, 0.45)):  # within a size, every configuration equally often
        configs = mask[mask.sum(dim=1) == k].long() @ torch.tensor([1, 2, 4])
        shares = torch.bincount(configs, minlength=8).float()[configs.unique()] / n
        assert len(shares) == 3 and torch.allclose(shares, torch.full((3,), p / 3), atol=0.01)
    assert torch.equal(curriculum(seed=3).draw(50), curriculum(seed=3).draw(50))


def test_mask_words_silences_inactive_slots_on_all_frames() -> None:
    words = torch.tensor([[0, 3, 3, 3, 18, 18, 7, 7, 7]] * 3)
    slot_mask = torch.tensor([[True, False, True], [False, True, False], [True, True, True]])
    masked = mask_words(words, slot_mask)
    assert masked[0].tolist() == [0, 3, 3, 3, 0, 0, 7, 7, 7]
    assert masked[1].tolist() == [0, 0, 0, 0, 18, 18, 0, 0, 0]
    assert torch.equal(masked[2], words[2])


def test_teacher_forcing_feeds_previous_masked_word() -> None:
    """The language input at t is the masked target of t-1 (n/a at t = 0), on every frame."""
    model = small_model().eval()
    batch = synthetic_data(6)
    slot_mask = torch.tensor([[True, False, True], [False, True, False], [True, True, False]] * 2)
    seen = {}
    model.encoders["language"].register_forward_hook(lambda m, args, out: seen.update(word=args[0], slots=args[1]))
    model(batch, "teacher_forced", slot_mask)
    target = mask_words(batch["word"], slot_mask)
    assert (seen["word"][:, 0] == NA).all()
    assert torch.equal(seen["word"][:, 1:], target[:, :-1])
    assert torch.equal(seen["slots"], slot_mask.unsqueeze(1).expand_as(seen["slots"]))
    slot_of = torch.tensor(SLOT_OF_WORD)
    for i in range(len(batch)):  # an inactive slot's word never occurs, in input or target
        for s in (~slot_mask[i]).nonzero().flatten():
            assert not (slot_of[seen["word"][i]] == s).any() and not (slot_of[target[i]] == s).any()


@pytest.mark.filterwarnings("ignore:You are trying to `self.log")
def test_training_step_uses_the_curriculum_in_input_and_target() -> None:
    model = small_model().eval()  # no dropout: the step is deterministic
    batch = synthetic_data(6)
    slot_mask = torch.tensor([[False, True, False]] * 6)
    model.curriculum.draw = lambda n, device=None: slot_mask
    loss = model.training_step(batch, 0)
    logits = model(batch, "teacher_forced", slot_mask)
    mask = batch["mask"]
    assert torch.allclose(loss, F.cross_entropy(logits[mask], mask_words(batch["word"], slot_mask)[mask]))


# --------------------------------------------------------------------------- language modes


@pytest.mark.long
def test_free_running_never_reads_the_target_words() -> None:
    model = small_model().eval()
    batch = synthetic_data(8)
    pred = model.predict_sentences(batch)
    changed = batch.clone()
    changed["word"] = torch.randint(0, 21, changed["word"].shape)
    assert torch.equal(model.predict_sentences(changed), pred)
    without = {k: v for k, v in batch.items() if k != "word"}
    assert torch.equal(model.predict_sentences(without), pred)
    # teacher forcing does read the words: its logits move with them (argmax of an untrained
    # model may not, so the logits are compared)
    assert not torch.allclose(model(changed, "teacher_forced"), model(batch, "teacher_forced"))


def test_free_running_feeds_back_its_own_predictions() -> None:
    """Teacher-forcing the model's own free-running words reproduces its free-running logits:
    the fed-back word is the previous argmax and the step-wise core equals the whole-sequence one."""
    model = small_model().eval()
    batch = synthetic_data(8)
    with torch.no_grad():
        free = model(batch, "free_running")
        own = batch.clone()
        own["word"] = free.argmax(dim=-1)
        forced = model(own, "teacher_forced")
    assert torch.allclose(free, forced, atol=1e-5)


def test_no_language_gives_zero_word_input_and_mask_neurons() -> None:
    model = small_model().eval()
    seen = {}
    model.encoders["language"].register_forward_hook(lambda m, args, out: seen.update(out=out))
    model(synthetic_data(4), "no_language")
    assert (seen["out"][..., :21] == 0).all() and (seen["out"][..., 21:] == 1).all()
    with pytest.raises(ValueError, match="unknown language mode"):
        model(synthetic_data(2), "oracle")


# --------------------------------------------------------------------------- fusion and configs


def test_fusion_input_size_is_computed_from_the_encoders() -> None:
    assert small_model().in_features == 32 + 6 + 24
    no_joints = small_model(encoders=encoders(joints=False))
    assert no_joints.in_features == 32 + 24 and no_joints.core.lstm.input_size == 56
    assert no_joints.batch_keys == ["pixels", "word", "mask", "interaction"]


def test_the_default_is_spatial_attention_at_its_kept_rate_and_the_study_s_network_one_override_away() -> None:
    """``python train.py`` trains the comparison's pick (joint-queried attention over the grid
    cells, Adam 3e-3); ``arch=lstm`` gives the study's network back, at the YAML's 1e-3."""
    default = composed()
    assert default.arch.name == "spatial_attention" and default.model.optimizer.lr == 3e-3
    assert default.model.encoders.vision._target_ == "mmlang.models.encoders.SpatialAttentionEncoder"
    study = composed("arch=lstm")
    assert study.arch.name == "lstm" and study.model.optimizer.lr == 1e-3
    assert study.model.encoders.vision._target_ == "mmlang.models.encoders.FrozenVisionEncoder"
    assert study.model.encoders.vision.backbone == default.model.encoders.vision.backbone  # one feature cache
    for pinned in ("grid=small", "experiment=ablation_no_joints", "experiment=study"):
        assert composed(pinned).arch.name == "lstm", pinned


def test_hydra_config_composes_and_swaps_encoders() -> None:
    model = instantiate(composed("arch=lstm").model)
    assert list(model.encoders) == ["vision", "joints", "language"]
    assert isinstance(model.encoders["vision"], FrozenVisionEncoder)  # the study's network: EfficientNet-Lite0 pooled
    assert model.encoders["vision"].backbone.feature_size == 112 * (3 * 4 + 1)
    assert model.in_features == 62 and model.core.lstm.hidden_size == 256
    optimizers = model.configure_optimizers()
    assert optimizers["optimizer"].param_groups[0]["lr"] == 1e-3
    scheduler = optimizers["lr_scheduler"]
    assert scheduler["monitor"] == "val/free_running/sentence_acc"
    assert (scheduler["scheduler"].mode, scheduler["scheduler"].factor, scheduler["scheduler"].patience) == ("max", 0.1, 5)

    assert model.batch_keys == ["vision_features", "joints", "word", "mask", "interaction"]  # cached features
    assert list(model.cached_features()) == ["vision_features"]
    model = instantiate(composed("arch=lstm", "~model.encoders.joints", "model/encoders/vision=conv").model)
    assert list(model.encoders) == ["vision", "language"] and model.in_features == 56
    assert isinstance(model.encoders["vision"], ConvEncoder) and model.batch_keys == ["pixels", "word", "mask", "interaction"]
    assert model.cached_features() == {}


def test_custom_core_plugs_in_through_config(monkeypatch: pytest.MonkeyPatch) -> None:
    """The README's feed-forward core (experiments/plugins), built from the YAML's core settings."""
    monkeypatch.syspath_prepend(str(PLUGINS))
    core = instantiate(composed("model.core._target_=feedforward_core.FeedForwardCore", "model.core.hidden_size=16").model.core)
    model = small_model(core=core)
    assert type(model.core).__name__ == "FeedForwardCore" and model.head.in_features == 16
    before = [p.detach().clone() for p in model.core.parameters()]
    trainer = L.Trainer(fast_dev_run=1, accelerator="cpu", logger=False, enable_progress_bar=False, enable_model_summary=False)
    data = synthetic_data(8)
    trainer.fit(model, loader(data, 8), loader(data, 8))
    assert any(not torch.equal(a, b) for a, b in zip(before, model.core.parameters()))


@pytest.mark.long
def test_tiny_training_learns_the_sentences(seed: int = 0) -> None:
    """A real Lightning run on learnable synthetic interactions; then named test sets."""
    L.seed_everything(seed, verbose=False)
    model = small_model(
        core=partial(LSTMCore, hidden_size=64, num_layers=1, dropout=0.0),
        optimizer=partial(torch.optim.Adam, lr=1e-2),
        # Patience 5 would cut the rate while the tiny run's sentences are all still wrong.
        scheduler=partial(torch.optim.lr_scheduler.ReduceLROnPlateau, mode="max", factor=0.1, patience=20),
        test_modes=("free_running", "teacher_forced", "no_language"),
    )
    losses: list[float] = []

    class RecordLoss(L.Callback):
        def on_train_epoch_end(self, trainer: L.Trainer, pl_module: L.LightningModule) -> None:
            losses.append(float(trainer.callback_metrics["train/teacher_forced/loss_epoch"]))

    data = TinyData()
    trainer = L.Trainer(
        max_epochs=20,
        accelerator="cpu",
        logger=False,
        enable_checkpointing=False,
        enable_progress_bar=False,
        enable_model_summary=False,
        callbacks=[RecordLoss()],
    )
    trainer.fit(model, datamodule=data)
    assert losses[-1] < 0.5 * losses[0]
    val = model.results["val"]["free_running"]
    assert val["sentence_acc"] > 0.6, val  # chance: 1/12 sentences
    assert "val/free_running/sentence_acc" in trainer.callback_metrics

    results = trainer.test(model, datamodule=data, verbose=False)
    assert results[0]["test_a/free_running/sentence_acc"] > 0.6
    assert "test_b/no_language/sentence_acc" in results[1]
    assert "test_a/free_running/slot_acc/colour" in results[0]
    assert any(k.startswith("test_b/free_running/interaction_acc/") for k in results[1])
    detail = model.results["test_b"]["free_running"]
    assert detail["confusion"].shape == (21, 21) and detail["confusion"].sum() == data.tests[1]["mask"].sum()
    assert detail["n_sentences"] == 32

    pred = trainer.predict(model, loader(data.tests[0], 16))[0]
    target_words, _ = decode_sentences(data.tests[0]["word"][:16], data.tests[0]["mask"][:16])
    assert sentence_match(pred["words"], target_words).float().mean() > 0.6


def test_test_sets_need_names() -> None:
    model = small_model()
    trainer = L.Trainer(accelerator="cpu", logger=False, enable_progress_bar=False, enable_model_summary=False)
    data = synthetic_data(4)
    with pytest.raises(ValueError, match="test_set_names"):
        trainer.test(model, [loader(data), loader(data)], verbose=False)
    trainer.test(model, loader(data), verbose=False)
    assert set(model.results) == {"test"}


# --------------------------------------------------------------------------- modality dropout


def test_modality_dropout_drops_at_most_one_stream_per_episode_at_its_rates() -> None:
    dropout = ModalityDropout({"vision": 0.25, "joints": 0.1}, seed=0)
    keep = dropout.draw(40_000)
    assert set(keep) == {"vision", "joints"}
    assert abs(1 - keep["vision"].float().mean().item() - 0.25) < 0.01
    assert abs(1 - keep["joints"].float().mean().item() - 0.1) < 0.01
    assert not (~keep["vision"] & ~keep["joints"]).any()  # never both
    again = ModalityDropout({"vision": 0.25, "joints": 0.1}, seed=0)
    state = again.state_dict()
    first = again.draw(64)
    again.load_state_dict(state)  # a resumed run continues the same draws
    assert all(torch.equal(first[k], v) for k, v in again.draw(64).items())
    for probs in ({"vision": 0.6, "joints": 0.5}, {"vision": 1.0}, {}):
        with pytest.raises(ValueError, match="at most 1 in sum"):
            ModalityDropout(probs, seed=0)


def test_modality_dropout_zeroes_the_dropped_streams_in_training_and_evaluation_sees_both() -> None:
    model = instantiate(composed("arch=modality_dropout", "experiment=tiny").model, _convert_="all")
    batch = fabricated_batch(model, batch_size=16)
    seen: list[dict[str, torch.Tensor]] = []
    readout = model.readout
    model.readout = lambda encoded, state: (seen.append({k: v.detach() for k, v in encoded.items()}), readout(encoded, state))[1]
    model.modality_dropout = ModalityDropout({"vision": 0.4, "joints": 0.4}, seed=1)
    expected = ModalityDropout({"vision": 0.4, "joints": 0.4}, seed=1).draw(16)
    model.train()
    model.training_step(batch, 0)
    for name in ("vision", "joints"):
        zero = seen[-1][name].flatten(1).abs().sum(dim=1) == 0
        assert torch.equal(zero, ~expected[name]) and zero.any() and not zero.all()
    assert seen[-1]["language"].flatten(1).abs().sum(dim=1).gt(0).all()  # the words are never dropped
    checkpoint: dict = {}
    model.on_save_checkpoint(checkpoint)  # an exact resume continues the same draws
    following = model.modality_dropout.draw(16)
    model.on_load_checkpoint(checkpoint)
    assert all(torch.equal(following[k], v) for k, v in model.modality_dropout.draw(16).items())
    model.eval()
    model(batch)
    assert all(seen[-1][n].flatten(1).abs().sum(dim=1).gt(0).all() for n in ("vision", "joints"))
    cfg = composed("arch=modality_dropout", "experiment=tiny")
    cfg.model.modality_dropout.probs = {"language": 0.2}
    with pytest.raises(InstantiationException, match=r"modality_dropout names \['language'\]: choose among the model's perception"):
        instantiate(cfg.model, _convert_="all")

"""Datasets on disk: generation with real SAPIEN (tiny images), worker-independent bytes,
resuming, refusal of broken or mismatching data, and the DataModule's batches."""

from __future__ import annotations

import json
import pickle
import subprocess
import sys
from pathlib import Path

import pytest
import torch

from helpers import config_arguments
from mmlang.data import generate as generation
from mmlang.data.conditions import TEST_GENERALIZATION_V2, TRAIN, Condition, HeldOutLeakError
from mmlang.data.datamodule import StudyDataModule
from mmlang.data.storage import DATA_DIR, META_FILE, SPEC_FILE, DatasetError, SplitSpec, load_split, world_from_config
from mmlang.language import WORD_ID

TINY_WORLD = world_from_config(32, 18)
KEYS = ("pixels", "joints", "word", "mask", "interaction", "distractor", "length")


@pytest.fixture(scope="module")
def condition() -> Condition:
    return Condition(
        name="tiny_v2", actions=["pushed left", "pushed right", "picked up"], visible_objects=2,
        colours={"banana": ["yellow"], "football": ["white"], "bottle": ["brown"], "ring": ["red", "blue"]},
        held_out=[["pushed left", "yellow", "banana"], ["pushed left", "white", "football"]],
        constant=[["pushed right", "yellow", "banana"], ["pushed right", "white", "football"]],
    )


@pytest.fixture(scope="module")
def reference(condition: Condition, tmp_path_factory: pytest.TempPathFactory) -> tuple[SplitSpec, Path]:
    """An uninterrupted one-worker generation of 6 training episodes."""
    root = tmp_path_factory.mktemp("reference")
    spec = SplitSpec(condition, TRAIN, 6, seed=3, world=TINY_WORLD)
    generation.generate(spec, root, workers=1, progress=False)
    return spec, root


def _same(a, b) -> bool:
    return all(torch.equal(a[k], b[k]) for k in KEYS)


def test_generated_split_is_complete_balanced_and_leak_free(reference, condition: Condition) -> None:
    spec, root = reference
    td = load_split(spec, root)
    for words in condition.held_out:
        assert not (td["interaction"] == torch.tensor([WORD_ID[w] for w in words])).all(dim=1).any()
    assert td["done"].all() and (td["length"] > 15).all()
    assert (td["mask"].sum(1) == td["length"]).all()
    assert (td["distractor"][:, 1] != 0).all()  # V2: every episode has a distractor
    meta = json.loads((spec.directory(root) / META_FILE).read_text())
    counts = meta["counts"]
    assert sum(counts.values()) == 6 and max(counts.values()) - min(counts.values()) <= 1
    assert {"mmlang", "sapien"} <= set(meta["versions"]) and "renderer" in meta
    assert (spec.directory(root) / "card.md").read_text().startswith("# Dataset card")
    assert (spec.directory(root) / "samples.png").stat().st_size > 1000


@pytest.mark.long
def test_two_workers_write_the_same_bytes(reference, tmp_path: Path) -> None:
    spec, root = reference
    generation.generate(spec, tmp_path, workers=2, progress=False)
    assert _same(load_split(spec, root), load_split(spec, tmp_path))


def test_interrupted_generation_resumes_to_the_same_dataset(reference, tmp_path: Path,
                                                            monkeypatch: pytest.MonkeyPatch) -> None:
    spec, root = reference
    real_render, calls = generation._render, []

    def interrupted(task):
        if len(calls) == 3:
            raise KeyboardInterrupt  # what Ctrl-C raises mid-run
        calls.append(task.episode.index)
        return real_render(task)

    monkeypatch.setattr(generation, "_render", interrupted)
    with pytest.raises(KeyboardInterrupt):
        generation.generate(spec, tmp_path, workers=1, progress=False)
    with pytest.raises(DatasetError, match="incomplete"):
        load_split(spec, tmp_path)
    monkeypatch.setattr(generation, "_render", lambda task: calls.append(task.episode.index) or real_render(task))
    generation.generate(spec, tmp_path, workers=1, progress=False)
    assert len(calls) == 6  # 3 before the interruption, the other 3 after: nothing redone
    assert _same(load_split(spec, root), load_split(spec, tmp_path))


def test_corrupted_or_mismatching_data_is_refused(reference, tmp_path: Path) -> None:
    spec, root = reference
    import shutil

    copy = tmp_path / "copy"
    shutil.copytree(root, copy)
    path = spec.directory(copy)
    pixels = path / DATA_DIR / "pixels.memmap"
    raw = bytearray(pixels.read_bytes())
    raw[len(raw) // 3] ^= 0xFF
    pixels.write_bytes(bytes(raw))
    with pytest.raises(DatasetError, match="corrupted"):
        load_split(spec, copy)

    identity = json.loads((path / SPEC_FILE).read_text())
    identity["seed"] = 99
    (path / SPEC_FILE).write_text(json.dumps(identity))
    with pytest.raises(DatasetError, match="different spec"):
        load_split(spec, copy)

    (pixels).unlink()
    (path / SPEC_FILE).write_text(json.dumps(spec.identity(), sort_keys=True))
    with pytest.raises(DatasetError, match="cannot be read"):
        load_split(spec, copy)


@pytest.mark.parametrize("array", ["joints", "word", "mask", "interaction", "distractor", "length", "attempts"])
def test_a_flipped_bit_in_any_array_is_refused_naming_the_file(reference, tmp_path: Path, array: str) -> None:
    """Labels and lengths are under the checksum as much as pixels: one flipped bit of episode
    0's entry is refused on load (before any word id is read), naming the arrays' folder."""
    spec, root = reference
    import shutil

    copy = tmp_path / "copy"
    shutil.copytree(root, copy)
    file = spec.directory(copy) / DATA_DIR / f"{array}.memmap"
    raw = bytearray(file.read_bytes())
    raw[0] ^= 0x01
    file.write_bytes(bytes(raw))
    with pytest.raises(DatasetError, match=rf"episode 0 of .* is corrupted: its .*{array}.*checksum mismatch in "
                                           rf".*{DATA_DIR}\); delete .* and rerun generation"):
        load_split(spec, copy)


def test_a_dataset_of_an_older_format_is_told_to_regenerate(reference, tmp_path: Path) -> None:
    spec, root = reference
    import shutil

    copy = tmp_path / "copy"
    shutil.copytree(root, copy)
    spec_file = spec.directory(copy) / SPEC_FILE
    spec_file.write_text(json.dumps({**json.loads(spec_file.read_text()), "format": 5}))
    with pytest.raises(DatasetError, match="data format 5, written by an older mmlang.* rerun generation"):
        load_split(spec, copy)


def test_a_leaking_dataset_is_refused_on_load(reference, condition: Condition, tmp_path: Path) -> None:
    spec, root = reference
    import shutil

    shutil.copytree(root, tmp_path / "copy")
    td = load_split(spec, tmp_path / "copy", verify=False)
    td["interaction"][0] = torch.tensor([WORD_ID[w] for w in ("pushed left", "yellow", "banana")])
    with pytest.raises(HeldOutLeakError):
        load_split(spec, tmp_path / "copy", verify=False)


def test_not_enough_disk_is_refused_before_rendering(condition: Condition, tmp_path: Path) -> None:
    huge = SplitSpec(condition, TRAIN, 10**7, world=world_from_config(398, 224))
    with pytest.raises(DatasetError, match="GB but only"):
        generation.generate(huge, tmp_path, progress=False)
    assert not any(tmp_path.rglob("*.memmap"))


def test_impossible_requests_fail_before_rendering(condition: Condition) -> None:
    with pytest.raises(ValueError, match="at least 1"):
        SplitSpec(condition, TRAIN, 0)
    with pytest.raises(ValueError, match="unknown split 'training'"):
        SplitSpec(condition, "training", 4)


def test_datamodule_serves_padded_masked_batches(condition: Condition, tmp_path: Path) -> None:
    settings = config_arguments("data", without=("condition",))  # the YAML's, but for these:
    settings.update(episodes={"train": 4, "val": 2, "test": 2}, image={"width": 32, "height": 18}, root=tmp_path,
                    test_sets=[TEST_GENERALIZATION_V2], batch_size=3, samples_per_epoch=None, generation_workers=1)
    dm = StudyDataModule(condition, keys=["pixels", "joints"], **settings)
    dm.prepare_data()
    dm.setup("fit")
    batch = next(iter(dm.train_dataloader()))
    t = int(batch["length"].max())
    assert batch.batch_size == torch.Size([3])
    assert batch["pixels"].shape == (3, t, 18, 32, 3) and batch["pixels"].dtype == torch.uint8
    assert batch["joints"].shape == (3, t, 6) and batch["joints"].dtype == torch.float32
    assert batch["word"].shape == (3, t) and batch["word"].dtype == torch.int64
    assert batch["mask"].dtype == torch.bool and (batch["mask"].sum(1) == batch["length"]).all()
    assert (batch["word"][~batch["mask"]] == 0).all()
    names = dm.test_set_names
    assert names == ["train_final", "val_final", TEST_GENERALIZATION_V2] and len(dm.test_dataloader()) == 3
    test_batch = next(iter(dm.test_dataloader()[2]))
    held_out = {tuple(WORD_ID[w] for w in words) for words in condition.held_out}
    assert {tuple(i) for i in test_batch["interaction"].tolist()} <= held_out
    # the shared test set lives outside the condition's folder, for every condition to reuse
    assert dm.split_paths()[TEST_GENERALIZATION_V2].parent.name == "tests"


@pytest.mark.long
def test_the_data_layer_reads_datasets_without_starting_the_simulator(condition: Condition, tmp_path: Path) -> None:
    """eval.py, the DataModule and the model read finished datasets in a process that never
    imports SAPIEN (nor picks a Vulkan driver: the spec names the renderer of its pixels)."""
    spec = SplitSpec(condition, TRAIN, 2, world=TINY_WORLD)
    generation.generate(spec, tmp_path, progress=False)
    code = (
        "import pickle, sys\n"
        "import mmlang.data.datamodule, mmlang.models, mmlang.training\n"
        "from mmlang.data.storage import load_split\n"
        f"spec = pickle.loads(bytes.fromhex({pickle.dumps(spec).hex()!r}))\n"
        f"episodes = load_split(spec, {str(tmp_path)!r})\n"
        "assert int(episodes['length'].min()) > 0\n"
        "print(sorted(m for m in sys.modules if m.split('.')[0] == 'sapien' or m == 'mmlang.sim.engine'))\n"
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == "[]"


def test_data_made_by_one_renderer_are_read_by_naming_it_without_a_vulkan_probe(
        condition: Condition, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """``data.renderer`` names whose pixels to read (a kind or a full identity): the splits this
    machine made are found by kind, read without asking for this process's renderer (as on a
    GPU node reading a CPU machine's data), and a renderer with no data on disk is refused,
    naming the renderers that are there."""
    settings = config_arguments("data", without=("condition",))
    settings.update(episodes={"train": 2, "val": 1, "test": 1}, image={"width": 32, "height": 18}, root=tmp_path,
                    test_sets=[TEST_GENERALIZATION_V2], samples_per_epoch=None, generation_workers=1)
    made = StudyDataModule(condition, **settings)  # renderer: null, this machine's
    made.prepare_data()
    here = made.specs[TRAIN].renderer

    def no_probe() -> None:
        raise AssertionError("reading named data started the Vulkan probe")

    monkeypatch.setattr("mmlang.data.storage.renderer", no_probe)
    monkeypatch.setattr("mmlang.data.generate.renderer", no_probe)
    for named in (here.split(" ", 1)[0], here):
        read = StudyDataModule(condition, **{**settings, "renderer": named})
        assert read.split_paths() == made.split_paths()
        read.prepare_data()
        read.setup("fit")
        assert len(read.dataset(TRAIN)) == 2
    with pytest.raises(DatasetError, match=rf"data.renderer='nvidia': no train splits .* \(renderers there: {here}\)"):
        StudyDataModule(condition, **{**settings, "renderer": "nvidia"})


def test_a_learning_curve_trains_on_the_first_episodes_of_one_split(reference, condition: Condition,
                                                                      tmp_path: Path) -> None:
    """``data.train_first=n`` serves the first n episodes of the training split, byte for byte
    the split of n episodes generated on its own (the plan of n is the first n of a longer plan,
    each episode seeded by its index); a count beyond the split is refused before any work."""
    spec, root = reference
    settings = config_arguments("data", without=("condition",))
    settings.update(episodes={"train": 6, "val": 1, "test": 1}, image={"width": 32, "height": 18}, root=root,
                    seed=3, test_sets=[], generation_workers=1, train_first=3)
    dm = StudyDataModule(condition, keys=["pixels", "joints", "distractor"], **settings)
    dm.prepare_data()
    assert dm.split_paths()[TRAIN] == spec.directory(root)  # the 6-episode split, not one of its own
    served = dm.dataset(TRAIN).td
    alone = SplitSpec(condition, TRAIN, 3, seed=3, world=TINY_WORLD)
    generation.generate(alone, tmp_path, workers=1, progress=False)
    assert len(served) == 3 and _same(served, load_split(alone, tmp_path))
    assert len(dm.test_dataloader()[0].dataset) == 3  # train_final reports the 3 trained on
    with pytest.raises(ValueError, match=r"train_first=7 must be null or a number of episodes from 1 to the training split's 6"):
        StudyDataModule(condition, **{**settings, "train_first": 7})


def test_further_draws_of_the_test_sets_are_served_beside_them(condition: Condition, tmp_path: Path) -> None:
    """``data.more_test_seeds`` adds every test set drawn again with each seed, as
    ``<set>_draw<seed>``, while the sets themselves stay those of ``data.test_seed``."""
    settings = config_arguments("data", without=("condition",))
    settings.update(episodes={"train": 2, "val": 1, "test": 2}, image={"width": 32, "height": 18}, root=tmp_path,
                    seed=4, test_sets=[TEST_GENERALIZATION_V2], generation_workers=1, report_training_sets=False,
                    test_seed=0, more_test_seeds=[1])
    dm = StudyDataModule(condition, keys=["joints"], **settings)
    draw = f"{TEST_GENERALIZATION_V2}_draw1"
    assert dm.test_set_names == [TEST_GENERALIZATION_V2, draw]
    assert (dm.specs[TRAIN].seed, dm.specs[TEST_GENERALIZATION_V2].seed, dm.specs[draw].seed) == (4, 0, 1)
    assert dm.specs[draw].split == TEST_GENERALIZATION_V2 and dm.split_paths()[draw] != dm.split_paths()[TEST_GENERALIZATION_V2]
    plain = StudyDataModule(condition, **{**settings, "seed": 0, "test_seed": None, "more_test_seeds": []})
    assert plain.specs[TEST_GENERALIZATION_V2] == dm.specs[TEST_GENERALIZATION_V2]  # test_seed null: the data seed
    dm.prepare_data()
    loaders = dm.test_dataloader()
    first, again = (next(iter(loader)) for loader in loaders)
    assert len(loaders) == 2 and not torch.equal(first["joints"], again["joints"])  # other episodes
    with pytest.raises(ValueError, match=r"more_test_seeds=\[0\] must be distinct draws other than the test sets' own"):
        StudyDataModule(condition, **{**settings, "more_test_seeds": [0]})


def test_generating_beside_an_older_format_copy_says_it_can_go(reference, tmp_path: Path,
                                                                caplog: pytest.LogCaptureFixture) -> None:
    spec, root = reference
    import shutil

    older = spec.directory(tmp_path).with_name(f"{spec.split}-0ldf0rmat000")
    shutil.copytree(spec.directory(root), older)
    (older / SPEC_FILE).write_text(json.dumps({**spec.identity(), "format": 5}))
    with caplog.at_level("WARNING"):
        generation.generate(spec, tmp_path, workers=1, progress=False)
    assert f"{older} holds this split in an older data format" in caplog.text and f"delete {older}" in caplog.text

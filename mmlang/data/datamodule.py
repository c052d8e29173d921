"""The study's data as a LightningDataModule: training and validation of one condition and the
four shared test sets, generated on first use and served as padded, masked batches."""

from __future__ import annotations

import logging
import time
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path

import lightning as L
import torch
from tensordict import TensorDict
from torch.utils.data import DataLoader, Dataset, RandomSampler, Sampler

from mmlang.data.conditions import SPLITS, TEST_SPLITS, TRAIN, VAL, Condition, plan_split, test_draw_name
from mmlang.data.features import INFO_FILE, FeatureExtractor, cache_bytes, cache_directory, compute_features, with_features
from mmlang.data.generate import generate_splits
from mmlang.data.storage import SPEC_FILE, SplitSpec, load_split, rendered_by, require_pixels, world_from_config
from mmlang.data.pixels import drop_pixels, restore_command
from mmlang.files import anchored, human_bytes
from mmlang.keys import BATCH_KEYS, EPISODE_KEYS, LENGTH, PIXELS

log = logging.getLogger(__name__)


class EpisodeDataset(Dataset):
    """Episodes of one memory-mapped split; items are per-episode TensorDicts."""

    def __init__(self, td: TensorDict, keys: Sequence[str]) -> None:
        missing = [k for k in keys if k not in td.keys()]
        if missing:
            raise KeyError(f"dataset lacks keys {missing}; it has {sorted(td.keys())}")
        self.td = td.select(*keys)

    def __len__(self) -> int:
        return self.td.shape[0]

    def __getitem__(self, index: int) -> TensorDict:
        return self.td[index]

    def __getitems__(self, indices: list[int]) -> TensorDict:
        return self.td[torch.as_tensor(indices)]


def collate_trimmed(batch: TensorDict | list[TensorDict]) -> TensorDict:
    """Stack episodes and drop the padding frames that no episode of the batch uses."""
    if isinstance(batch, list):
        batch = torch.stack(batch)
    longest = int(batch[LENGTH].max())
    return TensorDict({k: (v if k in EPISODE_KEYS else v[:, :longest]).clone() for k, v in batch.items()},
                      batch_size=batch.batch_size)


def _process_group() -> tuple[int, int]:
    """``(rank, world size)`` of this process; ``(0, 1)`` outside distributed training."""
    if torch.distributed.is_available() and torch.distributed.is_initialized():
        return torch.distributed.get_rank(), torch.distributed.get_world_size()
    return 0, 1


class EpisodeShard(Sampler[int]):
    """Evaluation under DDP: process ``rank`` of ``world`` reads episodes ``rank, rank + world,
    ...``, so every episode is evaluated exactly once (Lightning's DistributedSampler would pad
    a split that ``world`` does not divide with repeated episodes)."""

    def __init__(self, n: int, rank: int, world: int) -> None:
        if n < world:
            raise ValueError(f"a split of {n} episodes cannot give each of {world} processes one; "
                             "use fewer devices or more episodes")
        self.indices = list(range(rank, n, world))

    def __iter__(self) -> Iterator[int]:
        return iter(self.indices)

    def __len__(self) -> int:
        return len(self.indices)


class SharedShuffle(Sampler[int]):
    """Training under DDP: every process draws the same shuffled epoch (``samples`` episodes:
    whole passes, then part of one, as ``RandomSampler``), seeded by the run's seed and the
    epoch, and reads every ``world``-th of it, so the processes share one epoch's episodes
    without overlap. Each gets the same number (the remainder is dropped), as DDP's gradient
    all-reduce needs."""

    def __init__(self, n: int, samples: int, rank: int, world: int, seed: int) -> None:
        self.n, self.samples, self.rank, self.world, self.seed = n, samples, rank, world, seed
        self.epoch = 0

    def set_epoch(self, epoch: int) -> None:  # called by Lightning before each epoch
        self.epoch = epoch

    def __iter__(self) -> Iterator[int]:
        generator = torch.Generator().manual_seed(self.seed + self.epoch)
        passes = [torch.randperm(self.n, generator=generator) for _ in range(-(-self.samples // self.n))]
        order = torch.cat(passes)[: len(self) * self.world]
        return iter(order[self.rank :: self.world].tolist())

    def __len__(self) -> int:
        return self.samples // self.world


class StudyDataModule(L.LightningDataModule):
    """Train/val of ``condition`` plus the shared test sets, at the given scale.

    The settings have no defaults here: ``conf/data`` (with ``conf/scale``) is their one
    source, so a run's results.json records every one of them. ``keys`` and ``features`` are
    what the model asks for (``mmlang.training.build`` passes them).

    Args:
        condition: the data-composition condition (train and val follow its rules).
        episodes: ``{"train": n, "val": n, "test": n}`` episodes per split (test: per test set).
        image: ``{"width": w, "height": h}`` camera resolution.
        seed: the dataset seed (not the training seed): which episodes each split holds.
        root: cache directory; splits live under content-addressed subdirectories.
        test_sets: which of the four shared test sets to evaluate on.
        batch_size, num_workers, pin_memory: the loaders' settings.
        generation_workers: simulator processes for missing splits (the bytes do not depend on it).
        keep_pixels: false keeps no split's pixels, unless the model reads them: a split made now
            passes them from the simulator to the feature extractors only, one made before drops
            them once its features are cached (``mmlang.data.pixels``; the numbers do not change).
        renderer: whose pixels to read: null for this machine's renderer (generating what is
            missing), or a renderer kind or identity (``lavapipe``, ``lavapipe vulkan 1.4.305``)
            whose splits are on disk (``mmlang.data.storage.rendered_by``): data made on another
            machine are read without starting a Vulkan device.
        max_frames: frames per episode slot (longer episodes are retried).
        verify: check every episode's checksum when a split is loaded.
        report_training_sets: also evaluate train and val in the test loop (as ``train_final``
            and ``val_final``): the study reports them computed with the final model.
        samples_per_epoch: training episodes drawn per epoch (several shuffled passes when
            larger than the split). Small-scale runs use it to keep the study's epoch-counted
            schedule (LR patience) meaningful.
        test_seed: the seed drawing the test sets (null: ``seed``); every run of a study so far
            draws them with the dataset seed 0.
        more_test_seeds: further draws of every test set, evaluated beside it and reported as
            ``<set>_draw<seed>`` (e.g. ``test_generalization_v1_draw1``): how much a result
            depends on which test episodes were drawn.
        train_first: train on the first n episodes of the training split only (null: all): a
            learning curve over one split, the plan of n episodes being the first n of any
            longer plan (``mmlang.data.conditions.plan_split``). ``train_final`` reports them.
        keys: per-frame keys the model reads (e.g. ``pixels``, ``joints``), besides ``BATCH_KEYS``.
        features: per-frame features to cache and serve, by batch key (a frozen backbone's,
            from ``FusionNetwork.cached_features()``): computed once per split in ``prepare_data``,
            stored beside the split, loaded with it.
    """

    def __init__(self, condition: Condition, episodes: Mapping[str, int], image: Mapping[str, int], seed: int,
                 root: str | Path, test_sets: Sequence[str], batch_size: int, num_workers: int, pin_memory: bool,
                 generation_workers: int, max_frames: int, verify: bool, report_training_sets: bool,
                 samples_per_epoch: int | None, test_seed: int | None, more_test_seeds: Sequence[int],
                 train_first: int | None, renderer: str | None, keep_pixels: bool, keys: Sequence[str] = (),
                 features: Mapping[str, FeatureExtractor] | None = None) -> None:
        super().__init__()
        unknown = [s for s in test_sets if s not in TEST_SPLITS]
        if unknown:
            raise ValueError(f"unknown test sets {unknown}; valid: {', '.join(TEST_SPLITS)}")
        if len(set(test_sets)) < len(test_sets):
            raise ValueError(f"test_sets={list(test_sets)} names a set twice; name each once")
        if isinstance(batch_size, bool) or not isinstance(batch_size, int) or batch_size < 1:
            raise ValueError(f"batch_size={batch_size!r} must be a whole number of episodes >= 1 (data.batch_size)")
        missing = [k for k in ("train", "val", "test") if k not in episodes]
        if missing:
            raise ValueError(f"episodes lacks {missing}; give train, val and test counts")
        self.condition = condition
        self.root = anchored(root)
        test_seed = seed if test_seed is None else test_seed
        if test_seed in more_test_seeds or len(set(more_test_seeds)) < len(more_test_seeds):
            raise ValueError(f"more_test_seeds={list(more_test_seeds)} must be distinct draws other than the test "
                             f"sets' own (test_seed {test_seed})")
        #: The served splits: name -> (split, seed); further draws of a test set are named by ``test_draw_name``.
        served = {TRAIN: (TRAIN, seed), VAL: (VAL, seed), **{s: (s, test_seed) for s in test_sets},
                  **{test_draw_name(s, d): (s, d) for d in more_test_seeds for s in test_sets}}
        #: The test sets served, further draws included (``data.test_sets`` names the sets drawn).
        self.test_sets = [name for name in served if name not in (TRAIN, VAL)]
        #: Test-loop sets, in ``test_dataloader`` order, with the names their metrics carry.
        self.test_set_names = ([f"{TRAIN}_final", f"{VAL}_final"] if report_training_sets else []) + self.test_sets
        self.keys = list(dict.fromkeys([*keys, *BATCH_KEYS]))
        self.batch_size, self.num_workers, self.pin_memory = batch_size, num_workers, pin_memory
        self.generation_workers, self.verify = generation_workers, verify
        self.keep_pixels = keep_pixels
        #: What an error about dropped pixels names to get them back (``mmlang.training.build_data``
        #: sets the command's own overrides).
        self.restore_command = restore_command([])
        if samples_per_epoch is not None and samples_per_epoch < 1:
            raise ValueError(f"samples_per_epoch must be a positive number of episodes or null, got {samples_per_epoch}")
        self.samples_per_epoch = samples_per_epoch
        if train_first is not None and not 1 <= train_first <= episodes["train"]:
            raise ValueError(f"train_first={train_first} must be null or a number of episodes from 1 to the "
                             f"training split's {episodes['train']} (data.episodes.train)")
        self.train_first = train_first
        self.features = dict(features or {})
        trained_on = train_first or episodes["train"]
        trained = {s.interaction for s in plan_split(condition, TRAIN, trained_on, seed)}
        untrained = [i.sentence for i in condition.constant if i not in trained]
        if untrained:
            log.warning("the constant interactions %s are not among the %d training episodes of %s, which has %d "
                        "training combinations: the constant test sets then test untrained combinations too",
                        ", ".join(untrained), trained_on, condition.name, len(condition.training_combinations()))
        world = world_from_config(**image)
        counts = {TRAIN: episodes["train"], VAL: episodes["val"]}

        def spec(split: str, split_seed: int) -> SplitSpec:
            n = counts.get(split, episodes["test"])
            if renderer is None:
                return SplitSpec(condition, split, n, split_seed, world, max_frames)
            return rendered_by(SplitSpec(condition, split, n, split_seed, world, max_frames, renderer), renderer, self.root)

        #: The split spec behind each served name.
        self.specs = {name: spec(split, split_seed) for name, (split, split_seed) in served.items()}
        self.data: dict[str, TensorDict] = {}
        #: Wall time of ``prepare_data``'s phases (summed over calls): generating missing splits (with
        #: their features), caching the features of splits made before.
        self.seconds = {"generation": 0.0, "features": 0.0}

    def split_paths(self) -> dict[str, Path]:
        return {split: spec.directory(self.root) for split, spec in self.specs.items()}

    def disk_need(self) -> int:
        """Bytes that ``prepare_data`` will still write under ``root``: the splits not yet
        allocated and the feature caches not yet begun (what was begun has its blocks already)."""
        need = 0
        for spec in {spec.digest: spec for spec in self.specs.values()}.values():
            path = spec.directory(self.root)
            if not (path / SPEC_FILE).exists():
                need += spec.bytes_estimate(pixels=self._keeps_pixels())
            for extractor in self.features.values():
                if not (cache_directory(path, extractor) / INFO_FILE).exists():
                    need += cache_bytes(spec.n_episodes, spec.max_frames, extractor.feature_size)
        return need

    def prepare_data(self) -> None:
        """Generate whatever split is missing, caching its features as its episodes arrive (and,
        if no pixels are kept, keeping none of them), then cache what generation did not (splits
        made before; both resume), then drop the pixels of those if none are kept."""
        start = time.perf_counter()
        generate_splits(list(self.specs.values()), self.root, workers=self.generation_workers,
                        extractors=list(self.features.values()),
                        without_pixels=None if self._keeps_pixels() else self.restore_command)
        generated = time.perf_counter()
        for spec in self.specs.values():
            for extractor in self.features.values():
                compute_features(spec.directory(self.root), extractor)
        self.seconds["generation"] += generated - start
        self.seconds["features"] += time.perf_counter() - generated
        if not self._keeps_pixels():
            freed = sum(drop_pixels(spec, self.root, self.restore_command)
                        for spec in {spec.digest: spec for spec in self.specs.values()}.values())
            if freed:
                log.info("data.keep_pixels=false: dropped %s of pixels; to restore them: %s", human_bytes(freed),
                         self.restore_command)

    def _keeps_pixels(self) -> bool:
        """Whether the splits keep their pixels: asked to, or the model reads them, or it reads no
        cached features (a split without pixels would then have nothing to read)."""
        return self.keep_pixels or not self.features or PIXELS in self.keys

    def setup(self, stage: str | None = None) -> None:
        for split, spec in self.specs.items():
            if split not in self.data:
                if PIXELS in self.keys:
                    require_pixels(spec.directory(self.root), "a model that reads pixels")
                data = with_features(load_split(spec, self.root, verify=self.verify),
                                     spec.directory(self.root), self.features, self.verify)
                self.data[split] = data[: self.train_first] if split == TRAIN and self.train_first else data

    def dataset(self, split: str) -> EpisodeDataset:
        if split not in self.specs:
            raise ValueError(f"split {split!r} is not served here; available: {', '.join(self.specs)} (all: {SPLITS})")
        self.setup()
        return EpisodeDataset(self.data[split], self.keys)

    def _loader(self, split: str, sampler: Sampler | None = None) -> DataLoader:
        return DataLoader(self.dataset(split), batch_size=self.batch_size, sampler=sampler,
                          num_workers=self.num_workers, pin_memory=self.pin_memory, collate_fn=collate_trimmed,
                          persistent_workers=self.num_workers > 0)

    def train_dataloader(self) -> DataLoader:
        data = self.dataset(TRAIN)
        rank, world = _process_group()
        if world == 1:
            return self._loader(TRAIN, RandomSampler(data, num_samples=self.samples_per_epoch))
        samples = self.samples_per_epoch or len(data)
        return self._loader(TRAIN, SharedShuffle(len(data), samples, rank, world, torch.initial_seed()))

    def val_dataloader(self) -> DataLoader:
        return self.evaluation_loader(VAL)

    def test_dataloader(self) -> list[DataLoader]:
        return [self.evaluation_loader(name.removesuffix("_final")) for name in self.test_set_names]

    def evaluation_loader(self, split: str) -> DataLoader:
        """Every episode of ``split`` once, in order (this process's share under DDP)."""
        rank, world = _process_group()
        return self._loader(split, None if world == 1 else EpisodeShard(len(self.dataset(split)), rank, world))


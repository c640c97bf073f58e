"""What every built-in datamodule shares: splits held in memory, seeded resumable training
order, evaluation shards per process, and the refusal of a process with nothing to evaluate.

A subclass prepares and loads ``self.splits`` (name -> a sized split) in :meth:`setup` and says
how a split becomes a dataset (:meth:`dataset`); the loaders come from here.
"""

from __future__ import annotations

import inspect
import logging
import os
from collections.abc import Callable, Collection, Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

import lightning as L
import numpy as np
from torch.utils.data import DataLoader, Dataset

from zoo.data.cache import (
    POOL_MIN_JOBS,
    BrokenCacheError,
    CacheFolder,
    CacheWriter,
    entry_identity,
    parallel_map,
)
from zoo.data.samplers import EpochShuffleSampler, ResumableLoader, ShardSampler, collate_items
from zoo.errors import RecipeError
from zoo.paths import cache_root
from zoo.recipe import data_hash

log = logging.getLogger("zoo")

#: the splits of the built-in data, in order: fit on train; choose (``best.ckpt``, a sampling
#: temperature, a recipe setting) on val and ood_val; report test and ood_test. Data made
#: before test splits (``heldout``: the held-out family whole) report val and heldout
SPLITS = ("train", "val", "test", "ood_val", "ood_test", "heldout")
#: what ``zoo fit`` evaluates after training, where the data has a test split
REPORTED_SPLITS = ("test", "ood_test")
#: what data without a test split evaluates (its val was chosen on too: say so where reported)
UNSPLIT_EVAL_SPLITS = ("val", "heldout")
#: the splits drawn as train is (the others hold a family, types or colours never trained on)
IN_DISTRIBUTION_SPLITS = ("train", "val", "test")


class SplitDataModule(L.LightningDataModule):
    """Base of the built-in datamodules (module docstring).

    Args:
        batch_size: items per batch.
        num_workers: DataLoader worker processes.
        seed: seed of the training order (zoo sets :attr:`train_seed` to the recipe's seed).
    """

    zoo_kind = "datamodule"
    #: the version of the code that makes this data (the procedural generator, the renderer,
    #: the labeller): bump it when that code changes what it makes. A later version is another
    #: cache entry, and a finished run that read the earlier one is fitted again
    #: (:meth:`data_identity`)
    generator_version: int = 1
    #: the word for one item in error messages
    item_word = "shape"
    #: the settings that make a split larger, for error messages
    size_settings = "data.n_shapes, data.val_fraction, data.n_heldout"

    def __init__(self, batch_size: int, num_workers: int, seed: int) -> None:
        super().__init__()
        # a split smaller than the number of processes leaves some without an item (the shard
        # sampler repeats none); they still take part in every metric's synchronisation
        self.allow_zero_length_dataloader_with_multiple_devices = True
        if batch_size < 1:
            raise ValueError(f"batch_size must be at least 1, got {batch_size}")
        if num_workers < 0:
            raise ValueError(f"num_workers must be >= 0, got {num_workers}")
        self.batch_size = batch_size
        self.num_workers = num_workers
        #: seed of the training order; zoo sets it to the recipe's ``seed`` (so seeds of a
        #: sweep vary the order, not the data)
        self.train_seed = seed
        self.splits: dict[str, Any] = {}
        #: the splits evaluated after training, when not the default (:attr:`eval_splits`);
        #: ``zoo eval --split`` sets it
        self.evaluate_on: tuple[str, ...] | None = None

    def data_identity(self) -> dict[str, Any] | None:
        """What a run records of the data it read, to be checked before the run is reused
        (:func:`zoo.data.cache.entry_identity` of the cache entry; ``None`` without a cache)."""
        cache = getattr(self, "cache", None)
        return None if cache is None else entry_identity(cache, self.generator_version)

    def dataset(self, split: str) -> Dataset:
        """The items of ``split``."""
        raise NotImplementedError(f"{type(self).__name__} must implement dataset(split)")

    def _split(self, split: str) -> Any:
        self.setup()
        if split not in self.splits:
            raise KeyError(f"split {split!r} is empty or unknown; splits: {', '.join(self.splits)}")
        return self.splits[split]

    @property
    def eval_splits(self) -> list[str]:
        """The splits evaluated after training, in the order of the test dataloaders:
        :attr:`evaluate_on` when set, else :data:`REPORTED_SPLITS` where the data has a test
        split, else :data:`UNSPLIT_EVAL_SPLITS`; those the data lacks are left out.

        Raises:
            RecipeError: :attr:`evaluate_on` names a split the data does not have.
        """
        self.setup()
        if self.evaluate_on is not None:
            missing = [s for s in self.evaluate_on if s not in self.splits]
            if missing:
                raise RecipeError(
                    f"split(s) {', '.join(missing)} not in this data; it has "
                    f"{', '.join(s for s in self.splits if s != 'train')}"
                )
            return list(self.evaluate_on)
        default = REPORTED_SPLITS if "test" in self.splits else UNSPLIT_EVAL_SPLITS
        return [s for s in default if s in self.splits]

    def _process(self) -> tuple[int, int]:
        """``(rank, world_size)`` of this process under the attached Trainer (``(0, 1)``
        without one)."""
        trainer = getattr(self, "trainer", None)
        return (trainer.global_rank, trainer.world_size) if trainer is not None else (0, 1)

    def _loader_options(self) -> dict[str, Any]:
        return {
            "batch_size": self.batch_size,
            "num_workers": self.num_workers,
            "persistent_workers": self.num_workers > 0,
            "collate_fn": collate_items,  # a dataset's own __getitems__ batch passes as it is
        }

    def train_dataloader(self) -> DataLoader:
        """Seeded order, resumable mid-epoch, an equal share per process (see
        :mod:`zoo.data.samplers`)."""
        dataset = self.dataset("train")
        rank, world = self._process()
        sampler = EpochShuffleSampler(len(dataset), self.train_seed, rank, world)
        return ResumableLoader(
            dataset,
            sampler,
            batches_done=self._train_batches_done,
            drop_last=len(sampler) > self.batch_size,
            **self._loader_options(),
        )

    def _train_batches_done(self) -> int:
        if self.trainer is None:
            return 0
        return self.trainer.fit_loop.epoch_loop.batch_progress.current.processed

    @property
    def eval_batch_size(self) -> int:
        """Items a batch of an evaluation split (the training ``batch_size`` by default)."""
        return self.batch_size

    def _eval_loader(self, split: str) -> DataLoader:
        dataset = self.dataset(split)
        rank, world = self._process()
        options = {**self._loader_options(), "batch_size": self.eval_batch_size}
        return DataLoader(dataset, sampler=ShardSampler(len(dataset), rank, world), **options)

    def val_dataloader(self) -> DataLoader:
        self._check_every_process_has_an_item(["val"])
        return self._eval_loader("val")

    def test_dataloader(self) -> list[DataLoader]:
        """One loader per split of :attr:`eval_splits` (``dataloader_idx`` in its order: test,
        then ood_test); each process evaluates its own shard, no item twice."""
        self._check_every_process_has_an_item(self.eval_splits)
        return [self._eval_loader(s) for s in self.eval_splits]

    def _check_every_process_has_an_item(
        self, splits: Sequence[str], sizes: Mapping[str, int] | None = None
    ) -> None:
        """Lightning skips the evaluation (and its metrics' synchronisation) of a process whose
        loaders are all empty, while the others wait for it: refuse that case.

        Args:
            splits: the splits of the loaders.
            sizes: the loaders' item counts by split (default: the splits' lengths).

        Raises:
            RecipeError: no split has as many items as there are processes.
        """
        _, world = self._process()
        if sizes is None:
            sizes = {s: len(self._split(s)) for s in splits}
        if world > 1 and max(sizes.values(), default=0) < world:
            raise RecipeError(
                f"{world} processes but the {'/'.join(splits)} split(s) have "
                f"{', '.join(map(str, sizes.values()))} {self.item_word}s: a process would have "
                "none to evaluate; use fewer processes (trainer.devices) or more "
                f"{self.item_word}s ({self.size_settings})"
            )


def versioned_key(node: Mapping[str, Any], datamodule: SplitDataModule) -> str:
    """The cache key of a data ``node``: its hash, with the datamodule's
    :attr:`~SplitDataModule.generator_version` folded in once it is above 1 (so the entries
    made before versions existed stay valid)."""
    version = datamodule.generator_version
    return data_hash({**node, "generator_version": version} if version > 1 else dict(node))


def check_val_split(n: int, val_fraction: float, setting: str, word: str) -> int:
    """The number of val items of ``n`` at ``val_fraction``; refuses a fraction outside (0, 1)
    and a split that leaves train or val empty, naming ``setting`` (``data.n_episodes``)."""
    if not 0 < val_fraction < 1:
        raise RecipeError(f"data.val_fraction must lie in (0, 1), got {val_fraction}")
    n_val = round(n * val_fraction)
    if n_val < 1 or n_val >= n:
        raise RecipeError(
            f"{setting}={n} with val_fraction={val_fraction} leaves no training or no val {word}"
        )
    return n_val


def check_test_size(n_test: int | None, n_val: int) -> int:
    """The number of test items: ``n_test``, or as many as val (``None``).

    Raises:
        RecipeError: ``n_test`` is below the val split's size (a test split smaller than val
            reports a noisier number than the one settings were chosen on).
    """
    if n_test is None:
        return n_val
    if n_test < n_val:
        raise RecipeError(
            f"data.n_test={n_test} is smaller than the val split ({n_val}): the reported split "
            "must be at least as large as the one settings are chosen on; raise n_test or use "
            "null (as many as val)"
        )
    return n_test


def ood_half_size(n_heldout: int) -> int:
    """How many items each of ``ood_val`` and ``ood_test`` holds when ``n_heldout`` held-out
    items are asked for: half, rounded up (a procedural stand-in draws each half from its own
    stream, so both get this many; a fixed set of items gives ood_val this many)."""
    return (n_heldout + 1) // 2


def ood_halves(n: int, seed: int) -> tuple[list[int], list[int]]:
    """The positions of ``n`` held-out items (a family, types or episodes never trained on) in
    ``ood_val`` and ``ood_test``: a permutation seeded by ``(seed, 4)``, halved (ood_val gets
    the odd one), each half in position order."""
    order = np.random.default_rng((seed, 4)).permutation(n)
    half = ood_half_size(n)
    return sorted(order[:half].tolist()), sorted(order[half:].tolist())


def data_config(
    cls: type, arguments: Mapping[str, Any], loader_only: Collection[str]
) -> dict[str, Any]:
    """What determines a datamodule's prepared data: its constructor's arguments (from
    ``locals()``) less the ``loader_only`` ones (batch size, workers, ...), which change how it
    is read, not what is prepared."""
    names = inspect.signature(cls).parameters
    return {k: arguments[k] for k in names if k not in loader_only}


class PreparedDataModule(SplitDataModule):
    """A :class:`SplitDataModule` whose splits are prepared once into zoo's cache
    (:mod:`zoo.data.cache`) and read from it: a subclass sets :attr:`config` (what
    determines the data, :func:`data_config`), :attr:`cache_name` and :attr:`format_version`,
    and implements ``_write(writer, progress)`` (fill the entry) and ``_split_of(split,
    arrays, count)`` (one split of a verified entry, read by :meth:`_read`). Its entry is
    ``$ZOO_CACHE/data/<hash of name and config>``.
    """

    #: the name hashed with :attr:`config` into the cache key
    cache_name: str = ""
    #: the layout's version in ``meta.json``
    format_version: int = 1
    #: what the log calls the prepared items ("grids", "surfaces", ...)
    prepared_what: str = "data"
    config: dict[str, Any]
    #: lists ``meta.json`` must hold besides ``counts`` (``("families",)``)
    meta_lists: tuple[str, ...] = ()
    #: what a split's file holds, for the message of a broken entry ("grids", "episodes")
    stored_items: str = "items"
    #: the entry's ``meta.json``, once read
    meta: dict[str, Any]
    #: processes of the preparation pool (``None``: one per core)
    prepare_workers: int | None = None

    def prepare_map(
        self,
        fn: Callable[[Any], Any],
        jobs: Sequence[Any],
        desc: str,
        unit: str,
        progress: bool = True,
        min_jobs: int = POOL_MIN_JOBS,
    ) -> Iterator[Any]:
        """``fn`` over ``jobs``, in order, in :attr:`prepare_workers` processes
        (:func:`~zoo.data.cache.parallel_map`), with a progress bar ``desc``."""
        from tqdm.auto import tqdm

        workers = self.prepare_workers or os.cpu_count() or 1
        results = parallel_map(fn, jobs, workers, min_jobs=min_jobs)
        return iter(tqdm(results, total=len(jobs), desc=desc, unit=unit, disable=not progress))

    @property
    def cache(self) -> CacheFolder:
        """The prepared data's entry in zoo's cache."""
        if not self.cache_name:
            raise NotImplementedError(f"{type(self).__name__} must set cache_name")
        node = {"name": self.cache_name, **self.config, **self.cache_extra()}
        return CacheFolder(cache_root("data") / versioned_key(node, self), self.format_version)

    def cache_extra(self) -> dict[str, Any]:
        """What else keys the cache entry besides :attr:`config` (a user folder's fingerprint);
        nothing by default."""
        return {}

    def _write(self, writer: CacheWriter, progress: bool = True) -> None:
        raise NotImplementedError(f"{type(self).__name__} must implement _write(writer, progress)")

    def _split_of(self, split: str, arrays: dict[str, np.ndarray], count: int) -> Any | None:
        """The split held by ``<split>.npz``'s ``arrays``, or ``None`` when they do not hold
        its ``count`` items (the entry is broken)."""
        raise NotImplementedError(
            f"{type(self).__name__} must implement _split_of(split, arrays, count)"
        )

    def _read(self, cache: CacheFolder) -> dict[str, Any]:
        """Every split of the cache entry (:meth:`_split_of`), its files checked against
        ``meta.json`` first, which must hold ``counts`` and the lists :attr:`meta_lists`;
        ``meta.json`` is kept as :attr:`meta`.

        Raises:
            BrokenCacheError: ``meta.json`` lacks them, a file does not match it, or a split's
                arrays do not hold its items.
        """
        meta = cache.read_meta()
        if not isinstance(meta.get("counts"), dict) or not all(
            isinstance(meta.get(k), list) for k in self.meta_lists
        ):
            raise BrokenCacheError(
                cache.folder, " or ".join(["meta.json lacks counts", *self.meta_lists])
            )
        cache.verify(meta)
        self.meta = meta  # what _split_of may read (a broken entry is read again, anew)
        splits = {}
        for split, count in meta["counts"].items():
            held = self._split_of(split, cache.read_arrays(f"{split}.npz"), count)
            if held is None:
                raise BrokenCacheError(
                    cache.folder, f"{split}.npz does not hold {count} {self.stored_items}"
                )
            splits[split] = held
        return splits

    def prepare_data(self, progress: bool = True) -> Path:
        """Prepare the data unless the cache has it; returns the cache folder."""
        if not self.cache.prepare(lambda writer: self._write(writer, progress)):
            log.info("data: using prepared %s %s", self.prepared_what, self.cache.folder)
        return self.cache.folder

    def setup(self, stage: str | None = None) -> None:
        """Prepare (unless cached) and load the splits, once."""
        if self.splits:
            return
        self.prepare_data()
        self.splits = self.cache.load(self._write, self._read)

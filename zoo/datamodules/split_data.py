"""What every built-in datamodule shares: splits held in memory, seeded resumable training
order, evaluation shards per process, and the refusal of a process with nothing to evaluate.

A subclass prepares and loads ``self.splits`` (name -> a sized split) in :meth:`setup` and says
how a split becomes a dataset (:meth:`dataset`); the loaders come from here.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import lightning as L
from torch.utils.data import DataLoader, Dataset

from zoo.datamodules.samplers import EpochShuffleSampler, ResumableLoader, ShardSampler
from zoo.errors import RecipeError

#: the splits of the built-in data, in order; evaluation runs on val and the held-out family
SPLITS = ("train", "val", "heldout")
EVAL_SPLITS = ("val", "heldout")


class SplitDataModule(L.LightningDataModule):
    """Base of the built-in datamodules (module docstring).

    Args:
        batch_size: items per batch.
        num_workers: DataLoader worker processes.
        seed: seed of the training order (zoo sets :attr:`train_seed` to the recipe's seed).
    """

    zoo_kind = "datamodule"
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
        """The splits evaluated after training, in the order of the test dataloaders."""
        self.setup()
        return [s for s in EVAL_SPLITS if s in self.splits]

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
        }

    def train_dataloader(self) -> DataLoader:
        """Seeded order, resumable mid-epoch, an equal share per process (see
        :mod:`zoo.datamodules.samplers`)."""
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

    def _eval_loader(self, split: str) -> DataLoader:
        dataset = self.dataset(split)
        rank, world = self._process()
        return DataLoader(
            dataset, sampler=ShardSampler(len(dataset), rank, world), **self._loader_options()
        )

    def val_dataloader(self) -> DataLoader:
        self._check_every_process_has_an_item(["val"])
        return self._eval_loader("val")

    def test_dataloader(self) -> list[DataLoader]:
        """Val, then the held-out family when there is one (``dataloader_idx`` 0 and 1); each
        process evaluates its own shard, no item twice."""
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
                f"{self.item_word}s (data.n_shapes, data.val_fraction, data.n_heldout)"
            )

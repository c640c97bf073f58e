"""Data order that survives a kill and splits across processes without repeating an item.

Training order is a function of the data seed and the epoch alone, so a run resumed in the middle
of an epoch sees the batches that an uninterrupted run would have seen: the loader's position
(epoch, batches done) is saved in Lightning's checkpoint through ``state_dict`` and the sampler
skips what was done. Evaluation splits are sharded without padding, so a metric synchronised
over processes counts every item once.

Both samplers subclass ``DistributedSampler`` so that Lightning keeps them as they are under a
distributed strategy instead of putting its own (padding) sampler in their place.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping
from typing import Any

import numpy as np
from torch.utils.data import DataLoader, Dataset, DistributedSampler, default_collate


class EpochShuffleSampler(DistributedSampler):
    """This process's share of a seeded permutation of ``range(n)``, new every epoch.

    Yields ``(epoch, index)`` pairs, so that a dataset can draw an item's own random choices from
    ``(seed, epoch, index)`` instead of a global generator (the same item whatever the number of
    worker processes, whatever was resumed).

    Args:
        n: items in the dataset.
        seed: seed of the permutations (epoch ``e`` uses ``(seed, e)``).
        rank: this process's rank.
        world_size: processes sharing the data; each gets ``n // world_size`` items an epoch (the
            remainder is dropped so that every process runs the same number of steps).
    """

    def __init__(self, n: int, seed: int, rank: int = 0, world_size: int = 1) -> None:
        super().__init__(range(n), num_replicas=world_size, rank=rank, shuffle=True, seed=seed)
        self.n = n
        self.per_process = n // world_size
        self.skip = 0

    def __len__(self) -> int:
        return self.per_process

    def __iter__(self) -> Iterator[tuple[int, int]]:
        epoch, skip = self.epoch, self.skip
        self.skip = 0  # skipping applies to the epoch being resumed only
        order = np.random.default_rng((self.seed, epoch)).permutation(self.n)
        mine = order[: self.per_process * self.num_replicas][self.rank :: self.num_replicas]
        for i in mine[skip:]:
            yield epoch, int(i)


class ShardSampler(DistributedSampler):
    """Items ``rank, rank + world_size, ...`` in order: every item exactly once over all
    processes, no padding (shards may differ in length by one)."""

    def __init__(self, n: int, rank: int = 0, world_size: int = 1) -> None:
        super().__init__(range(n), num_replicas=world_size, rank=rank, shuffle=False)
        self.indices = list(range(rank, n, world_size))

    def __len__(self) -> int:
        return len(self.indices)

    def __iter__(self) -> Iterator[int]:
        return iter(self.indices)


def collate_items(data: Any) -> Any:
    """The DataLoader's collation: ``default_collate`` of a list of items, or, as it is, a batch
    that the dataset's ``__getitems__`` assembled itself (a dict of batched tensors: one
    fancy index a key instead of an item dict each and a stack a key)."""
    return data if isinstance(data, Mapping) else default_collate(data)


class ResumableLoader(DataLoader):
    """A training DataLoader whose place in the epoch is saved in Lightning's checkpoints.

    Lightning calls ``state_dict`` when it saves a checkpoint and ``load_state_dict`` when it
    resumes from one, before it iterates; ``batches_done`` tells how many batches of the current
    epoch the training loop has processed (the loader itself cannot know: batches are fetched
    ahead of use).
    """

    def __init__(
        self,
        dataset: Dataset,
        sampler: EpochShuffleSampler,
        batches_done: Callable[[], int],
        **kwargs: Any,
    ) -> None:
        super().__init__(dataset, sampler=sampler, **kwargs)
        self._batches_done = batches_done

    def state_dict(self) -> dict[str, int]:
        return {"epoch": int(self.sampler.epoch), "batches": int(self._batches_done())}

    def load_state_dict(self, state: dict[str, int]) -> None:
        epoch, batches = int(state["epoch"]), int(state["batches"])
        if batches >= len(self):  # saved at the end of the epoch: the next one starts afresh
            epoch, batches = epoch + 1, 0
        self.sampler.set_epoch(epoch)
        self.sampler.skip = batches * int(self.batch_size or 1)

"""Random numbers an item draws for itself, whichever batch or process it lands in.

An evaluation sharded over processes puts each item in another batch than a single process
does, so numbers drawn batch by batch from the global generator (sampling noise, random fill
points, surface samples) would differ with the process count. :class:`ItemRandom` gives each
item of a batch a generator of its own, seeded from the item's key (the recipe's seed, the
split, what the numbers are for, the item's index), and row ``i`` of every draw comes from item
``i``'s generator: the numbers depend on the key alone.

Objectives and conditioners take ``rng: Random | None``; ``None`` draws from torch's global
generator (:data:`GLOBAL`), as training does (its steps are seeded by
:class:`zoo.callbacks.StepSeed`).
"""

from __future__ import annotations

import numbers
import zlib
from collections.abc import Callable, Sequence

import numpy as np
import torch

KeyPart = int | str | torch.Tensor | Sequence[int]


class Random:
    """Where a model's random numbers come from: torch's global generator.

    Every draw takes its full shape ``(B, ...)``, the batch first, so that :class:`ItemRandom`
    can draw row by row; the numbers are those of ``torch.randn`` and friends.
    """

    def randn(
        self,
        shape: Sequence[int],
        device: torch.device | str | None = None,
        dtype: torch.dtype | None = None,
    ) -> torch.Tensor:
        """Standard normal numbers of ``shape``."""
        return torch.randn(tuple(shape), device=device, dtype=dtype)

    def rand(
        self,
        shape: Sequence[int],
        device: torch.device | str | None = None,
        dtype: torch.dtype | None = None,
    ) -> torch.Tensor:
        """Uniform numbers in ``[0, 1)`` of ``shape``."""
        return torch.rand(tuple(shape), device=device, dtype=dtype)

    def randint(
        self, low: int, high: int, shape: Sequence[int], device: torch.device | str | None = None
    ) -> torch.Tensor:
        """Integers in ``[low, high)`` of ``shape`` (``torch.long``)."""
        return torch.randint(low, high, tuple(shape), device=device)

    def randn_like(self, x: torch.Tensor) -> torch.Tensor:
        """Standard normal numbers of ``x``'s shape, device and dtype."""
        return self.randn(x.shape, x.device, x.dtype)


#: torch's global generator, the default of every ``rng`` argument
GLOBAL = Random()


def key_seed(*parts: int | str) -> int:
    """A 63-bit seed from a key of integers and strings (strings by their CRC-32)."""
    ints = [zlib.crc32(p.encode()) if isinstance(p, str) else int(p) for p in parts]
    if any(i < 0 for i in ints):
        raise ValueError(f"key parts must be non-negative, got {parts}")
    return int(np.random.SeedSequence(ints).generate_state(1, np.uint64)[0] >> np.uint64(1))


class ItemRandom(Random):
    """One generator per item of a batch: row ``i`` of every draw comes from item ``i``'s.

    The numbers are drawn on the CPU and moved to the requested device, so an item sees the same
    numbers on every device. Successive draws continue each item's stream.

    Args:
        seeds: one seed per item (:meth:`of` derives them from keys).

    Example:
        >>> a = ItemRandom.of(0, "val", "sample", torch.tensor([3, 5]))
        >>> b = ItemRandom.of(0, "val", "sample", torch.tensor([5]))
        >>> torch.equal(a.randn((2, 4))[1], b.randn((1, 4))[0])  # item 5 alone or not
        True
    """

    def __init__(self, seeds: Sequence[int]) -> None:
        self.seeds = [int(s) for s in seeds]
        self._generators = [torch.Generator().manual_seed(s) for s in self.seeds]

    @classmethod
    def of(cls, *parts: KeyPart) -> ItemRandom:
        """Generators keyed by ``parts``: integers and strings shared by every item, and
        tensors or sequences ``(B,)`` that give each item its own part (its index, its grasp).

        Raises:
            ValueError: the per-item parts differ in length, or none is given.
        """
        per_item = [
            [int(v) for v in (p.tolist() if isinstance(p, torch.Tensor) else p)]
            for p in parts
            if not _shared(p)
        ]
        lengths = {len(p) for p in per_item}
        if len(lengths) != 1:
            raise ValueError(
                "ItemRandom.of needs per-item key parts (B,) of one length, got lengths "
                f"{sorted(lengths) or 'none'}"
            )
        (n,) = lengths
        columns = iter(per_item)
        rows: list[list[int | str]] = [[] for _ in range(n)]
        for p in parts:
            column = [p] * n if _shared(p) else next(columns)
            for row, value in zip(rows, column, strict=True):
                row.append(value)
        return cls([key_seed(*row) for row in rows])

    def __len__(self) -> int:
        return len(self.seeds)

    def _draw(
        self,
        shape: Sequence[int],
        draw_one: Callable[[tuple[int, ...], torch.Generator], torch.Tensor],
        device: torch.device | str | None,
        dtype: torch.dtype | None,
    ) -> torch.Tensor:
        shape = tuple(shape)
        if not shape or shape[0] != len(self):
            raise ValueError(
                f"ItemRandom holds {len(self)} items' generators but was asked for shape {shape}; "
                "the first size must be the number of items"
            )
        rows = [draw_one(shape[1:], g) for g in self._generators]
        if not rows:
            return torch.empty(shape, device=device, dtype=dtype)
        return torch.stack(rows).to(device)

    def randn(self, shape, device=None, dtype=None) -> torch.Tensor:
        return self._draw(
            shape, lambda s, g: torch.randn(s, generator=g, dtype=dtype), device, dtype
        )

    def rand(self, shape, device=None, dtype=None) -> torch.Tensor:
        return self._draw(
            shape, lambda s, g: torch.rand(s, generator=g, dtype=dtype), device, dtype
        )

    def randint(self, low, high, shape, device=None) -> torch.Tensor:
        return self._draw(
            shape, lambda s, g: torch.randint(low, high, s, generator=g), device, torch.long
        )


def _shared(part: KeyPart) -> bool:
    """Whether a key part is shared by every item (a number or a string)."""
    return isinstance(part, numbers.Integral | str)

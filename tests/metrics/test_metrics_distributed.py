"""Every registered metric gives the same value over 2 processes as over 1.

One ``torch.multiprocessing`` spawn per module starts 2 CPU processes in a gloo process group
and runs every metric there; the tests then compare each synced value with the value of a
single process that sees all the data. The inputs are 9 items a metric (shapes, or blocks of
latent vectors), split 5 / 4: rank 0 updates twice (items 0-2, then 3-4), rank 1 once (5-8),
so list states of several updates and ranks of different sizes are both exercised. A third
split gives rank 1 nothing at all (9 / 0).

Padding. A metric counts what each rank gives it: it cannot tell a duplicate from a sample. An
evenly padding sampler (torch's ``DistributedSampler``, which Lightning uses for validation and
test on several devices) repeats samples so that every rank has as many; every metric then
counts the repeats like any other sample (``test_padded_duplicates_count_as_given``). Exact
numbers over a split need each sample on exactly one rank (as here), or one device.
"""

from __future__ import annotations

import functools
import math
import os
from collections.abc import Callable
from datetime import timedelta
from pathlib import Path
from typing import Any

import pytest
import torch
import torch.distributed as dist
import torch.multiprocessing as mp
from conftest import free_port
from torchmetrics import Metric

WORLD = 2
N_ITEMS = 9
RANK0_UPDATES = ((0, 3), (3, 5))  # item ranges of rank 0's updates; rank 1 gets 5..9 at once
REL_TOL = 1e-6

Item = tuple[Any, ...]  # the arguments of one update, for one item (a batch of 1 or a block)


# -- inputs ---------------------------------------------------------------------------------------


def _gen(seed: int) -> torch.Generator:
    return torch.Generator().manual_seed(seed)


def _grids(seed: int, resolution: int = 8) -> list[Item]:
    """Pairs of probability grids ``(1, R, R, R)``: blobs of random radius, one empty pred."""
    g = _gen(seed)
    axis = torch.arange(resolution, dtype=torch.float32)
    x, y, z = torch.meshgrid(axis, axis, axis, indexing="ij")
    items = []
    for i in range(N_ITEMS):
        pair = []
        for _ in range(2):
            centre = torch.rand(3, generator=g) * resolution
            radius = 1 + torch.rand((), generator=g) * resolution / 3
            d = ((x - centre[0]) ** 2 + (y - centre[1]) ** 2 + (z - centre[2]) ** 2).sqrt()
            noise = 0.2 * torch.rand(d.shape, generator=g)
            pair.append(torch.sigmoid(radius - d + noise)[None])
        if i == 4:
            pair[0] = torch.zeros_like(pair[0])  # an empty prediction
        items.append(tuple(pair))
    return items


def _point_sets(seed: int) -> list[Item]:
    """Pairs of ragged point sets (lists of one ``(N_i, 3)`` and one ``(M_i, 3)`` tensor)."""
    g = _gen(seed)
    sizes = torch.randint(5, 40, (N_ITEMS, 2), generator=g).tolist()
    return [
        ([torch.rand(n, 3, generator=g)], [torch.rand(m, 3, generator=g) + 0.1]) for n, m in sizes
    ]


def _vector_blocks(seed: int, dim: int = 4) -> list[Item]:
    """Blocks of generated ``(n_i, D)`` and real ``(m_i, D)`` vectors of different sizes."""
    g = _gen(seed)
    sizes = torch.randint(1, 6, (N_ITEMS, 2), generator=g).tolist()
    return [
        (torch.randn(n, dim, generator=g) * 1.2 + 0.3, torch.randn(m, dim, generator=g))
        for n, m in sizes
    ]


def _cloud_blocks(seed: int, points: int = 16) -> list[Item]:
    """Blocks of generated ``(n_i, N, 3)`` and reference ``(m_i, N, 3)`` point clouds."""
    g = _gen(seed)
    sizes = torch.randint(1, 4, (N_ITEMS, 2), generator=g).tolist()
    return [
        (torch.rand(n, points, 3, generator=g) * 1.1, torch.rand(m, points, 3, generator=g))
        for n, m in sizes
    ]


def _probabilities(seed: int) -> list[Item]:
    g = _gen(seed)
    return [(torch.rand(1, 5, 5, generator=g),) for _ in range(N_ITEMS)]


def _log_variances(seed: int) -> list[Item]:
    g = _gen(seed)
    return [(torch.randn(1, 6, generator=g) - 1.0,) for _ in range(N_ITEMS)]


def _rankings(seed: int, slots: int = 7) -> list[Item]:
    """Scores, successes and masks ``(1, C)`` of one shape's candidates; one shape has none."""
    g = _gen(seed)
    items = []
    for i in range(N_ITEMS):
        mask = torch.rand(1, slots, generator=g) < 0.8
        if i == 3:
            mask[:] = False  # a shape without a candidate: left out of the mean
        items.append(
            (torch.randn(1, slots, generator=g), torch.rand(1, slots, generator=g) < 0.4, mask)
        )
    return items


# Every metric of zoo's registry, with its inputs (`test_every_registered_metric_is_covered`).
INPUTS: dict[str, Callable[[int], list[Item]]] = {
    "chamfer_distance": _point_sets,
    "occupancy_iou": _grids,
    "exterior_distance_field_error": _grids,
    "ray_visibility_error": _grids,
    "mmd2": _vector_blocks,
    "coverage": _vector_blocks,
    "density": _vector_blocks,
    "occupancy_entropy": _probabilities,
    "posterior_sigma_spread": _log_variances,
    "mmd_cd": _cloud_blocks,
    "cov_cd": _cloud_blocks,
    "one_nna_cd": _cloud_blocks,
    "precision_at_k": _rankings,
}
SEED = 0
#: settings that make a metric's value one number (precision@k's default is three k)
ONE_VALUE: dict[str, dict] = {"precision_at_k": {"ks": (5,)}}


def collate(items: list[Item]) -> Item:
    """One update's arguments from several items: lists are joined, tensors concatenated."""
    return tuple(
        [x for item in items for x in item[k]]
        if isinstance(items[0][k], list)
        else torch.cat([item[k] for item in items])
        for k in range(len(items[0]))
    )


# The splits: for each, the item ranges that each rank updates with, in order.
SPLITS: dict[str, tuple[tuple[tuple[int, int], ...], ...]] = {
    "5/4": (RANK0_UPDATES, ((5, N_ITEMS),)),
    "9/0": (((0, 4), (4, N_ITEMS)), ()),
}


def padded(items: list[Item]) -> list[Item]:
    """The items as an evenly padding sampler would hand them out: item 0 again at the end."""
    return [*items, items[0]]


def single_value(cls: type[Metric], items: list[Item]) -> float:
    """The metric of all ``items`` in one process, one update."""
    metric = cls()
    metric.update(*collate(items))
    return float(metric.compute())


# -- the distributed run --------------------------------------------------------------------------


def _all_ok(ok: bool) -> bool:
    """Whether every rank's ``ok`` is true (so that no rank waits alone in a collective)."""
    flag = torch.tensor(int(ok))
    dist.all_reduce(flag, op=dist.ReduceOp.MIN)
    return bool(flag)


def _synced_value(cls: type[Metric], items: list[Item], updates: tuple[tuple[int, int], ...]):
    """This rank's updates, then ``compute()`` (which syncs): a float, or the error's text."""
    error = ""
    try:
        metric = cls()
        for start, stop in updates:
            metric.update(*collate(items[start:stop]))
    except Exception as exc:  # reported by the test of this metric
        error = f"update failed: {type(exc).__name__}: {exc}"
    if not _all_ok(not error):
        return error or "update failed on the other rank"
    try:
        return float(metric.compute())
    except Exception as exc:
        return f"compute failed: {type(exc).__name__}: {exc}"


def _worker(rank: int, port: int, classes: dict[str, type[Metric]], out: str) -> None:
    """One rank: every metric on every split (and padded); writes ``{(name, split): value}``.

    Before each metric it writes what it is running to ``rank<r>.at``, so that a rank that
    dies inside a collective (gloo aborts the process) is reported with the metric's name.
    """
    os.environ["MASTER_ADDR"] = "127.0.0.1"
    os.environ["MASTER_PORT"] = str(port)
    torch.set_num_threads(1)
    dist.init_process_group("gloo", rank=rank, world_size=WORLD, timeout=timedelta(seconds=60))
    at = Path(out) / f"rank{rank}.at"
    try:
        results: dict[tuple[str, str], float | str] = {}
        for name, cls in classes.items():
            items = INPUTS[name](SEED)
            runs = {split: (items, ranges[rank]) for split, ranges in SPLITS.items()}
            runs["padded"] = (padded(items), (RANK0_UPDATES, ((5, N_ITEMS + 1),))[rank])
            for split, (data, updates) in runs.items():
                at.write_text(f"{name} ({split} split)")
                results[name, split] = _synced_value(cls, data, updates)
        torch.save(results, Path(out) / f"rank{rank}.pt")
    finally:
        dist.destroy_process_group()


@pytest.fixture(scope="module")
def classes() -> dict[str, type[Metric]]:
    """Each metric's class, or a factory of it where its value is not one number by default
    (:data:`ONE_VALUE`)."""
    from zoo.registry import METRICS

    return {
        name: functools.partial(METRICS.get(name), **ONE_VALUE[name])
        if name in ONE_VALUE
        else METRICS.get(name)
        for name in INPUTS
    }


@pytest.fixture(scope="module")
def synced(classes, tmp_path_factory) -> list[dict[tuple[str, str], float | str]]:
    """Per rank, every metric's synced value by (name, split)."""
    out = tmp_path_factory.mktemp("metrics-distributed")
    try:
        mp.spawn(_worker, args=(free_port(), classes, str(out)), nprocs=WORLD, join=True)
    except Exception as exc:
        where = "; ".join(f"{p.stem}: {p.read_text()}" for p in sorted(out.glob("rank*.at")))
        raise AssertionError(f"a rank died while running {where or 'its set-up'}: {exc}") from exc
    return [torch.load(out / f"rank{r}.pt") for r in range(WORLD)]


# -- the tests ------------------------------------------------------------------------------------


def _check(name: str, split: str, synced, expected: float) -> None:
    for rank, results in enumerate(synced):
        got = results[name, split]
        assert not isinstance(got, str), f"{name} ({split} split), rank {rank}: {got}"
        rel = abs(got - expected) / max(abs(expected), 1e-30)
        assert math.isfinite(got) and rel <= REL_TOL, (
            f"{name}: {got!r} on rank {rank} of {WORLD} ({split} split) but {expected!r} in one "
            f"process (relative difference {rel:.2e} > {REL_TOL:g}); its states do not reduce "
            "to the one-process state (dist_reduce_fx, or a set statistic of unsynced values)"
        )


def test_every_registered_metric_is_covered():
    from zoo.registry import METRICS

    ours = {e.name for e in METRICS.entries() if e.source == "zoo"}
    missing = sorted(ours - set(INPUTS))
    assert not missing, f"add inputs for {missing} to INPUTS in {Path(__file__).name}"
    assert set(INPUTS) <= ours, f"INPUTS names unregistered metrics {sorted(set(INPUTS) - ours)}"


@pytest.mark.parametrize("split", list(SPLITS))
@pytest.mark.parametrize("name", list(INPUTS))
def test_two_processes_equal_one(name: str, split: str, classes, synced):
    items = INPUTS[name](SEED)
    _check(name, split, synced, single_value(classes[name], items))


@pytest.mark.parametrize("name", list(INPUTS))
def test_padded_duplicates_count_as_given(name: str, classes, synced):
    """A repeated sample (a padding sampler's) counts as a sample: the synced value is the
    one-process value of the padded multiset, not of the distinct samples."""
    items = INPUTS[name](SEED)
    _check(name, "padded", synced, single_value(classes[name], padded(items)))

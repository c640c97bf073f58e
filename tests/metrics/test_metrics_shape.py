"""Shape metrics (Chamfer, extDF, RayV) against brute-force computations written here."""

from __future__ import annotations

import itertools
import math
from collections import deque

import numpy as np
import pytest
import torch

from zoo.metrics import ChamferDistance, ExteriorDistanceFieldError, RayVisibilityError
from zoo.registry import METRICS

# --- brute force references ----------------------------------------------------------------


def brute_chamfer(a: np.ndarray, b: np.ndarray) -> float:
    d = np.sqrt(((a[:, None, :] - b[None, :, :]) ** 2).sum(-1))  # the full N x M matrix
    return 0.5 * (d.min(axis=1).mean() + d.min(axis=0).mean())


def flood_fill_cavities(occ: np.ndarray) -> np.ndarray:
    """Occupied plus every empty voxel not reachable face-to-face from outside the grid."""
    r = occ.shape[0]
    outside = np.zeros_like(occ)
    queue = deque()
    for idx in itertools.product(range(r), repeat=3):
        if not occ[idx] and (0 in idx or r - 1 in idx):
            outside[idx] = True
            queue.append(idx)
    while queue:
        x, y, z = queue.popleft()
        for dx, dy, dz in ((1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1), (0, 0, -1)):
            n = (x + dx, y + dy, z + dz)
            if all(0 <= c < r for c in n) and not occ[n] and not outside[n]:
                outside[n] = True
                queue.append(n)
    return ~outside


def brute_distance_field(occ: np.ndarray) -> np.ndarray:
    r = occ.shape[0]
    if not occ.any():
        return np.full(occ.shape, math.sqrt(3))
    solid = np.argwhere(flood_fill_cavities(occ)).astype(float)
    field = np.zeros(occ.shape)
    for idx in itertools.product(range(r), repeat=3):
        field[idx] = np.sqrt(((solid - np.array(idx)) ** 2).sum(1)).min() / r
    return field


def brute_ext_df(preds: np.ndarray, target: np.ndarray) -> float:
    return float(
        np.mean(
            [
                np.abs(brute_distance_field(p) - brute_distance_field(t)).mean()
                for p, t in zip(preds, target, strict=True)
            ]
        )
    )


def march_rays(occ: np.ndarray) -> list[float]:
    """Free length of every axis ray from the 6 faces, one voxel at a time, in sides."""
    r = occ.shape[0]
    lengths = []
    for axis in range(3):
        for forward in (True, False):
            for u in range(r):
                for v in range(r):
                    free = 0
                    for step in range(r):
                        idx = [u, v]
                        idx.insert(axis, step if forward else r - 1 - step)
                        if occ[tuple(idx)]:
                            break
                        free += 1
                    lengths.append(free / r)
    return lengths


def brute_ray_v(preds: np.ndarray, target: np.ndarray) -> float:
    errors = [
        np.mean(np.abs(np.array(march_rays(p)) - np.array(march_rays(t))))
        for p, t in zip(preds, target, strict=True)
    ]
    return float(np.mean(errors))


def ball(r: int, radius: float, inner: float = -1.0) -> np.ndarray:
    c = (r - 1) / 2
    d = np.sqrt(((np.indices((r, r, r)) - c) ** 2).sum(0))
    return (d <= radius) & (d > inner)


# --- Chamfer --------------------------------------------------------------------------------


def test_chamfer_matches_brute_force_on_tensors():
    rng = np.random.default_rng(0)
    preds, target = rng.normal(size=(3, 40, 3)), rng.normal(size=(3, 25, 3))
    metric = ChamferDistance()
    metric.update(torch.from_numpy(preds).float(), torch.from_numpy(target).float())
    expected = np.mean([brute_chamfer(p, t) for p, t in zip(preds, target, strict=True)])
    assert metric.compute().item() == pytest.approx(expected, rel=1e-5)


@pytest.mark.parametrize(
    ("method", "block_pairs"),
    [("auto", 2**20), ("kdtree", 2**20), ("blocks", 2**20), ("blocks", 3)],
)
def test_chamfer_matches_brute_force_on_ragged_lists(method, block_pairs):
    rng = np.random.default_rng(1)
    preds = [rng.normal(size=(n, 3)) for n in (5, 31, 1)]
    target = [rng.normal(size=(m, 3)) for m in (17, 2, 9)]
    metric = ChamferDistance(method=method, block_pairs=block_pairs)
    metric.update([torch.from_numpy(p) for p in preds], [torch.from_numpy(t) for t in target])
    expected = np.mean([brute_chamfer(p, t) for p, t in zip(preds, target, strict=True)])
    assert metric.compute().item() == pytest.approx(expected, rel=1e-5)


def test_chamfer_of_a_translated_copy_is_at_most_the_shift():
    rng = np.random.default_rng(2)
    points = torch.from_numpy(rng.normal(size=(1, 50, 3)))
    v = torch.tensor([0.3, -0.2, 0.1], dtype=torch.float64)
    metric = ChamferDistance()
    metric.update(points + v, points)
    assert 0 < metric.compute().item() <= v.norm().item() + 1e-6
    single = ChamferDistance()
    single.update(points[:, :1] + v, points[:, :1])
    assert single.compute().item() == pytest.approx(v.norm().item(), rel=1e-6)
    same = ChamferDistance()
    same.update(points, points)
    assert same.compute().item() == 0.0


def test_chamfer_accumulates_and_merges_like_one_call():
    rng = np.random.default_rng(3)
    preds = torch.from_numpy(rng.normal(size=(4, 20, 3)))
    target = torch.from_numpy(rng.normal(size=(4, 30, 3)))
    whole = ChamferDistance()
    whole.update(preds, target)
    twice = ChamferDistance()
    twice.update(preds[:1], target[:1])
    twice.update(preds[1:], target[1:])
    assert twice.compute().item() == pytest.approx(whole.compute().item(), rel=1e-6)
    # DDP: two processes each see half; merge_state reduces with each state's dist_reduce_fx.
    rank0, rank1 = ChamferDistance(), ChamferDistance()
    rank0.update(preds[:3], target[:3])
    rank1.update(preds[3:], target[3:])
    rank0.merge_state(rank1)
    assert rank0.compute().item() == pytest.approx(whole.compute().item(), rel=1e-6)


def test_chamfer_rejects_an_empty_point_set_naming_the_input():
    metric = ChamferDistance()
    with pytest.raises(ValueError, match=r"target\[1\] is empty"):
        metric.update([torch.zeros(3, 3), torch.zeros(2, 3)], [torch.ones(4, 3), torch.zeros(0, 3)])
    with pytest.raises(ValueError, match=r"preds\[0\] is empty"):
        metric.update(torch.zeros(2, 0, 3), torch.zeros(2, 5, 3))


# --- extDF ---------------------------------------------------------------------------------


def test_ext_df_matches_brute_force_with_cavities():
    rng = np.random.default_rng(4)
    preds = rng.random((3, 8, 8, 8)) < 0.08
    target = rng.random((3, 8, 8, 8)) < 0.08
    preds[0] |= ball(8, 3.0, inner=1.5)  # a shell with a cavity, filled by both
    target[1] = ball(8, 2.5)
    expected = brute_ext_df(preds, target)
    metric = ExteriorDistanceFieldError()
    metric.update(torch.from_numpy(preds[:2]), torch.from_numpy(target[:2]))
    metric.update(torch.from_numpy(preds[2:]), torch.from_numpy(target[2:]))
    assert metric.compute().item() == pytest.approx(expected, rel=1e-5)


def test_ext_df_ignores_interior_filling():
    solid, hollow = ball(16, 6.0), ball(16, 6.0, inner=3.5)
    assert (solid != hollow).sum() > 100
    metric = ExteriorDistanceFieldError()
    metric.update(torch.from_numpy(hollow[None]), torch.from_numpy(solid[None]))
    assert metric.compute().item() == 0.0


def test_ext_df_of_empty_grids():
    empty = torch.zeros(1, 6, 6, 6, dtype=torch.bool)
    metric = ExteriorDistanceFieldError()
    metric.update(empty, empty)
    assert metric.compute().item() == 0.0
    one = empty.clone()
    one[0, 2, 3, 4] = True
    against_empty = ExteriorDistanceFieldError()
    against_empty.update(empty, one)
    expected = brute_ext_df(empty.numpy(), one.numpy())  # sqrt(3) everywhere for the empty grid
    assert against_empty.compute().item() == pytest.approx(expected, rel=1e-5)


def test_ext_df_thresholds_probabilities():
    rng = np.random.default_rng(5)
    probs = rng.random((2, 8, 8, 8)) * 0.2
    probs[:, 2:5, 3:6, 1:4] = 0.8
    probs[0, 6, 6, 6] = 0.5  # exactly at the threshold: occupied
    target = torch.from_numpy(rng.random((2, 8, 8, 8)) < 0.05)
    for threshold in (0.5, 0.7):
        metric = ExteriorDistanceFieldError(threshold=threshold)
        metric.update(torch.from_numpy(probs), target)
        expected = brute_ext_df(probs >= threshold, target.numpy())
        assert metric.compute().item() == pytest.approx(expected, rel=1e-5)


# --- RayV ----------------------------------------------------------------------------------


def test_ray_v_matches_a_ray_marcher():
    rng = np.random.default_rng(6)
    preds = rng.random((3, 6, 6, 6))
    target = rng.random((3, 6, 6, 6)) < 0.1
    metric = RayVisibilityError()
    metric.update(torch.from_numpy(preds), torch.from_numpy(target))
    expected = brute_ray_v(preds >= 0.5, target)
    assert metric.compute().item() == pytest.approx(expected, rel=1e-5)
    sparse = RayVisibilityError(threshold=0.95)
    sparse.update(torch.from_numpy(preds), torch.from_numpy(target))
    assert sparse.compute().item() == pytest.approx(brute_ray_v(preds >= 0.95, target), rel=1e-5)


def test_ray_v_closed_forms():
    r = 5
    empty = torch.zeros(1, r, r, r, dtype=torch.bool)
    metric = RayVisibilityError()
    metric.update(empty, empty)
    assert metric.compute().item() == 0.0
    # One voxel at (1, 2, 3): the two x rays through it are shortened by 1 - 1/5 and 1 - 3/5, and
    # likewise for y and z, so the error is 3 (R + 1) / R over 6 R^2 rays = (R + 1) / (2 R^3).
    one = empty.clone()
    one[0, 1, 2, 3] = True
    single = RayVisibilityError()
    single.update(one, empty)
    assert single.compute().item() == pytest.approx((r + 1) / (2 * r**3), rel=1e-6)
    # Every ray of a full grid has length 0, every ray of an empty one length 1.
    full = RayVisibilityError()
    full.update(torch.ones(2, r, r, r), torch.zeros(2, r, r, r))
    assert full.compute().item() == pytest.approx(1.0)


def test_ray_v_merges_across_processes_like_one_instance():
    rng = np.random.default_rng(7)
    preds = torch.from_numpy(rng.random((4, 6, 6, 6)) < 0.2)
    target = torch.from_numpy(rng.random((4, 6, 6, 6)) < 0.2)
    whole = RayVisibilityError()
    whole.update(preds, target)
    rank0, rank1 = RayVisibilityError(), RayVisibilityError()
    rank0.update(preds[:1], target[:1])
    rank1.update(preds[1:], target[1:])
    # Sum the states as dist_reduce_fx="sum" does after a gather.
    rank0.total = rank0.total + rank1.total
    rank0.count = rank0.count + rank1.count
    assert rank0.compute().item() == pytest.approx(whole.compute().item(), rel=1e-6)


def test_grid_metrics_reject_mismatched_grids():
    for metric in (ExteriorDistanceFieldError(), RayVisibilityError()):
        with pytest.raises(ValueError, match="same shape"):
            metric.update(torch.zeros(1, 4, 4, 4), torch.zeros(1, 5, 5, 5).bool())


# --- registry -----------------------------------------------------------------------------


def test_shape_metrics_are_registered():
    assert METRICS.get("chamfer_distance") is ChamferDistance
    assert METRICS.get("exterior_distance_field_error") is ExteriorDistanceFieldError
    assert METRICS.get("ray_visibility_error") is RayVisibilityError
    for cls in (ChamferDistance, ExteriorDistanceFieldError, RayVisibilityError):
        assert cls.higher_is_better is False
        assert cls.is_differentiable is False


def test_per_shape_values_come_back_in_index_order_and_average_to_the_metric():
    from zoo.metrics import OccupancyIoU

    torch.manual_seed(0)
    preds, target = torch.rand(6, 4, 4, 4), torch.rand(6, 4, 4, 4) > 0.5
    metric = OccupancyIoU()
    order = torch.tensor([3, 0, 5, 1, 4, 2])
    for part in (order[:4], order[4:]):  # two batches, shapes out of order
        metric.update(preds[part], target[part], part)
    values = metric.values()
    for i in range(6):
        p, t = preds[i] >= 0.5, target[i]
        assert values[i] == pytest.approx(((p & t).sum() / (p | t).sum()).item())
    assert metric.compute().item() == pytest.approx(values.mean().item(), abs=1e-6)

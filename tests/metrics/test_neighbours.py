"""Exact k-NN radii, ball counts and pairwise medians (zoo.metrics.neighbours, .pairwise, .mmd)
against brute-force float64 matrices, in low and high dimensions, with ties, for every method
and block size."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from scipy.spatial.distance import pdist

from zoo.metrics.mmd import median_pairwise_distance
from zoo.metrics.neighbours import (
    count_within,
    knn_radii,
    kth_smallest_distance,
    nearest_distances,
    resolve_method,
)
from zoo.metrics.pairwise import block_slices, full_precision_matmul, upper_block_slices

METHODS = [("kdtree", 2**20), ("blocks", 2**20), ("blocks", 5)]  # 5: blocks narrower than k + 4


def distance_matrix(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Brute force in torch's float64 arithmetic, the ``exact_distances`` formula (numpy sums
    in another order and may differ in the last bit)."""
    a, b = torch.as_tensor(a, dtype=torch.float64), torch.as_tensor(b, dtype=torch.float64)
    return ((a[:, None] - b[None]) ** 2).sum(-1).sqrt().numpy()


def sets(dim: int, ties: str | None) -> tuple[np.ndarray, np.ndarray]:
    """``(real (60, dim), fake (50, dim))``. ``ties="integer"``: integer coordinates, where
    every distance is exact, with five copies of one real (radii of 0 for k < 5) and fakes on
    reals. ``ties="decimal"``: a grid of 0.1 offset by 0.3, where distances equal in real
    arithmetic differ in float64's last bit, and fakes on reals."""
    rng = np.random.default_rng(dim + 100 * (ties is not None))
    real, fake = rng.normal(size=(60, dim)), rng.normal(0.2, 1.1, size=(50, dim))
    if ties == "integer":
        real, fake = np.round(real * 2), np.round(fake * 2)
        real[1:5] = real[0]
    elif ties == "decimal":
        real, fake = np.round(real * 2) / 10 + 0.3, np.round(fake * 2) / 10 + 0.3
    if ties:
        fake[:10] = real[:10]
    return real, fake


@pytest.mark.parametrize("dim", [2, 3, 5, 64])
@pytest.mark.parametrize("ties", [None, "integer", "decimal"])
@pytest.mark.parametrize(("method", "block_pairs"), METHODS)
def test_radii_and_counts_equal_brute_force(dim, ties, method, block_pairs):
    real, fake = sets(dim, ties)
    k = 3
    radii = np.sort(distance_matrix(real, real), axis=1)[:, k]  # itself (0) included
    d = distance_matrix(real, fake)
    counts = (d < radii[:, None]).sum(axis=1)
    if ties:  # fakes exactly at a radius, which `<` does not count
        assert (d == radii[:, None]).sum() > 5
    if ties == "integer":
        assert (radii[:5] == 0).all()
    got_radii = knn_radii(torch.from_numpy(real), k, method, block_pairs)
    got_counts = count_within(
        torch.from_numpy(real), got_radii, torch.from_numpy(fake), method, block_pairs
    )
    np.testing.assert_array_equal(got_radii.numpy(), radii)
    np.testing.assert_array_equal(got_counts.numpy(), counts)


@pytest.mark.parametrize("dim", [3, 5, 64])
@pytest.mark.parametrize(("method", "block_pairs"), METHODS)
def test_kth_smallest_and_nearest_distances_equal_brute_force(dim, method, block_pairs):
    real, fake = sets(dim, ties="decimal")
    d = distance_matrix(fake, real)
    for k in (1, 2, 7):
        got = kth_smallest_distance(
            torch.from_numpy(fake), torch.from_numpy(real), k, method, block_pairs
        )
        np.testing.assert_array_equal(got.numpy(), np.sort(d, axis=1)[:, k - 1])
    nearest = nearest_distances(torch.from_numpy(fake), torch.from_numpy(real), method, block_pairs)
    np.testing.assert_allclose(nearest.numpy(), d.min(axis=1), rtol=1e-15, atol=0)


@pytest.mark.parametrize("scale", [1e-25, 1.0, 1e25])
@pytest.mark.parametrize("outlier", [False, True], ids=["", "outlier"])
def test_blocks_are_exact_at_any_magnitude_and_beside_a_far_point(scale, outlier):
    # float32 alone would underflow at 1e-25 and overflow at 1e25; a point 10x farther out
    # than the rest must not cost exactness (it widens its own pairs' tolerance only).
    real, fake = sets(64, ties="decimal")
    if outlier:
        real[-1] *= 10
    real, fake = real * scale, fake * scale
    radii = np.sort(distance_matrix(real, real), axis=1)[:, 3]
    counts = (distance_matrix(real, fake) < radii[:, None]).sum(axis=1)
    got = knn_radii(torch.from_numpy(real), 3, "blocks")
    np.testing.assert_array_equal(got.numpy(), radii)
    got_counts = count_within(torch.from_numpy(real), got, torch.from_numpy(fake), "blocks")
    np.testing.assert_array_equal(got_counts.numpy(), counts)


@pytest.mark.parametrize("method", ["kdtree", "blocks"])
def test_a_point_a_hair_inside_or_outside_a_radius_counts_as_in_exact_arithmetic(method):
    # 1e-10 of the radius is far below float32's resolution: only the exact recount decides.
    rng = np.random.default_rng(7)
    dim = 8 if method == "kdtree" else 64
    real = 50.0 + rng.normal(size=(40, dim))
    radius = np.sort(distance_matrix(real[:1], real)[0])[5]
    direction = rng.normal(size=dim)
    direction /= np.linalg.norm(direction)
    for scale, inside in ((1 - 1e-10, 1), (1 + 1e-10, 0)):
        fake = real[:1] + scale * radius * direction
        assert int(distance_matrix(real[:1], fake)[0, 0] < radius) == inside
        radii = knn_radii(torch.from_numpy(real), 5, method)
        assert radii[0].item() == radius
        counts = count_within(torch.from_numpy(real), radii, torch.from_numpy(fake), method)
        expected = (distance_matrix(real, fake)[:, 0] < radii.numpy()).astype(int)
        np.testing.assert_array_equal(counts.numpy(), expected)
        assert counts[0].item() == inside


def test_full_precision_matmul_restores_the_users_settings():
    cuda, mkldnn = torch.backends.cuda.matmul, torch.backends.mkldnn.matmul
    saved = cuda.fp32_precision, mkldnn.fp32_precision
    try:
        cuda.fp32_precision, mkldnn.fp32_precision = "tf32", "bf16"
        real, _ = sets(64, ties=None)
        expected = np.sort(distance_matrix(real, real), axis=1)[:, 3]
        np.testing.assert_array_equal(knn_radii(torch.from_numpy(real), 3, "blocks"), expected)
        assert (cuda.fp32_precision, mkldnn.fp32_precision) == ("tf32", "bf16")
        with full_precision_matmul():
            assert (cuda.fp32_precision, mkldnn.fp32_precision) == ("ieee", "ieee")
        assert (cuda.fp32_precision, mkldnn.fp32_precision) == ("tf32", "bf16")
    finally:
        cuda.fp32_precision, mkldnn.fp32_precision = saved


def test_auto_takes_a_kdtree_in_low_dimensions_only_and_bad_settings_are_refused():
    assert resolve_method("auto", 3) == "kdtree"
    assert resolve_method("auto", 8) == "kdtree"
    assert resolve_method("auto", 64) == "blocks"
    assert resolve_method("blocks", 3) == "blocks"
    with pytest.raises(ValueError, match="'auto', 'blocks' or 'kdtree'"):
        resolve_method("faiss", 3)
    with pytest.raises(ValueError, match="block_pairs must be a whole number of at least 1"):
        list(block_slices(4, 4, 0))
    with pytest.raises(ValueError, match="between 1 and the number of points 3"):
        kth_smallest_distance(torch.zeros(2, 2), torch.zeros(3, 2), 4)


def test_block_slices_cover_every_pair_once():
    for n, m, pairs in ((7, 5, 1), (7, 5, 6), (100, 30, 2**20), (9, 9, 4)):
        seen = np.zeros((n, m), int)
        for rows, cols in block_slices(n, m, pairs):
            seen[rows, cols] += 1
            assert (rows.stop - rows.start) * (cols.stop - cols.start) <= max(pairs, 1)
        assert (seen == 1).all()
    seen = np.zeros((10, 10), int)
    for rows, cols in upper_block_slices(10, 9):
        seen[rows, cols] += 1
    assert (np.triu(seen, 1) == np.triu(np.ones((10, 10), int), 1)).all()


def brute_median(x: np.ndarray) -> float:
    """The median of every pair's distance, row by row in torch's float64 arithmetic."""
    t = torch.from_numpy(x)
    d = torch.cat([((t[i + 1 :] - t[i]) ** 2).sum(-1).sqrt() for i in range(len(t) - 1)])
    return float(np.median(d.numpy()))


@pytest.mark.parametrize(
    ("data", "block_pairs"),
    [(d, b) for d in ("random", "ties", "outlier") for b in (2**20, 1000)] + [("wide", 2**20)],
)
def test_median_pairwise_distance_is_the_brute_force_median(data, block_pairs, monkeypatch):
    # 900 rows: 404,550 pairs, more than the 2^18 that are computed exactly without a sample.
    import zoo.metrics.mmd as mmd

    passes = []
    pairs_between = mmd._pairs_between
    monkeypatch.setattr(
        mmd, "_pairs_between", lambda *a: passes.append(a[2:4]) or pairs_between(*a)
    )
    rng = np.random.default_rng(3)
    x = rng.normal(size=(900, {"ties": 2, "wide": 512}.get(data, 16))) + 4.0
    if data == "ties":
        x = np.round(x * 3) / 10  # few distinct distances: the middle ranks sit among equal ones
    if data == "outlier":
        x[0] *= 10
    got = median_pairwise_distance(torch.from_numpy(x), block_pairs)
    assert got == brute_median(x)
    assert got == pytest.approx(float(np.median(pdist(x))), rel=1e-15, abs=0)
    assert len(passes) == 1  # one pass over the pairs, even beside a far point or in 512-D
    small = x[:40]  # every pair exactly
    assert median_pairwise_distance(torch.from_numpy(small)) == brute_median(small)


def test_non_finite_values_are_refused():
    with pytest.raises(ValueError, match="NaN or infinite"):
        median_pairwise_distance(torch.tensor([[0.0, 1.0], [float("nan"), 0.0], [1.0, 1.0]]))
    with pytest.raises(ValueError, match="NaN or infinite"):
        knn_radii(torch.tensor([[0.0], [float("inf")], [1.0]]), 1, "blocks")

"""Generative metrics (MMD^2, Coverage, Density) against explicit computations written here."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch
from scipy.spatial.distance import pdist

import zoo.metrics.prdc as prdc_module
from zoo.metrics import MMD2, Coverage, Density
from zoo.registry import METRICS

# --- references ----------------------------------------------------------------------------


def loop_mmd2(x: np.ndarray, y: np.ndarray, h: float) -> float:
    def k(a, b):
        return math.exp(-float(((a - b) ** 2).sum()) / (2 * h * h))

    n, m = len(x), len(y)
    kxx = sum(k(x[i], x[j]) for i in range(n) for j in range(n) if i != j) / (n * (n - 1))
    kyy = sum(k(y[i], y[j]) for i in range(m) for j in range(m) if i != j) / (m * (m - 1))
    kxy = sum(k(x[i], y[j]) for i in range(n) for j in range(m)) / (n * m)
    return kxx + kyy - 2 * kxy


def brute_prdc(real: np.ndarray, fake: np.ndarray, k: int) -> tuple[float, float]:
    """(coverage, density) as the reference prdc package computes them, with full matrices."""
    d_rr = np.sqrt(((real[:, None] - real[None]) ** 2).sum(-1))
    d_rf = np.sqrt(((real[:, None] - fake[None]) ** 2).sum(-1))
    radii = np.sort(d_rr, axis=1)[:, k]  # the k + 1-th smallest, itself (0) included
    density = (d_rf < radii[:, None]).sum(axis=0).mean() / k
    coverage = (d_rf.min(axis=1) < radii).mean()
    return float(coverage), float(density)


def t(a: np.ndarray) -> torch.Tensor:
    return torch.from_numpy(a)


# --- MMD^2 ---------------------------------------------------------------------------------


def test_mmd2_matches_a_double_loop():
    rng = np.random.default_rng(0)
    x, y = rng.normal(size=(7, 3)), rng.normal(0.5, 1.2, size=(9, 3))
    metric = MMD2(bandwidth=0.8)
    metric.update(t(x[:3]), t(y[:4]))
    metric.update(t(x[3:]), t(y[4:]))
    assert metric.compute().item() == pytest.approx(loop_mmd2(x, y, 0.8), rel=1e-5, abs=1e-7)


def test_mmd2_default_bandwidth_is_the_median_pairwise_target_distance():
    rng = np.random.default_rng(1)
    x, y = rng.normal(size=(8, 4)), rng.normal(size=(10, 4))
    h = float(np.median(pdist(y)))
    default = MMD2()
    default.update(t(x), t(y))
    explicit = MMD2(bandwidth=h)
    explicit.update(t(x), t(y))
    assert default.compute().item() == pytest.approx(explicit.compute().item(), rel=1e-6)
    assert default.compute().item() == pytest.approx(loop_mmd2(x, y, h), rel=1e-5)


def test_mmd2_is_near_zero_for_one_distribution_and_positive_for_shifted_ones():
    rng = np.random.default_rng(2)
    same = MMD2()
    same.update(t(rng.normal(size=(600, 3))), t(rng.normal(size=(600, 3))))
    assert abs(same.compute().item()) < 0.01
    shifted = MMD2()
    shifted.update(t(rng.normal(1.5, 1.0, size=(600, 3))), t(rng.normal(size=(600, 3))))
    assert shifted.compute().item() > 0.2


def test_mmd2_merges_across_processes_like_one_instance():
    rng = np.random.default_rng(3)
    x, y = t(rng.normal(size=(20, 3))), t(rng.normal(0.3, 1.0, size=(16, 3)))
    whole = MMD2()
    whole.update(x, y)
    rank0, rank1 = MMD2(), MMD2()
    rank0.update(x[:12], y[:5])
    rank1.update(x[12:], y[5:])
    rank0.merge_state(rank1)
    assert rank0.compute().item() == pytest.approx(whole.compute().item(), rel=1e-6)


def dense_mmd2(x: np.ndarray, y: np.ndarray, h: float) -> float:
    """The previous implementation's formula: full float64 kernel matrices."""

    def k(a, b):
        return np.exp(-((a[:, None] - b[None]) ** 2).sum(-1) / (2 * h * h))

    def off_diagonal_mean(m):
        return (m.sum() - np.trace(m)) / (len(m) * (len(m) - 1))

    return off_diagonal_mean(k(x, x)) + off_diagonal_mean(k(y, y)) - 2 * k(x, y).mean()


@pytest.mark.parametrize("block_pairs", [2**20, 50, 1])
def test_mmd2_in_64_dimensions_is_the_dense_computation_for_every_block_size(block_pairs):
    rng = np.random.default_rng(8)
    x, y = rng.normal(0.1, 1.05, size=(45, 64)), rng.normal(size=(38, 64))
    metric = MMD2(block_pairs=block_pairs)
    metric.update(t(x), t(y))
    expected = dense_mmd2(x, y, float(np.median(pdist(y))))
    assert expected > 0.005
    assert metric.compute().item() == pytest.approx(expected, rel=1e-5, abs=1e-7)


def test_mmd2_needs_two_samples_per_set():
    metric = MMD2()
    metric.update(torch.zeros(1, 2), torch.randn(5, 2))
    with pytest.raises(ValueError, match="at least 2 samples"):
        metric.compute()


# --- Coverage and Density ------------------------------------------------------------------


@pytest.mark.parametrize("k", [1, 3, 5])
def test_coverage_and_density_match_brute_force(k):
    rng = np.random.default_rng(10 + k)
    real, fake = rng.normal(size=(60, 4)), rng.normal(0.3, 1.1, size=(45, 4))
    coverage, density = Coverage(k=k), Density(k=k)
    for metric in (coverage, density):
        metric.update(t(fake[:20]), t(real[:33]))
        metric.update(t(fake[20:]), t(real[33:]))
    expected_coverage, expected_density = brute_prdc(real, fake, k)
    assert 0 < expected_coverage < 1 and expected_density > 0
    assert coverage.compute().item() == pytest.approx(expected_coverage, rel=1e-6)
    assert density.compute().item() == pytest.approx(expected_density, rel=1e-6)


@pytest.mark.parametrize("dim", [2, 3, 64])
@pytest.mark.parametrize(
    ("method", "block_pairs"), [("auto", 2**20), ("kdtree", 2**20), ("blocks", 7)]
)
def test_coverage_and_density_equal_brute_force_with_ties(dim, method, block_pairs, monkeypatch):
    monkeypatch.setattr(prdc_module, "_last_counts", None)
    rng = np.random.default_rng(dim)
    real, fake = np.round(rng.normal(size=(70, dim)) * 2), np.round(rng.normal(size=(50, dim)) * 2)
    fake[:8] = real[:8]  # fakes on reals: at distance 0, and exactly at others' radii
    coverage = Coverage(k=2, method=method, block_pairs=block_pairs)
    density = Density(k=2, method=method, block_pairs=block_pairs)
    for metric in (coverage, density):
        metric.update(t(fake), t(real))
    expected_coverage, expected_density = brute_prdc(real, fake, 2)
    assert coverage.compute().item() == pytest.approx(expected_coverage, rel=1e-6)
    assert density.compute().item() == pytest.approx(expected_density, rel=1e-6)


def test_coverage_and_density_share_counts_only_for_the_same_sets(monkeypatch):
    radii_computed = []
    knn_radii = prdc_module.knn_radii
    monkeypatch.setattr(
        prdc_module, "knn_radii", lambda *a: radii_computed.append(1) or knn_radii(*a)
    )
    monkeypatch.setattr(prdc_module, "_last_counts", None)
    rng = np.random.default_rng(9)
    real, fake = rng.normal(size=(60, 16)), rng.normal(0.4, 1.0, size=(40, 16))
    other = fake + 0.5
    for k, generated, computed in ((3, fake, 1), (3, other, 2), (4, other, 3), (3, fake, 4)):
        coverage, density = Coverage(k=k), Density(k=k, method="kdtree")
        for metric in (coverage, density):
            metric.update(t(generated), t(real))
        expected_coverage, expected_density = brute_prdc(real, generated, k)
        assert coverage.compute().item() == pytest.approx(expected_coverage, rel=1e-6)
        assert density.compute().item() == pytest.approx(expected_density, rel=1e-6)
        assert len(radii_computed) == computed  # once per sets and k, not once per metric


def test_set_metrics_refuse_non_finite_vectors_and_bad_block_sizes():
    for metric in (Coverage(), Density(), MMD2()):
        with pytest.raises(ValueError, match="preds holds NaN or infinite values"):
            metric.update(torch.tensor([[0.0, float("nan")]]), torch.zeros(6, 2))
    for make in (Coverage, Density, MMD2):
        with pytest.raises(ValueError, match="block_pairs must be a whole number of at least 1"):
            make(block_pairs=0)


def test_fakes_equal_to_reals_cover_everything():
    rng = np.random.default_rng(4)
    real = rng.normal(size=(50, 3))
    coverage = Coverage()
    coverage.update(t(real), t(real))
    assert coverage.compute().item() == 1.0
    # With k = 1 each fake lies strictly inside its own real's ball only: it sits exactly on the
    # radius of the reals whose nearest neighbour it is, which `<` does not count.
    density = Density(k=1)
    density.update(t(real), t(real))
    assert density.compute().item() == 1.0
    for k in (2, 5):
        density = Density(k=k)
        density.update(t(real), t(real))
        assert density.compute().item() == pytest.approx(brute_prdc(real, real, k)[1], rel=1e-6)


def test_far_away_fakes_score_zero():
    rng = np.random.default_rng(5)
    real = rng.normal(size=(30, 2))
    for metric in (Coverage(), Density()):
        metric.update(t(rng.normal(100.0, 1.0, size=(10, 2))), t(real))
        assert metric.compute().item() == 0.0


def test_a_fake_exactly_at_the_radius_is_not_counted():
    real = np.arange(0.0, 12.0, 2.0)[:, None]  # 0, 2, ..., 10: every radius is 2 for k = 1
    for fake, covered, dens in (([12.0], 0.0, 0.0), ([11.5], 1 / 6, 1.0), ([5.0], 2 / 6, 2.0)):
        coverage, density = Coverage(k=1), Density(k=1)
        for metric in (coverage, density):
            metric.update(t(np.array([fake])), t(real))
        assert coverage.compute().item() == pytest.approx(covered)
        assert density.compute().item() == pytest.approx(dens)
    # Pythagorean distances in 3-D: real 0's 2nd nearest other is at exactly 5; a fake at 5 from
    # it and farther from all others counts for nothing.
    real = np.array([[0, 0, 0], [3, 4, 0], [0, 0, 5], [40, 0, 0], [40, 3, 0], [40, 0, 4]], float)
    fake = np.array([[-3.0, 0.0, -4.0]])
    assert brute_prdc(real, fake, 2) == (0.0, 0.0)
    for metric in (Coverage(k=2), Density(k=2)):
        metric.update(t(fake), t(real))
        assert metric.compute().item() == 0.0


def test_coverage_merges_across_processes_like_one_instance():
    rng = np.random.default_rng(6)
    real, fake = t(rng.normal(size=(40, 3))), t(rng.normal(size=(30, 3)))
    whole = Coverage(k=3)
    whole.update(fake, real)
    rank0, rank1 = Coverage(k=3), Coverage(k=3)
    rank0.update(fake[:10], real[:25])
    rank1.update(fake[10:], real[25:])
    rank0.merge_state(rank1)
    assert rank0.compute().item() == pytest.approx(whole.compute().item())
    # After a sync each process holds every "cat" state as one tensor: concatenate them so.
    rank0, rank1 = Density(k=3), Density(k=3)
    rank0.update(fake[:10], real[:25])
    rank1.update(fake[10:], real[25:])
    rank0.preds = torch.cat(rank0.preds + rank1.preds)
    rank0.target = torch.cat(rank0.target + rank1.target)
    whole_density = Density(k=3)
    whole_density.update(fake, real)
    assert rank0.compute().item() == pytest.approx(whole_density.compute().item())


def test_coverage_needs_more_than_k_reals():
    metric = Coverage(k=5)
    metric.update(torch.randn(10, 2), torch.randn(5, 2))
    with pytest.raises(ValueError, match="at least 6"):
        metric.compute()


# --- registry -----------------------------------------------------------------------------


def test_generative_metrics_are_registered():
    assert METRICS.get("mmd2") is MMD2
    assert METRICS.get("coverage") is Coverage
    assert METRICS.get("density") is Density
    assert MMD2.higher_is_better is False
    assert Coverage.higher_is_better is True and Density.higher_is_better is True

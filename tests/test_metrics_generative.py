"""Generative metrics (MMD^2, Coverage, Density) against explicit computations written here."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch
from scipy.spatial.distance import pdist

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

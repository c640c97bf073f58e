"""PointFlow's MMD-CD, COV-CD and 1-NNA against brute-force computations on small clouds."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from zoo.metrics import (
    ChamferDistance,
    CoverageChamfer,
    MMDChamfer,
    OneNearestNeighborAccuracy,
    PointFlowMetrics,
)
from zoo.metrics.point_cloud_sets import pointflow_chamfer


def brute_chamfer(x: np.ndarray, y: np.ndarray) -> float:
    """Squared Euclidean nearest neighbours, mean per direction, the two summed (loops)."""
    d = np.array([[np.sum((p - q) ** 2) for q in y] for p in x])
    return d.min(axis=1).mean() + d.min(axis=0).mean()


def brute_metrics(gen: np.ndarray, ref: np.ndarray) -> dict[str, float]:
    g, r = len(gen), len(ref)
    gr = np.array([[brute_chamfer(a, b) for b in ref] for a in gen])
    mmd = np.mean([gr[:, j].min() for j in range(r)])
    cov = len({int(np.argmin(gr[i])) for i in range(g)}) / r
    clouds = list(gen) + list(ref)
    labels = [1] * g + [0] * r
    correct = 0
    for i, a in enumerate(clouds):
        best, best_label = np.inf, None
        for j, b in enumerate(clouds):
            if i == j:
                continue
            d = brute_chamfer(a, b)
            # a tie with the other set counts as a miss
            if d < best or (d == best and labels[j] != labels[i]):
                best, best_label = d, labels[j]
        correct += best_label == labels[i]
    return {"mmd_cd": mmd, "cov_cd": cov, "1nna_cd": correct / (g + r)}


@pytest.fixture
def clouds():
    rng = np.random.default_rng(0)
    gen = rng.normal(size=(5, 12, 3)).astype(np.float32)
    ref = (rng.normal(size=(4, 10, 3)) + 0.3).astype(np.float32)
    return gen, ref


def test_pointflow_chamfer_is_the_summed_squared_nearest_neighbour_mean(clouds):
    gen, ref = clouds
    d = pointflow_chamfer(torch.from_numpy(gen), torch.from_numpy(ref), chunk=2)
    expected = [[brute_chamfer(a, b) for b in ref] for a in gen]
    np.testing.assert_allclose(d.numpy(), expected, rtol=1e-4)


def test_set_metrics_agree_with_brute_force(clouds):
    gen, ref = clouds
    expected = brute_metrics(gen, ref)
    together = PointFlowMetrics()
    singles = {
        "mmd_cd": MMDChamfer(),
        "cov_cd": CoverageChamfer(),
        "1nna_cd": OneNearestNeighborAccuracy(),
    }
    for metric in (together, *singles.values()):
        # two updates, the reference set arriving in another split than the generated one
        metric.update(torch.from_numpy(gen[:3]), torch.from_numpy(ref[:1]))
        metric.update(torch.from_numpy(gen[3:]), torch.from_numpy(ref[1:]))
    values = together.compute()
    for name, value in expected.items():
        assert float(values[name]) == pytest.approx(value, rel=1e-4), name
        assert float(singles[name].compute()) == pytest.approx(value, rel=1e-4), name


def test_identical_sets_are_fully_covered_and_indistinguishable(clouds):
    _, ref = clouds
    metric = PointFlowMetrics()
    metric.update(torch.from_numpy(ref), torch.from_numpy(ref))
    values = metric.compute()
    assert float(values["mmd_cd"]) == pytest.approx(0.0, abs=1e-5)  # float32 products
    assert float(values["cov_cd"]) == 1.0
    # each cloud's nearest other is its copy in the other set: every one a miss
    assert float(values["1nna_cd"]) == 0.0


def test_chamfer_conventions_differ_as_documented(clouds):
    """zoo's ChamferDistance is Euclidean with the directions averaged; PointFlow's squared and
    summed: on a pair of single points at distance 2 they read 2 and 8."""
    a, b = torch.zeros(1, 1, 3), torch.tensor([[[2.0, 0, 0]]])
    zoo_cd = ChamferDistance()
    zoo_cd.update(a, b)
    assert float(zoo_cd.compute()) == pytest.approx(2.0)
    assert float(pointflow_chamfer(a, b)[0, 0]) == pytest.approx(8.0)


def test_bad_clouds_and_empty_sets_are_refused():
    metric = MMDChamfer()
    with pytest.raises(ValueError, match=r"\(B, N, 3\)"):
        metric.update(torch.zeros(2, 5), torch.zeros(2, 5, 3))
    with pytest.raises(ValueError, match="needs generated and reference"):
        metric.compute()

"""PointFlow's distribution metrics over sets of point clouds: MMD-CD, COV-CD and 1-NNA.

Yang, Huang, Hao, Liu, Belongie and Hariharan, "PointFlow: 3D Point Cloud Generation with
Continuous Normalizing Flows", ICCV 2019 (after Achlioptas et al. 2018): a set of generated
clouds is compared with a set of reference clouds through the Chamfer distance of every pair.

The Chamfer distance here is PointFlow's, so that the metrics have the literature's definitions
(PointFlow also normalises each cloud's scale first; zoo leaves that to the caller):
squared Euclidean nearest-neighbour distances, averaged over the points in each direction, the
two directions **summed**:

    CD(X, Y) = mean_x min_y |x - y|^2 + mean_y min_x |x - y|^2

zoo's :class:`~zoo.metrics.ChamferDistance` (the tactile-exploration paper's shape metric) is
Occupancy Networks' Chamfer-L1 instead: Euclidean (not squared), the two directions averaged.

- **MMD-CD** (minimum matching distance, lower is better): for each reference cloud the CD to
  its nearest generated cloud, averaged over the references: fidelity.
- **COV-CD** (coverage, higher is better): the share of reference clouds that are the nearest
  reference of at least one generated cloud: diversity.
- **1-NNA** (1-nearest-neighbour accuracy, 0.5 is best): the leave-one-out accuracy of a 1-NN
  classifier telling generated from reference clouds in their union; 1 when the sets are
  apart, 0.5 when they are indistinguishable, below 0.5 when each generated cloud sits on a
  reference one (a tie between a same-set and an other-set neighbour counts as a miss).

``update(preds, target)``: ``preds (B, N, 3)`` generated clouds and ``target (B', M, 3)``
reference clouds, each call adding to both sets (either may be empty). The sets are gathered
over processes (``dist_reduce_fx="cat"``), a process without clouds included.
"""

from __future__ import annotations

from typing import Any

import torch

from zoo.metrics.pairwise import augmented, full_precision_matmul
from zoo.metrics.vector_sets import VectorSetMetric
from zoo.registry import METRICS


def pointflow_chamfer(a: torch.Tensor, b: torch.Tensor, chunk: int = 2) -> torch.Tensor:
    """PointFlow's Chamfer distance of every pair: ``a (P, N, 3)``, ``b (Q, M, 3)`` ->
    ``(P, Q)`` float64 (module docstring).

    The squared distances of a pair come from one float32 matrix product of augmented
    coordinates (:func:`zoo.metrics.pairwise.augmented`) on the clouds' device, for blocks of
    ``chunk x chunk`` pairs (``chunk**2 * N * M * 4`` bytes at a time).
    """
    out = torch.empty(len(a), len(b), dtype=torch.float64, device=a.device)
    left, _ = augmented(a.float())
    _, right = augmented(b.float())
    with full_precision_matmul():
        for i in range(0, len(a), chunk):
            x = left[i : i + chunk, None]  # (c, 1, N, 5)
            for j in range(0, len(b), chunk):
                d = torch.matmul(x, right[None, j : j + chunk].mT).clamp_(min=0)
                both = d.amin(dim=3).mean(dim=2) + d.amin(dim=2).mean(dim=2)  # (c, c')
                out[i : i + chunk, j : j + chunk] = both.double()
    return out


def mmd_from_distances(gen_ref: torch.Tensor) -> torch.Tensor:
    """MMD-CD from the ``(G, R)`` distances: mean over references of the nearest generated."""
    return gen_ref.min(dim=0).values.mean()


def coverage_from_distances(gen_ref: torch.Tensor) -> torch.Tensor:
    """COV-CD from the ``(G, R)`` distances: share of references that some generated cloud
    has as its nearest."""
    matched = gen_ref.argmin(dim=1).unique()
    return torch.tensor(len(matched) / gen_ref.shape[1], dtype=torch.float64)


def one_nna_from_distances(
    gen_ref: torch.Tensor, gen_gen: torch.Tensor, ref_ref: torch.Tensor
) -> torch.Tensor:
    """1-NNA from the three distance matrices ``(G, R)``, ``(G, G)``, ``(R, R)``."""
    n_gen = len(gen_gen)
    top = torch.cat([gen_gen, gen_ref], dim=1)
    bottom = torch.cat([gen_ref.T, ref_ref], dim=1)
    d = torch.cat([top, bottom]).clone()
    d.fill_diagonal_(float("inf"))  # leave one out
    labels = torch.cat([torch.ones(n_gen), torch.zeros(len(ref_ref))]).to(d.device)
    # a tie between a same-set and an other-set neighbour counts as a miss
    same = labels[:, None] == labels[None, :]
    nearest_same = torch.where(same, d, torch.inf).min(dim=1).values
    nearest_other = torch.where(~same, d, torch.inf).min(dim=1).values
    correct = nearest_same < nearest_other
    return correct.double().mean()


class PointCloudSetMetric(VectorSetMetric):
    """Base of the set metrics: keeps every generated and reference cloud (module docstring).

    Each cloud is kept as one vector of its ``N * 3`` coordinates in the sets of
    :class:`~zoo.metrics.vector_sets.VectorSetMetric`, so that a process that saw no cloud
    takes part in the gathering as any other: the clouds of one set have the same number of
    points.

    Args:
        chunk: the side of the blocks of pairs computed at a time (:func:`pointflow_chamfer`).
    """

    def __init__(self, chunk: int = 2, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.chunk = chunk
        self.add_set_state("generated")
        self.add_set_state("reference")

    def update(self, preds: torch.Tensor, target: torch.Tensor) -> None:
        for name, state, clouds in (("preds", "generated", preds), ("target", "reference", target)):
            if clouds.dim() != 3 or clouds.shape[-1] != 3:
                raise ValueError(
                    f"{name} must be point clouds (B, N, 3), got {tuple(clouds.shape)}"
                )
            kept = self.gathered_set(state)
            if len(clouds) and kept.numel() and kept.shape[1] != clouds[0].numel():
                raise ValueError(
                    f"{name} clouds have {clouds.shape[1]} points but earlier ones "
                    f"{kept.shape[1] // 3}: every cloud of a set needs as many"
                )
            if len(clouds):
                self.append_set(state, clouds.flatten(1))

    def _sets(self) -> tuple[torch.Tensor, torch.Tensor]:
        gen, ref = self.gathered_set("generated"), self.gathered_set("reference")
        if not len(gen) or not len(ref):
            raise ValueError(f"{type(self).__name__} needs generated and reference clouds")
        return gen.view(len(gen), -1, 3), ref.view(len(ref), -1, 3)


@METRICS.register("mmd_cd")
class MMDChamfer(PointCloudSetMetric):
    """MMD-CD (module docstring); lower is better.

    Example:
        >>> metric = MMDChamfer()
        >>> cloud = torch.zeros(1, 4, 3)
        >>> metric.update(cloud, cloud + torch.tensor([1.0, 0, 0]))
        >>> metric.compute()
        tensor(2., dtype=torch.float64)
    """

    higher_is_better = False

    def compute(self) -> torch.Tensor:
        gen, ref = self._sets()
        return mmd_from_distances(pointflow_chamfer(gen, ref, self.chunk))


@METRICS.register("cov_cd")
class CoverageChamfer(PointCloudSetMetric):
    """COV-CD (module docstring); higher is better."""

    higher_is_better = True

    def compute(self) -> torch.Tensor:
        gen, ref = self._sets()
        return coverage_from_distances(pointflow_chamfer(gen, ref, self.chunk))


@METRICS.register("one_nna_cd")
class OneNearestNeighborAccuracy(PointCloudSetMetric):
    """1-NNA over the Chamfer distance (module docstring); 0.5 is best, so neither higher nor
    lower is better (``higher_is_better = None``): above 0.5 the sets are apart, below it the
    generated clouds sit on the reference ones (a copy, a reconstruction of each)."""

    higher_is_better = None

    def compute(self) -> torch.Tensor:
        gen, ref = self._sets()
        return one_nna_from_distances(
            pointflow_chamfer(gen, ref, self.chunk),
            pointflow_chamfer(gen, gen, self.chunk),
            pointflow_chamfer(ref, ref, self.chunk),
        )


class PointFlowMetrics(PointCloudSetMetric):
    """MMD-CD, COV-CD and 1-NNA at once, each pair's distance computed once:
    ``compute() -> {"mmd_cd", "cov_cd", "1nna_cd"}``."""

    def compute(self) -> dict[str, torch.Tensor]:
        gen, ref = self._sets()
        gen_ref = pointflow_chamfer(gen, ref, self.chunk)
        return {
            "mmd_cd": mmd_from_distances(gen_ref),
            "cov_cd": coverage_from_distances(gen_ref),
            "1nna_cd": one_nna_from_distances(
                gen_ref,
                pointflow_chamfer(gen, gen, self.chunk),
                pointflow_chamfer(ref, ref, self.chunk),
            ),
        }

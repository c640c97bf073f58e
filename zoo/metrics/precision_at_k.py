"""Precision@k of ranked grasp candidates: of each shape's ``k`` best-scored candidates, the share
that succeed (the pre-grasp paper, Appendix B.3), averaged over shapes."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import torch

from zoo.metrics.vector_sets import VectorSetMetric
from zoo.registry import METRICS


@METRICS.register("precision_at_k")
class PrecisionAtK(VectorSetMetric):
    """Precision@k for several ``k``, per shape, then averaged over shapes.

    A shape's candidates are ranked by ``scores`` (highest first; ties in the order of
    ``tiebreak`` where given, else of the slots: :func:`rank_candidates`); its precision@k is the share of successes among the first ``min(k, n)`` of its
    ``n`` candidates. A shape without a candidate has none and is left out of the mean.
    :meth:`per_shape` returns each shape's values, ordered by ``index``, for paired
    comparisons of two rankers on the same shapes (:func:`zoo.metrics.paired_bootstrap`).

    Args:
        ks: the ``k`` values (each >= 1).

    Example:
        >>> m = PrecisionAtK(ks=(1, 2))
        >>> m.update(torch.tensor([[0.9, 0.1, 0.5]]), torch.tensor([[True, False, False]]),
        ...          torch.ones(1, 3, dtype=torch.bool))
        >>> m.compute().tolist()
        [1.0, 0.5]
    """

    higher_is_better = True

    def __init__(self, ks: Sequence[int] = (1, 5, 10), **kwargs: Any) -> None:
        super().__init__(**kwargs)
        ks = tuple(int(k) for k in ks)
        if not ks or min(ks) < 1:
            raise ValueError(f"precision@k needs k >= 1, got {list(ks)}")
        self.ks = ks
        self.add_set_state("rows")

    def update(
        self,
        scores: torch.Tensor,
        success: torch.Tensor,
        mask: torch.Tensor,
        index: torch.Tensor | None = None,
        tiebreak: torch.Tensor | None = None,
    ) -> None:
        """Args:
        scores: ``(B, C)`` the ranker's scores of each shape's candidate slots.
        success: ``(B, C)`` bool, whether each candidate succeeds.
        mask: ``(B, C)`` bool, which slots hold a candidate.
        index: ``(B,)`` the shapes' indices (for :meth:`per_shape`; default 0, 1, ...).
        tiebreak: ``(B, C)`` the order among equal scores, highest first (a seeded random
            order, so that a ranker with ties is not credited with the slots' order).
        """
        if scores.shape != success.shape or scores.shape != mask.shape or scores.ndim != 2:
            raise ValueError(
                f"scores, success and mask must be (B, C) alike, got {tuple(scores.shape)}, "
                f"{tuple(success.shape)}, {tuple(mask.shape)}"
            )
        order = rank_candidates(scores, mask, tiebreak)
        hits = torch.gather(success & mask, 1, order).float()
        n = mask.sum(dim=1)
        values = []
        for k in self.ks:
            top = torch.minimum(n, torch.tensor(k, device=n.device))
            got = hits[:, :k].sum(dim=1)
            values.append(torch.where(top > 0, got / top.clamp(min=1), torch.nan))
        if index is None:
            index = torch.arange(len(scores), device=scores.device)
        self.append_set("rows", torch.stack([index.to(scores.device).float(), *values], dim=1))

    def per_shape(self) -> torch.Tensor:
        """``(S, len(ks))`` each shape's precision@k (NaN: no candidate), ordered by index."""
        rows = self.gathered_set("rows")
        if rows.numel() == 0:
            return torch.zeros(0, len(self.ks), dtype=torch.float64, device=self.device)
        return rows[torch.argsort(rows[:, 0])][:, 1:]

    def compute(self) -> torch.Tensor:
        """``(len(ks),)`` the mean over shapes with a candidate (torchmetrics makes a single
        ``k``'s a 0-dim tensor)."""
        values = self.per_shape()
        return (
            torch.nanmean(values, dim=0) if len(values) else torch.full((len(self.ks),), torch.nan)
        )


def rank_candidates(
    scores: torch.Tensor, mask: torch.Tensor, tiebreak: torch.Tensor | None = None
) -> torch.Tensor:
    """Each row's slots ``(B, C)`` from the best score to the worst, masked-out slots last;
    equal scores in the order of ``tiebreak`` (highest first), else of the slots."""
    order = torch.arange(scores.shape[1], device=scores.device).expand_as(scores)
    if tiebreak is not None:
        order = torch.sort(tiebreak, dim=1, descending=True, stable=True).indices
    ranked = torch.where(mask, scores.float(), torch.full_like(scores.float(), -torch.inf))
    second = torch.sort(torch.gather(ranked, 1, order), dim=1, descending=True, stable=True)
    return torch.gather(order, 1, second.indices)

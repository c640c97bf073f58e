"""The common part of metrics that compute a statistic of whole sets of vectors."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import torch
import torch.distributed as dist
from torchmetrics import Metric
from torchmetrics.utilities import dim_zero_cat
from torchmetrics.utilities.distributed import gather_all_tensors


class VectorSetMetric(Metric):
    """Base class: list states of ``(N_i, D)`` float64 vector sets, concatenated across processes.

    A set statistic (MMD, k-NN radii, a mean over shapes followed by a spread) is computed only
    from the whole set, so each set is kept as a ``"cat"`` list state and ``compute`` sees every
    process's vectors, rank by rank. Vectors are stored as float64 whatever their input dtype, so
    that every rank gathers the same dtype.

    A process that received no vectors takes part with an empty ``(0, D)`` set. torchmetrics'
    own stand-in for an empty list state is a 1-D tensor of the metric's default dtype, which
    does not match the other ranks' ``(N, D)`` float64 tensors in the all-gather (gloo aborts
    the process); so before each sync the ranks agree on ``D`` (one all-reduce of the widths)
    and an empty set becomes ``(0, D)``. The local states are restored after ``compute`` as
    usual.
    """

    is_differentiable = False
    full_state_update = False

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self._set_names: list[str] = []

    def add_set_state(self, name: str) -> None:
        """Add the list state ``name`` of vector sets."""
        self.add_state(name, default=[], dist_reduce_fx="cat")
        self._set_names.append(name)

    def append_set(self, name: str, vectors: torch.Tensor) -> None:
        """Add ``vectors (N, D)`` to the set ``name`` (detached, float64)."""
        getattr(self, name).append(vectors.detach().to(torch.float64))

    def check_features(self, name: str, vectors: torch.Tensor) -> torch.Tensor:
        """``vectors`` when it is a finite ``(N, D)`` set; a ValueError naming the metric and
        the input otherwise (a distance to NaN or infinity is not defined)."""
        owner = type(self).__name__
        if vectors.ndim != 2:
            raise ValueError(
                f"{owner}: {name} must be a set of vectors (N, D), got shape {tuple(vectors.shape)}"
            )
        if not torch.isfinite(vectors).all():
            raise ValueError(
                f"{owner}: {name} holds NaN or infinite values; pass finite vectors (drop the "
                "diverged samples first)"
            )
        return vectors

    def check_same_width(self, preds: torch.Tensor, target: torch.Tensor) -> None:
        """A ValueError naming the metric unless the gathered ``preds (N, D)`` and
        ``target (M, D)`` sets have the same ``D``."""
        if preds.shape[1] != target.shape[1]:
            raise ValueError(
                f"{type(self).__name__}: preds have dimension {preds.shape[1]} and target "
                f"{target.shape[1]}; they must match"
            )

    def gathered_set(self, name: str) -> torch.Tensor:
        """The set ``name`` as one ``(N, D)`` float64 tensor (every process's vectors after a
        sync); ``(0, 0)`` when it is empty."""
        state = getattr(self, name)
        if isinstance(state, torch.Tensor):  # already concatenated by a sync across processes
            return state.to(torch.float64)
        parts = [s for s in state if s.numel()]
        if not parts:
            return torch.zeros(0, _width(state), dtype=torch.float64, device=self.device)
        return dim_zero_cat(parts).to(torch.float64)

    def _sync_dist(
        self, dist_sync_fn: Callable = gather_all_tensors, process_group: Any | None = None
    ) -> None:
        """torchmetrics' sync, with every empty set replaced by ``(0, D)`` first (class doc)."""
        widths = torch.tensor(
            [_width(getattr(self, n)) for n in self._set_names], device=self.device
        )
        if len(widths):
            dist.all_reduce(widths, op=dist.ReduceOp.MAX, group=process_group or self.process_group)
        for name, width in zip(self._set_names, widths.tolist(), strict=True):
            state = getattr(self, name)
            if isinstance(state, list) and not any(s.numel() for s in state):
                empty = torch.zeros(0, width, dtype=torch.float64, device=self.device)
                setattr(self, name, [empty])
        super()._sync_dist(dist_sync_fn, process_group=process_group)


def _width(state: list[torch.Tensor] | torch.Tensor) -> int:
    """``D`` of a set state, 0 for one with no ``(N, D)`` tensor."""
    tensors = [state] if isinstance(state, torch.Tensor) else state
    return max((t.shape[-1] for t in tensors if t.ndim == 2), default=0)

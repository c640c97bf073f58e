"""One rule for every task's optimisers and their learning-rate schedule.

A task lists its optimisers in :meth:`zoo.tasks.Task.optimizer_specs` (one AdamW over its
trainable parameters at ``task.lr`` and ``task.weight_decay`` unless it says otherwise; a GAN
names two, ``critic`` and ``generator``). Every task takes the recipe's ``task.lr_schedule``
(``constant`` or ``cosine``) and ``task.warmup_steps``, applied to each of its optimisers, one
scheduler step a batch (:mod:`zoo.tasks.lr_schedule`); the recipe keys stay flat
(``task.lr``, ``task.lr_critic``, ...), as each task's constructor names them.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any, Literal

import torch
from torch import nn

from zoo.tasks.lr_schedule import LRSchedule, check_lr_schedule, lr_factor

OptimizerKind = Literal["adamw", "adam"]


@dataclass(frozen=True)
class OptimizerSpec:
    """One optimiser of a task.

    Attributes:
        name: what the task calls it (``"model"``; a GAN's ``"critic"`` and ``"generator"``).
        parameters: what it trains.
        lr: its learning rate before the schedule.
        weight_decay: its weight decay.
        kind: ``"adamw"`` (decoupled weight decay) or ``"adam"`` (L2 in the gradient).
        betas: Adam's ``(β₁, β₂)``.
        fused: torch's fused kernel, where every parameter is on the CPU or a CUDA device.
    """

    name: str
    parameters: Sequence[nn.Parameter]
    lr: float
    weight_decay: float = 0.0
    kind: OptimizerKind = "adamw"
    betas: tuple[float, float] = (0.9, 0.999)
    fused: bool = False

    def build(self) -> torch.optim.Optimizer:
        """The torch optimiser."""
        params = list(self.parameters)
        extra: dict[str, Any] = {}
        if self.fused and all(p.device.type in ("cpu", "cuda") for p in params):
            extra["fused"] = True
        optimizer = {"adamw": torch.optim.AdamW, "adam": torch.optim.Adam}[self.kind]
        return optimizer(
            params, lr=self.lr, weight_decay=self.weight_decay, betas=self.betas, **extra
        )


def trainable(parameters: Iterable[nn.Parameter]) -> list[nn.Parameter]:
    """The parameters that get gradients (a frozen autoencoder's do not)."""
    return [p for p in parameters if p.requires_grad]


def configure(
    specs: Sequence[OptimizerSpec],
    schedule: LRSchedule,
    warmup_steps: int,
    total_steps: float,
) -> Any:
    """What ``configure_optimizers`` returns for ``specs``: the optimiser alone (one, at a
    constant rate without warmup), the list of them, or with a per-step ``LambdaLR`` of
    :func:`~zoo.tasks.lr_schedule.lr_factor` each. ``total_steps`` is the trainer's
    ``estimated_stepping_batches`` (``inf`` when nothing bounds the run).

    Raises:
        RecipeError: two optimisers of one name, an unknown schedule or a negative warmup, or
            a cosine schedule without a step budget (``trainer.max_steps: -1``).
    """
    from zoo.errors import RecipeError

    names = [s.name for s in specs]
    if len(set(names)) != len(names):
        raise RecipeError(f"a task's optimisers need distinct names, got {names}")
    check_lr_schedule(schedule, warmup_steps)
    optimizers = [s.build() for s in specs]
    if schedule == "constant" and warmup_steps == 0:
        return optimizers[0] if len(optimizers) == 1 else optimizers
    if schedule == "cosine" and not (0 <= total_steps < math.inf):
        raise RecipeError(
            "task.lr_schedule: cosine decays over trainer.max_steps; set trainer.max_steps "
            "or use lr_schedule: constant"
        )

    total = int(total_steps) if schedule == "cosine" else 0

    def factor(step: int) -> float:
        return lr_factor(step, total, schedule, warmup_steps)

    configs = [
        {
            "optimizer": opt,
            "lr_scheduler": {
                "scheduler": torch.optim.lr_scheduler.LambdaLR(opt, factor),
                "interval": "step",
            },
        }
        for opt in optimizers
    ]
    return configs[0] if len(configs) == 1 else configs

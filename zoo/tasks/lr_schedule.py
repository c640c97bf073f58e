"""Learning-rate schedules of a task's optimiser: ``constant`` or ``cosine`` with a linear warmup.

A constant learning rate leaves the last weights wherever the last few noisy steps put them,
so two runs that differ only in data order can end far apart; a cosine decay to zero settles
them (issue 19: the occupancy VAE's val IoU spread 0.51–0.63 over data orders at a constant
rate). The schedule steps once a batch, over the run's ``trainer.max_steps``.
"""

from __future__ import annotations

import math
from typing import Literal

from zoo.errors import RecipeError

LRSchedule = Literal["constant", "cosine"]


def check_lr_schedule(schedule: str, warmup_steps: int) -> None:
    """Raise :class:`~zoo.errors.RecipeError` for an unknown schedule or a negative warmup."""
    if schedule not in ("constant", "cosine"):
        raise RecipeError(f"task.lr_schedule must be 'constant' or 'cosine', got {schedule!r}")
    if warmup_steps < 0:
        raise RecipeError(f"task.warmup_steps must be >= 0, got {warmup_steps}")


def lr_factor(step: int, total_steps: int, schedule: LRSchedule, warmup_steps: int) -> float:
    """The multiple of the base learning rate at ``step`` (0-based) of ``total_steps``.

    ``constant``: 1 after the warmup. ``cosine``: from 1 after the warmup down to 0 at
    ``total_steps`` along half a cosine. The warmup ramps linearly from ``1 / warmup_steps``.

    Example:
        >>> [round(lr_factor(s, 4, "cosine", 0), 3) for s in range(5)]
        [1.0, 0.854, 0.5, 0.146, 0.0]
    """
    if step < warmup_steps:
        return (step + 1) / warmup_steps
    if schedule == "constant":
        return 1.0
    span = max(1, total_steps - warmup_steps)
    progress = min(1.0, (step - warmup_steps) / span)
    return 0.5 * (1.0 + math.cos(math.pi * progress))

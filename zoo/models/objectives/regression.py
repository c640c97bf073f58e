"""Deterministic regression of the latent, registered as ``objective/regression``.

The seed issue's "deterministic regressor" baseline: the same denoiser network, given a zero
input and ``t = 0``, is trained to map the condition straight to the latent with a mean squared
error. It is the point estimate (the conditional mean) that the generative objectives are
compared with.
"""

from __future__ import annotations

from typing import Any

import torch
import torch.nn.functional as F
from torch import nn

from zoo.models.item_random import Random
from zoo.models.objectives.base import Objective
from zoo.registry import OBJECTIVES


@OBJECTIVES.register("regression")
class Regression(Objective):
    """The deterministic regressor baseline (condition -> latent), with any denoiser network.

    ``loss = mse(denoiser(zeros_like(x1), t = 0, cond), x1)``; ``sample`` returns
    ``denoiser(zeros, 0, cond)`` whatever ``steps`` and ``x0`` (``x0`` only gives the shape, as
    ``shape`` does when ``x0`` is ``None``). Without a condition it learns the data mean.

    There is no source: the denoiser always sees ``t = 0``.

    Shapes: ``x1 (B, ...)`` of any shape, ``cond`` handed to the denoiser; samples ``x1``'s
    shape (given by ``x0`` or ``shape``).

    Example:
        >>> reg = Regression()
        >>> net = lambda x, t, cond: x + cond
        >>> reg.loss(net, torch.ones(2, 3), torch.ones(2, 3))
        tensor(0.)
    """

    row_label = "regressor"
    deterministic = True

    def __init__(self) -> None:  # no settings: unknown keys get the registry's error
        super().__init__()

    def loss(
        self,
        denoiser: nn.Module,
        x1: torch.Tensor,
        cond: Any,
        x0: torch.Tensor | None = None,
        rng: Random | None = None,
    ) -> torch.Tensor:
        x = torch.zeros_like(x1)
        return F.mse_loss(denoiser(x, x.new_zeros(len(x)), cond), x1)

    @torch.no_grad()
    def sample(
        self,
        denoiser: nn.Module,
        cond: Any,
        steps: int,
        x0: torch.Tensor | None = None,
        shape: tuple[int, ...] | None = None,
        rng: Random | None = None,
    ) -> torch.Tensor:
        if x0 is not None:
            x = torch.zeros_like(x0)
        elif shape is not None:
            param = next(denoiser.parameters(), None)
            x = torch.zeros(shape, device=param.device if param is not None else None)
        else:
            raise ValueError("give x0 or the shape of the samples")
        return denoiser(x, x.new_zeros(len(x)), cond)

"""Conditional flow matching, registered as ``objective/flow_matching``.

Lipman, Chen, Ben-Hamu, Nickel and Le, "Flow Matching for Generative Modeling", ICLR 2023: the
network regresses the velocity of the optimal-transport path between a source sample and the
data, and sampling integrates that velocity field.
"""

from __future__ import annotations

from typing import Any, Literal

import torch
import torch.nn.functional as F
from torch import nn

from zoo.models.item_random import GLOBAL, Random
from zoo.models.objectives.base import Objective, source_noise
from zoo.registry import OBJECTIVES


@OBJECTIVES.register("flow_matching")
class FlowMatching(Objective):
    """Conditional flow matching with the optimal-transport path (Lipman et al. 2023).

    ``x_t = (1 - (1 - sigma_min) t) x0 + t x1`` and the network regresses the velocity
    ``u = x1 - (1 - sigma_min) x0`` (mean squared error), with ``t ~ U(0, 1)`` or, with
    ``time_sampling: logit_normal``, ``t = sigmoid(n)``, ``n ~ N(0, 1)`` (Esser et al., "Scaling
    Rectified Flow Transformers", 2024: more training on the middle of the path, where the
    velocity is hardest to predict). Sampling integrates
    ``dx/dt = v(x, t, cond)`` from ``t = 0`` (the source) to ``t = 1`` (the data) with Euler or
    Heun steps.

    Args:
        sigma_min: width of the path at ``t = 1`` (0: straight lines between the pair).
        sampler: ``euler`` (one network call a step) or ``heun`` (two).
        time_sampling: the training times' distribution, ``uniform`` or ``logit_normal``.

    Shapes: ``x1 (B, ...)`` of any shape, ``x0`` the same, ``cond`` handed to the denoiser;
    samples ``x1``'s shape.

    Example:
        >>> fm = FlowMatching()
        >>> x0, x1 = torch.zeros(2, 3), torch.ones(2, 3)
        >>> t, xt, u = fm.pair(x0, x1, torch.tensor([0.25, 0.5]))
        >>> xt[:, 0], u[0]
        (tensor([0.2500, 0.5000]), tensor([1., 1., 1.]))
    """

    row_label = "flow"

    def __init__(
        self,
        sigma_min: float = 0.0,
        sampler: Literal["euler", "heun"] = "euler",
        time_sampling: Literal["uniform", "logit_normal"] = "uniform",
    ) -> None:
        super().__init__()
        if time_sampling not in ("uniform", "logit_normal"):
            raise ValueError(
                f"time_sampling must be 'uniform' or 'logit_normal', got {time_sampling!r}"
            )
        self.time_sampling = time_sampling
        if sampler not in ("euler", "heun"):
            raise ValueError(f"sampler must be 'euler' or 'heun', got {sampler!r}")
        if not 0 <= sigma_min < 1:
            raise ValueError(f"sigma_min must be in [0, 1), got {sigma_min}")
        self.sigma_min = sigma_min
        self.sampler = sampler

    def pair(
        self, x0: torch.Tensor, x1: torch.Tensor, t: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """``(t, x_t, target velocity)`` for sources ``x0``, data ``x1`` and times ``t (B,)``."""
        tb = t.view(-1, *([1] * (x1.dim() - 1)))
        xt = (1 - (1 - self.sigma_min) * tb) * x0 + tb * x1
        return t, xt, x1 - (1 - self.sigma_min) * x0

    def training_times(self, n: int, like: torch.Tensor, rng: Random) -> torch.Tensor:
        """``(n,)`` training times in ``(0, 1)`` from :attr:`time_sampling`, drawn from ``rng``."""
        if self.time_sampling == "uniform":
            return rng.rand((n,), like.device, like.dtype)
        return torch.sigmoid(rng.randn_like(like.new_empty(n)))

    def loss(
        self,
        denoiser: nn.Module,
        x1: torch.Tensor,
        cond: Any,
        x0: torch.Tensor | None = None,
        rng: Random | None = None,
    ) -> torch.Tensor:
        rng = GLOBAL if rng is None else rng
        x0 = rng.randn_like(x1) if x0 is None else x0
        t = self.training_times(len(x1), x1, rng)
        t, xt, target = self.pair(x0, x1, t)
        return F.mse_loss(denoiser(xt, t, cond), target)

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
        x0 = source_noise(denoiser, x0, shape, rng)
        if steps < 1:
            raise ValueError(f"steps must be >= 1, got {steps}")
        x, dt = x0, 1.0 / steps
        for i in range(steps):
            t = torch.full((len(x),), i * dt, device=x.device, dtype=x.dtype)
            v = denoiser(x, t, cond)
            if self.sampler == "heun" and i < steps - 1:
                x_euler = x + dt * v
                v = 0.5 * (v + denoiser(x_euler, t + dt, cond))
            x = x + dt * v
        return x

"""EDM: the preconditioned diffusion of Karras et al., registered as ``objective/edm``.

Karras, Aittala, Aila and Laine, "Elucidating the Design Space of Diffusion-Based Generative
Models", NeurIPS 2022: preconditioning of the network (Table 1), the log-normal training noise
distribution and loss weight, and the deterministic Heun sampler (Algorithm 1) on the
``sigma_i`` schedule with exponent ``rho``.
"""

from __future__ import annotations

import math
from typing import Any

import torch
from torch import nn

from zoo.models.item_random import GLOBAL, Random
from zoo.models.objectives.base import Objective, source_noise
from zoo.registry import OBJECTIVES


@OBJECTIVES.register("edm")
class EDM(Objective):
    """Karras et al.'s preconditioned diffusion ("EDM") with the deterministic Heun sampler.

    The noised data is ``x = x1 + sigma * eps`` and the denoised estimate is
    ``D(x; sigma) = c_skip x + c_out F(c_in x, t)`` with ``F`` the denoiser,
    ``c_skip = sd^2 / (sigma^2 + sd^2)``, ``c_out = sigma sd / sqrt(sigma^2 + sd^2)``,
    ``c_in = 1 / sqrt(sigma^2 + sd^2)`` (``sd`` is ``sigma_data``). Training draws
    ``ln sigma ~ N(p_mean, p_std^2)`` (clamped to ``[sigma_min, sigma_max]``) and minimises
    ``lambda(sigma) |D(x; sigma) - x1|^2`` with ``lambda = (sigma^2 + sd^2) / (sigma sd)^2``.

    The paper's noise input ``c_noise = ln(sigma) / 4`` is replaced by its affine map onto
    [0, 1], ``t = (ln sigma - ln sigma_min) / (ln sigma_max - ln sigma_min)``, so that every
    denoiser sees ``t`` in [0, 1] (``t`` is a monotone function of ``c_noise``, so it carries the
    same information).

    Sampling is Algorithm 1 of the paper: ``steps`` Heun steps on
    ``sigma_i = (sigma_max^(1/rho) + i / (N - 1) (sigma_min^(1/rho) - sigma_max^(1/rho)))^rho``,
    ``i < N = steps``, then ``sigma_N = 0``; the last step (to 0) is a plain Euler step. It
    starts at ``x = sigma_max * x0``.

    The source ``x0``, when given (a warm start, designed for flow matching), is used as the unit
    noise ``eps``: in training ``x = x1 + sigma * x0`` and in sampling the chain starts at
    ``sigma_max * x0``. ``None`` means standard Gaussian noise.

    Args:
        sigma_min: the smallest noise level (of training and of sampling).
        sigma_max: the largest noise level, where sampling starts.
        sigma_data: the standard deviation of the data. zoo standardises latents to unit
            variance, hence 1.0; the paper's 0.5 is for images in [-1, 1].
        p_mean: mean of ``ln sigma`` in training.
        p_std: standard deviation of ``ln sigma`` in training.
        rho: the exponent of the sampling schedule (larger: more steps at small ``sigma``).

    The source is at ``t = 1`` (``sigma_max``) and the data at ``t = 0`` (``sigma_min``, then
    ``sigma = 0``).

    Shapes: ``x1 (B, ...)`` of any shape, ``x0`` the same, ``cond`` handed to the denoiser;
    samples ``x1``'s shape.

    Example:
        >>> edm = EDM()
        >>> c_skip, c_out, c_in, c_noise = edm.precondition(torch.tensor(1.0))
        >>> c_skip, round(float(c_out), 4)
        (tensor(0.5000), 0.7071)
        >>> s = edm.sigmas(3)  # sigma_max, one between, sigma_min, then 0
        >>> s[0].item(), round(s[2].item(), 4), s[3].item()
        (80.0, 0.002, 0.0)
    """

    row_label = "edm"

    def __init__(
        self,
        sigma_min: float = 0.002,
        sigma_max: float = 80.0,
        sigma_data: float = 1.0,
        p_mean: float = -1.2,
        p_std: float = 1.2,
        rho: float = 7.0,
    ) -> None:
        super().__init__()
        if not 0 < sigma_min < sigma_max:
            raise ValueError(
                f"need 0 < sigma_min < sigma_max, got sigma_min={sigma_min}, sigma_max={sigma_max}"
            )
        if sigma_data <= 0 or p_std <= 0 or rho <= 0:
            raise ValueError(
                f"sigma_data, p_std and rho must be > 0, got {sigma_data}, {p_std}, {rho}"
            )
        self.sigma_min = sigma_min
        self.sigma_max = sigma_max
        self.sigma_data = sigma_data
        self.p_mean = p_mean
        self.p_std = p_std
        self.rho = rho

    def precondition(
        self, sigma: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
        """``(c_skip, c_out, c_in, c_noise)`` of Table 1 of the paper, each shaped as ``sigma``."""
        sd2 = self.sigma_data**2
        norm = (sigma**2 + sd2).sqrt()
        return sd2 / norm**2, sigma * self.sigma_data / norm, 1 / norm, sigma.log() / 4

    def loss_weight(self, sigma: torch.Tensor) -> torch.Tensor:
        """``lambda(sigma) = (sigma^2 + sigma_data^2) / (sigma sigma_data)^2``."""
        return (sigma**2 + self.sigma_data**2) / (sigma * self.sigma_data) ** 2

    def time(self, sigma: torch.Tensor) -> torch.Tensor:
        """The denoiser's ``t`` in [0, 1]: ``ln sigma`` mapped affinely from its range."""
        lo, hi = math.log(self.sigma_min), math.log(self.sigma_max)
        return (sigma.log() - lo) / (hi - lo)

    def denoise(
        self, denoiser: nn.Module, x: torch.Tensor, sigma: torch.Tensor, cond: Any
    ) -> torch.Tensor:
        """The denoised estimate ``D(x; sigma) = c_skip x + c_out F(c_in x, t(sigma))``."""
        c_skip, c_out, c_in, _ = (
            c.view(-1, *([1] * (x.dim() - 1))) for c in self.precondition(sigma)
        )
        return c_skip * x + c_out * denoiser(c_in * x, self.time(sigma), cond)

    def loss(
        self,
        denoiser: nn.Module,
        x1: torch.Tensor,
        cond: Any,
        x0: torch.Tensor | None = None,
        rng: Random | None = None,
    ) -> torch.Tensor:
        rng = GLOBAL if rng is None else rng
        eps = rng.randn_like(x1) if x0 is None else x0
        log_sigma = self.p_mean + self.p_std * rng.randn((len(x1),), x1.device)
        sigma = log_sigma.exp().clamp(self.sigma_min, self.sigma_max).to(x1.dtype)
        sb = sigma.view(-1, *([1] * (x1.dim() - 1)))
        d = self.denoise(denoiser, x1 + sb * eps, sigma, cond)
        return (self.loss_weight(sb) * (d - x1) ** 2).mean()

    def sigmas(self, steps: int) -> torch.Tensor:
        """The sampling noise levels ``(steps + 1,)``: ``sigma_max`` to ``sigma_min``, then 0."""
        if steps < 1:
            raise ValueError(f"edm sampling steps must be >= 1, got {steps}; change sample_steps")
        if steps == 1:
            return torch.tensor([self.sigma_max, 0.0])
        i = torch.arange(steps, dtype=torch.float64)
        lo, hi = self.sigma_min ** (1 / self.rho), self.sigma_max ** (1 / self.rho)
        sig = (hi + i / (steps - 1) * (lo - hi)) ** self.rho
        return torch.cat([sig, sig.new_zeros(1)]).float()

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
        sigmas = self.sigmas(steps).tolist()
        x = self.sigma_max * source_noise(denoiser, x0, shape, rng)
        for sigma, sigma_next in zip(sigmas[:-1], sigmas[1:], strict=True):
            s = torch.full((len(x),), sigma, device=x.device, dtype=x.dtype)
            d = (x - self.denoise(denoiser, x, s, cond)) / sigma
            x_next = x + (sigma_next - sigma) * d
            if sigma_next > 0:  # Heun's correction, except on the last step to sigma = 0
                s_next = torch.full_like(s, sigma_next)
                d_next = (x_next - self.denoise(denoiser, x_next, s_next, cond)) / sigma_next
                x_next = x + (sigma_next - sigma) * 0.5 * (d + d_next)
            x = x_next
        return x

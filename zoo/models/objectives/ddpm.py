"""Denoising diffusion with the cosine schedule, registered as ``objective/ddpm``.

Ho, Jain and Abbeel, "Denoising Diffusion Probabilistic Models", NeurIPS 2020 (training and
ancestral sampling); Nichol and Dhariwal, "Improved Denoising Diffusion Probabilistic Models",
ICML 2021 (the cosine schedule, respacing); Song, Meng and Ermon, "Denoising Diffusion Implicit
Models", ICLR 2021 (the deterministic sampler); Salimans and Ho, "Progressive Distillation for
Fast Sampling of Diffusion Models", ICLR 2022 (the ``v`` prediction).
"""

from __future__ import annotations

import math
from typing import Any, Literal

import torch
import torch.nn.functional as F
from torch import nn

from zoo.models.item_random import GLOBAL, Random
from zoo.models.objectives.base import Objective, source_noise
from zoo.registry import OBJECTIVES


def cosine_betas(timesteps: int, s: float = 0.008, max_beta: float = 0.999) -> torch.Tensor:
    """Betas ``(timesteps + 1,)`` of the cosine schedule in float64, ``betas[0] = 0``.

    ``f(k) = cos^2(((k / T) + s) / (1 + s) * pi / 2)``, ``alpha_bar_k = f(k) / f(0)`` and
    ``beta_k = min(1 - alpha_bar_k / alpha_bar_{k-1}, max_beta)`` for ``k = 1..T``.
    """
    k = torch.arange(timesteps + 1, dtype=torch.float64)
    f = torch.cos((k / timesteps + s) / (1 + s) * math.pi / 2) ** 2
    alpha_bar = f / f[0]
    betas = (1 - alpha_bar[1:] / alpha_bar[:-1]).clamp(max=max_beta)
    return torch.cat([betas.new_zeros(1), betas])


@OBJECTIVES.register("ddpm")
class DDPM(Objective):
    """Discrete-time diffusion (DDPM) with the cosine schedule, ``eps`` or ``v`` prediction.

    Training draws ``k`` uniformly from ``{1..T}``, noises the data to
    ``x_k = sqrt(ab_k) x1 + sqrt(1 - ab_k) eps`` (``ab`` is ``alphas_cumprod``) and regresses
    ``eps`` or ``v = sqrt(ab_k) eps - sqrt(1 - ab_k) x1`` (mean squared error). The denoiser sees
    ``t = k / T`` in (0, 1].

    Sampling takes ``steps`` evenly spaced steps of the ``T``, the respaced subsequence
    ``k = i T // steps + 1`` for ``i = steps - 1 .. 0`` of DDIM (with ``T = 1000`` and 50 steps:
    981, 961, ..., 1), then goes to ``k = 0``, the data: ``ddim`` is deterministic
    (``eta = 0``), ``ancestral`` draws from the posterior ``q(x_prev | x_k, x1_hat)`` of the
    respaced chain (``beta' = 1 - ab_k / ab_prev``, variance ``(1 - ab_prev) / (1 - ab_k) beta'``).
    The predicted data ``x1_hat`` is not clipped (latents are not bounded).

    The chain starts from the source at the largest respaced ``k``, not at ``k = T``: with the
    cosine schedule ``beta_T`` is clipped to ``max_beta``, ``ab_T`` is about ``1e-9``, and an
    ``eps`` prediction there gives ``x1_hat`` divided by ``sqrt(ab_T)``, which amplifies the
    network's error by orders of magnitude. The price is a little signal left at the start
    (``sqrt(ab_k)`` about ``pi / (2 steps)``), so use ten steps or more; with one step the sample
    is the source denoised at ``k = 1``, close to the source itself.

    The source ``x0``, when given (a warm start, designed for flow matching), is used as the unit
    noise ``eps``: in training ``x_k = sqrt(ab_k) x1 + sqrt(1 - ab_k) x0`` and in sampling the
    chain starts at ``x0``. ``None`` means standard Gaussian noise.

    Args:
        timesteps: the number of diffusion steps ``T``.
        prediction: what the network regresses, ``eps`` (the noise) or ``v``.
        sampler: ``ddim`` (deterministic) or ``ancestral`` (stochastic).
        cosine_s: the offset ``s`` of the cosine schedule.
        max_beta: the largest ``beta_k`` (below 1, so that ``ab_T > 0``).

    The source is at ``t = 1``: the chain starts from it at the largest respaced ``k`` and ends
    at the data, ``k = 0`` (``t = 0``).

    Shapes: ``x1 (B, ...)`` of any shape, ``x0`` the same, ``cond`` handed to the denoiser;
    samples ``x1``'s shape.
    ``alphas_cumprod`` is a ``(T + 1,)`` buffer with ``alphas_cumprod[k] = ab_k`` and
    ``alphas_cumprod[0] = 1``.

    Example:
        >>> ddpm = DDPM(timesteps=4, prediction="v")
        >>> x1, eps = torch.zeros(2, 3), torch.ones(2, 3)
        >>> t, xk, v = ddpm.pair(x1, eps, torch.tensor([1, 4]))
        >>> t
        tensor([0.2500, 1.0000])
        >>> torch.allclose(v, ddpm.alphas_cumprod[[1, 4]].sqrt()[:, None] * eps)
        True
    """

    row_label = "ddpm"

    def __init__(
        self,
        timesteps: int = 1000,
        prediction: Literal["eps", "v"] = "eps",
        sampler: Literal["ancestral", "ddim"] = "ddim",
        cosine_s: float = 0.008,
        max_beta: float = 0.999,
    ) -> None:
        super().__init__()
        if timesteps < 1:
            raise ValueError(f"timesteps must be >= 1, got {timesteps}")
        if prediction not in ("eps", "v"):
            raise ValueError(f"prediction must be 'eps' or 'v', got {prediction!r}")
        if sampler not in ("ancestral", "ddim"):
            raise ValueError(f"sampler must be 'ancestral' or 'ddim', got {sampler!r}")
        if not 0 < max_beta < 1:
            raise ValueError(f"max_beta must be in (0, 1), got {max_beta}")
        if cosine_s < 0:
            raise ValueError(f"cosine_s must be >= 0, got {cosine_s}")
        self.timesteps = timesteps
        self.prediction = prediction
        self.sampler = sampler
        self.cosine_s = cosine_s
        self.max_beta = max_beta
        betas = cosine_betas(timesteps, cosine_s, max_beta)
        alphas_cumprod = torch.cumprod(1 - betas, dim=0)  # agrees with the clipped betas
        # Derived from the arguments, so not saved in checkpoints.
        self.register_buffer("betas", betas.float(), persistent=False)
        self.register_buffer("alphas_cumprod", alphas_cumprod.float(), persistent=False)

    def _alpha_bar(self, k: torch.Tensor, like: torch.Tensor) -> torch.Tensor:
        """``ab_k`` shaped to broadcast against ``like`` ``(B, ...)``."""
        a = self.alphas_cumprod.to(like.device)[k].to(like.dtype)
        return a.view(-1, *([1] * (like.dim() - 1)))

    def pair(
        self, x1: torch.Tensor, eps: torch.Tensor, k: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """``(t, x_k, target)`` for data ``x1``, unit noise ``eps`` and integer steps ``k (B,)``.

        ``t = k / T`` is what the denoiser sees; the target is ``eps`` or ``v``.
        """
        a = self._alpha_bar(k, x1)
        xk = a.sqrt() * x1 + (1 - a).sqrt() * eps
        target = eps if self.prediction == "eps" else a.sqrt() * eps - (1 - a).sqrt() * x1
        return k.to(x1.dtype) / self.timesteps, xk, target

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
        k = rng.randint(1, self.timesteps + 1, (len(x1),), x1.device)
        t, xk, target = self.pair(x1, eps, k)
        return F.mse_loss(denoiser(xk, t, cond), target)

    def predict(
        self, denoiser: nn.Module, x: torch.Tensor, k: torch.Tensor, cond: Any
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """The denoiser's estimates ``(x1_hat, eps_hat)`` of the data and noise in ``x_k``."""
        a = self._alpha_bar(k, x)
        out = denoiser(x, k.to(x.dtype) / self.timesteps, cond)
        if self.prediction == "eps":
            return (x - (1 - a).sqrt() * out) / a.sqrt(), out
        return a.sqrt() * x - (1 - a).sqrt() * out, (1 - a).sqrt() * x + a.sqrt() * out

    def sampling_steps(self, steps: int) -> list[int]:
        """The respaced steps ``k``, largest first: ``i T // steps + 1``, ``i = steps - 1 .. 0``."""
        if not 1 <= steps <= self.timesteps:
            raise ValueError(
                f"ddpm sampling steps must be between 1 and timesteps={self.timesteps}, got "
                f"{steps}; change the sampling steps (e.g. sample_steps) or objective.timesteps"
            )
        return [i * self.timesteps // steps + 1 for i in range(steps - 1, -1, -1)]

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
        ks = self.sampling_steps(steps)
        x = source_noise(denoiser, x0, shape, rng)
        for k, k_prev in zip(ks, [*ks[1:], 0], strict=True):
            kb = torch.full((len(x),), k, device=x.device, dtype=torch.long)
            a = self._alpha_bar(kb, x)
            a_prev = self._alpha_bar(torch.full_like(kb, k_prev), x)
            x1_hat, eps_hat = self.predict(denoiser, x, kb, cond)
            if self.sampler == "ddim":
                x = a_prev.sqrt() * x1_hat + (1 - a_prev).sqrt() * eps_hat
                continue
            beta = 1 - a / a_prev  # the respaced chain's beta
            mean = (a_prev.sqrt() * beta * x1_hat + (1 - beta).sqrt() * (1 - a_prev) * x) / (1 - a)
            x = mean
            if k_prev > 0:
                var = (1 - a_prev) / (1 - a) * beta
                x = mean + var.sqrt() * (GLOBAL if rng is None else rng).randn_like(x)
        return x

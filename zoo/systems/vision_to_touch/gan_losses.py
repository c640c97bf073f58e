"""The losses of the Vision2Touch paper's conditional WGAN-GP (Eq. 5-6): the critic's Wasserstein
estimate with the gradient penalty of Gulrajani et al. (2017), feature matching (Salimans et al.
2016)
and the estimation term."""

from __future__ import annotations

from collections.abc import Sequence

import torch
import torch.nn.functional as F

from zoo.models.gan import Discriminator


def gradient_penalty(
    critic: Discriminator,
    condition: torch.Tensor,
    real: torch.Tensor,
    fake: torch.Tensor,
    eps: torch.Tensor,
) -> torch.Tensor:
    """``E[(‖∇ₓ D(c, x̂)‖₂ - 1)²]`` at ``x̂ = ε real + (1 - ε) fake``, one ``ε`` an item.

    Args:
        critic: scores ``(B,)`` of (condition, image) pairs.
        condition: ``(B, Cc, H, W)`` condition images (not interpolated: the pair's image is).
        real, fake: ``(B, C, S, S)`` images; ``fake`` is detached here.
        eps: ``(B,)`` mixing weights in [0, 1].

    The gradient of the batch's summed scores is each item's own gradient because nothing in
    the critic mixes items (no batch normalisation).
    """
    w = eps.reshape(-1, *([1] * (real.dim() - 1))).to(real)
    mixed = (w * real + (1 - w) * fake.detach()).requires_grad_(True)
    (grad,) = torch.autograd.grad(critic(condition, mixed).sum(), mixed, create_graph=True)
    return ((grad.flatten(1).norm(dim=1) - 1) ** 2).mean()


def wasserstein_critic_loss(real_scores: torch.Tensor, fake_scores: torch.Tensor) -> torch.Tensor:
    """``E[D(fake)] - E[D(real)]``: minimised, the critic's estimate of the Wasserstein-1
    distance, negated."""
    return fake_scores.mean() - real_scores.mean()


def feature_matching_loss(
    real_features: Sequence[torch.Tensor], fake_features: Sequence[torch.Tensor]
) -> torch.Tensor:
    """Eq. 5: ``Σᵢ (1 / Nᵢ) ‖D⁽ⁱ⁾(y) - D⁽ⁱ⁾(ỹ)‖₁`` over the critic's layers before its scores,
    averaged over the batch; the real features are targets (detached)."""
    layers = list(zip(real_features[:-1], fake_features[:-1], strict=True))
    return sum(F.l1_loss(fake, real.detach()) for real, fake in layers)


def estimation_loss(fake: torch.Tensor, real: torch.Tensor) -> torch.Tensor:
    """``L_est``: the MSE between the generated and the real code images."""
    return F.mse_loss(fake, real)

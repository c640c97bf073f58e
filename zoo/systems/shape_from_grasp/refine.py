"""Contact-consistent refinement: a few gradient steps on sampled latents so that the decoded
shape agrees with what the hand felt.

A touch says three things about the shape (all in the object cube):

- just inside each contact (``offset`` along the inward normal) the shape is solid;
- just outside it (``offset`` along the outward normal) it is empty;
- where the fingers swept without touching (the grasp's free-space points) it is empty.

:func:`touch_constraints` turns a grasp batch into those labelled points; :func:`refine_latents`
then lowers, by Adam on the latents, a hinge on the decoder's logits (0 once a point is on its
side of the 0.5 level) plus a prior term that keeps each latent near its sample:

``loss(z) = mean_i relu(-s_i * logit_i(z)) + prior * mean_d ((z - z_0) / scale)_d^2``

with ``s_i = +1`` for a solid point and ``-1`` for an empty one. Where every constraint already
holds both terms have zero gradient at ``z_0``, so the latent is returned unchanged.
"""

from __future__ import annotations

from collections.abc import Callable

import torch

#: ``logits(z (B, D), points (B, N, 3)) -> (B, N)``: a decoder's occupancy logits
Logits = Callable[[torch.Tensor, torch.Tensor], torch.Tensor]


def touch_constraints(
    batch: dict[str, torch.Tensor], offset: float = 0.02
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """The labelled points of a grasp batch's touches.

    Args:
        batch: ``contacts (B, K, 3)``, ``normals (B, K, 3)`` (outward), ``contact_mask (B, K)``,
            and optionally ``free_points (B, F, 3)`` with ``free_mask (B, F)``.
        offset: distance from each contact of its solid and its empty point (cube units).

    Returns:
        ``points (B, 2K + F, 3)``, ``solid (B, 2K + F)`` bool (True: must decode >= 0.5) and
        ``mask (B, 2K + F)`` bool (which points are real).
    """
    contacts, normals = batch["contacts"], batch["normals"]
    mask = batch["contact_mask"].bool()
    points = [contacts - offset * normals, contacts + offset * normals]
    solid = [torch.ones_like(mask), torch.zeros_like(mask)]
    masks = [mask, mask]
    if "free_points" in batch:
        free_mask = batch["free_mask"].bool()
        points.append(batch["free_points"].to(contacts.dtype))
        solid.append(torch.zeros_like(free_mask))
        masks.append(free_mask)
    return torch.cat(points, dim=1), torch.cat(solid, dim=1), torch.cat(masks, dim=1)


def constraint_loss(logits: torch.Tensor, solid: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    """Per shape ``(B,)``: the mean hinge ``relu(-s * logit)`` over its real points (0 for a
    shape without any)."""
    sign = solid.to(logits.dtype) * 2 - 1
    hinge = torch.relu(-sign * logits) * mask
    return hinge.sum(dim=1) / mask.sum(dim=1).clamp(min=1)


def refine_latents(
    logits: Logits,
    z0: torch.Tensor,
    points: torch.Tensor,
    solid: torch.Tensor,
    mask: torch.Tensor,
    steps: int = 20,
    lr: float = 0.05,
    prior: float = 1.0,
    scale: torch.Tensor | float = 1.0,
) -> torch.Tensor:
    """Latents ``(B, D)`` refined from ``z0`` by ``steps`` Adam steps on the module's loss.

    Args:
        logits: the decoder (see :data:`Logits`); its parameters are not changed.
        z0: the sampled latents ``(B, D)``.
        points, solid, mask: the constraints of :func:`touch_constraints`.
        steps: Adam steps (0: ``z0`` itself).
        lr: Adam's step size, in units of ``scale`` (the optimiser works on ``z / scale``).
        prior: weight of the squared distance to ``z0``.
        scale: per-dimension latent scale ``(D,)`` or a number (e.g. the training latents'
            standard deviation), so that one ``lr`` and ``prior`` suit every VAE.

    Returns:
        The refined latents, detached, of ``z0``'s dtype.
    """
    if steps < 0:
        raise ValueError(f"refine steps must be >= 0, got {steps}")
    if steps == 0 or not mask.any():
        return z0
    # evaluation runs under torch.inference_mode (Lightning's test loop): leave it, and clone
    # the inputs out of it, for the few backward passes here
    with torch.inference_mode(False), torch.enable_grad():
        scale = torch.as_tensor(scale, dtype=z0.dtype, device=z0.device).clone()
        points, solid, mask = points.clone(), solid.clone(), mask.clone()
        u0 = (z0.clone() / scale).detach()
        u = u0.clone().requires_grad_(True)
        optimiser = torch.optim.Adam([u], lr=lr)
        for _ in range(steps):
            optimiser.zero_grad(set_to_none=False)
            fit = constraint_loss(logits(u * scale, points), solid, mask)
            loss = (fit + prior * ((u - u0) ** 2).mean(dim=1)).sum()
            loss.backward()
            optimiser.step()
    return (u * scale).detach()

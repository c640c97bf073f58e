"""Condition encoders of grasp measurements, registered as ``conditioner/<name>``.

A conditioner maps a grasp batch (DESIGN.md: ``contacts (B, K, 3)``, ``normals (B, K, 3)``,
``contact_mask (B, K)``, ``fingertips (B, 4, 3)``, ``hand_config (B, 18)``) to a condition
``(B, out_features)``.
"""

from __future__ import annotations

import torch
from torch import nn

from zoo.models.vae import OccupancyVAE
from zoo.registry import CONDITIONERS


class Conditioner(nn.Module):
    """Base class: ``forward(batch) -> (B, out_features)``.

    A conditioner whose condition lives in the VAE's latent space also implements
    :meth:`latent`, which the warm-init source uses as its mean.
    """

    zoo_kind = "conditioner"
    out_features: int
    #: True when :meth:`latent` and :meth:`project` exist, so a task may precompute latents
    has_latent = False

    def latent(self, batch: dict[str, torch.Tensor]) -> torch.Tensor | None:
        """The condition's VAE posterior mean ``(B, D)``, or ``None`` if it has none."""
        return None

    def project(self, latent: torch.Tensor) -> torch.Tensor:
        """The condition from a precomputed :meth:`latent` (for conditioners that have one)."""
        raise NotImplementedError(f"{type(self).__name__} has no latent to project")


@CONDITIONERS.register("vae_contacts")
class VAEContactEncoder(Conditioner):
    """Contacts (and normals) encoded by the frozen VAE encoder, then a learned linear map.

    As in the seed (Sec. III-D): every contact is a point labelled occupied; with ``normals``,
    a point ``normal_offset`` outside each contact along its normal is labelled empty; the
    remaining of the ``n_points`` slots are random positions in the cube labelled empty (never
    the shape's real free space, which would leak the answer). The VAE encodes the set to its
    posterior mean ``mu_c`` (the warm-init source mean), and a linear layer maps it to the
    condition.

    Args:
        latent_dim: the VAE's latent size (link it to the VAE's).
        cond_dim: size of the condition.
        normals: add the empty points along the contact normals.
        normal_offset: distance of those points from the surface (cube side 1).
        n_points: size of the encoded point set (the VAE's training set size is a good choice).

    ``latent`` does not depend on the trained weights, so a task may compute it once per grasp
    and train on ``project(latent)``. The task binds its frozen VAE with :meth:`bind_vae`; it is not a submodule, so its
    weights are saved once, with the task's ``vae``.
    """

    def __init__(
        self,
        latent_dim: int = 32,
        cond_dim: int = 128,
        normals: bool = True,
        normal_offset: float = 0.05,
        n_points: int = 512,
    ) -> None:
        super().__init__()
        self.has_latent = True
        self.latent_dim = latent_dim
        self.normals = normals
        self.normal_offset = normal_offset
        self.n_points = n_points
        self.cond_dim = cond_dim
        self.out_features = cond_dim
        self._vae: list[OccupancyVAE] = []  # a list keeps the module out of this one's children
        self.proj = nn.Linear(latent_dim, cond_dim)

    def bind_vae(self, vae: OccupancyVAE) -> None:
        if vae.latent_dim != self.latent_dim:
            raise ValueError(
                f"conditioner latent_dim={self.latent_dim} but the VAE's is {vae.latent_dim}; "
                "link it: latent_dim: ${requires.vae.task.vae.latent_dim}"
            )
        self._vae[:] = [vae]

    def point_set(self, batch: dict[str, torch.Tensor]) -> tuple[torch.Tensor, torch.Tensor]:
        """The encoded set: points ``(B, n_points, 3)`` and occupancy ``(B, n_points)``."""
        contacts, mask = batch["contacts"], batch["contact_mask"]
        B, K, _ = contacts.shape
        needed = 2 * K if self.normals else K
        if self.n_points < needed:
            raise ValueError(f"n_points={self.n_points} cannot hold {needed} contact points")
        points = torch.rand(B, self.n_points, 3, device=contacts.device) - 0.5
        occ = torch.zeros(B, self.n_points, dtype=torch.bool, device=contacts.device)
        m = mask[..., None]
        points[:, :K] = torch.where(m, contacts, points[:, :K])
        occ[:, :K] = mask
        if self.normals:
            outside = (contacts + self.normal_offset * batch["normals"]).clamp(-0.5, 0.5)
            points[:, K : 2 * K] = torch.where(m, outside, points[:, K : 2 * K])
        return points, occ

    @torch.no_grad()
    def latent(self, batch: dict[str, torch.Tensor]) -> torch.Tensor:
        if not self._vae:
            raise RuntimeError("bind_vae(vae) before encoding contacts")
        points, occ = self.point_set(batch)
        return self._vae[0].encode(points, occ)[0]

    def project(self, latent: torch.Tensor) -> torch.Tensor:
        return self.proj(latent)

    def forward(self, batch: dict[str, torch.Tensor]) -> torch.Tensor:
        return self.proj(self.latent(batch))

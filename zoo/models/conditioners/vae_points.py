"""Grasp points through the frozen VAE encoder: ``conditioner/vae_contacts`` and
``conditioner/vae_fingertips``.

Seed Table III rows "cond: contacts (VAE)", "cond: contacts+normals (VAE)", "warm init, cond:
contacts+normals (VAE)" and "cond: fingertips (VAE)" (plus its "+normals" variant, which
Sec. III-D describes for fingertips in general but the table does not list for the VAE).
"""

from __future__ import annotations

from typing import Literal

import torch
from torch import nn

from zoo.models.condition import Condition, Conditioner, ConditionSizes
from zoo.models.conditioners.grasp_points import grasp_points, point_keys
from zoo.models.item_random import GLOBAL, Random
from zoo.models.vae import OccupancyVAE
from zoo.registry import CONDITIONERS


class LatentConditioner(Conditioner):
    """A conditioner that encodes a batch to a fixed latent, then maps it to the condition:
    ``forward(batch) == project(latent(batch))``.

    :meth:`latent` does not depend on the trained weights, so a task may compute it once per
    item and train on :meth:`project` of it; the paper's warm init centres its source on it. Its
    random numbers come from ``rng`` (:mod:`zoo.models.item_random`; ``None``: torch's global
    generator), so that an item keyed by its shape and grasp gets one latent, whenever and in
    whichever process it is computed.
    The task hands over its frozen VAE with :meth:`bind_vae` before anything is encoded.
    """

    def bind_vae(self, vae: OccupancyVAE) -> None:
        raise NotImplementedError

    def latent(self, batch: dict[str, torch.Tensor], rng: Random | None = None) -> torch.Tensor:
        """The batch's latent ``(B, D)`` in the VAE's units."""
        raise NotImplementedError

    def project(self, latent: torch.Tensor) -> Condition:
        """The condition from a latent ``(B, D)`` of :meth:`latent`."""
        raise NotImplementedError

    def forward(self, batch: dict[str, torch.Tensor]) -> Condition:
        return self.project(self.latent(batch))


class VAEPointEncoder(LatentConditioner):
    """Grasp points encoded by the frozen VAE encoder, then a learned linear map.

    As in the tactile-exploration paper (Sec. III-D): every measured point is labelled occupied;
    with ``normals``, a point ``normal_offset`` away from each on its free side is labelled empty;
    the remaining of the ``n_points`` slots are random positions in the cube labelled empty (never
    the shape's real free space, which would leak the answer). Padded contact slots get random
    positions too and are labelled empty. The VAE encodes the set to its posterior mean ``mu_c``
    (the warm-init source mean), and a linear layer maps it to the condition.

    The free side: contact normals point out of the object, so the empty point is at
    ``contact + normal_offset * normal``. A fingertip's pad direction and the palm normal point
    *towards* the object (the pad closes onto it, the palm faces it), so there the empty point
    is at ``xyz - normal_offset * direction``, behind the pad or the palm. Empty points are
    clamped to the cube; measured points are used as they are.

    Registered as ``conditioner/vae_contacts`` (:class:`VAEContactEncoder`) and
    ``conditioner/vae_fingertips`` (:class:`VAEFingertipEncoder`); this class takes ``points``.

    Args:
        points: ``"contacts"`` (the K contacts) or ``"fingertips"`` (4 fingertips + hand base).
        latent_dim: the VAE's latent size (supplied by the task).
        cond_dim: size of the condition.
        normals: add the empty offset points: along the contact normals, or for fingertips
            along the orientations (pad directions and palm normal).
        normal_offset: distance of those points from the measured ones (cube side 1).
        n_points: size of the encoded point set (the VAE's training set size is a good choice);
            at least the number of points (doubled with ``normals``).
        fill: ``random``: the paper's fixed-size set, the measured points among random empty
            ones; ``none``: the measured (and offset) points alone, the padded slots left out
            of the encoder's pool (:meth:`pool_mask`; a max-pool needs no fixed count).

    Shapes:
        ``forward(batch) -> Condition(pooled (B, cond_dim))``; ``latent(batch) -> (B, latent_dim)``;
        ``point_set(batch) -> (points (B, n_points, 3), occ (B, n_points))``.

    A :class:`LatentConditioner`: ``latent`` may be computed once per grasp. The VAE bound with
    :meth:`bind_vae` is not a submodule, so its weights are saved once, with the task's ``vae``.

    Example:
        >>> enc = VAEPointEncoder("fingertips", latent_dim=8, cond_dim=16, n_points=32)
        >>> enc.bind_vae(OccupancyVAE(latent_dim=8, hidden=16, layers=1))
        >>> batch = {"fingertips": torch.rand(2, 4, 3) - 0.5,
        ...          "fingertip_rot": torch.eye(3).repeat(2, 4, 1, 1),
        ...          "base_pose": torch.eye(4).repeat(2, 1, 1)}
        >>> enc(batch).pooled.shape
        torch.Size([2, 16])
    """

    def __init__(
        self,
        points: Literal["contacts", "fingertips"] = "contacts",
        latent_dim: int = 32,
        cond_dim: int = 128,
        normals: bool = True,
        normal_offset: float = 0.05,
        n_points: int = 512,
        fill: Literal["random", "none"] = "random",
    ) -> None:
        super().__init__()
        self.batch_keys = point_keys(points, normals)  # checks points
        if fill not in ("random", "none"):
            raise ValueError(f"fill must be 'random' or 'none', got {fill!r}")
        self.fill = fill
        self.points = points
        self.latent_dim = latent_dim
        self.normals = normals
        self.normal_offset = normal_offset
        self.n_points = n_points
        self.cond_dim = cond_dim
        self.sizes = ConditionSizes(pooled=cond_dim)
        self._vae: list[OccupancyVAE] = []  # a list keeps the module out of this one's children
        self.proj = nn.Linear(latent_dim, cond_dim)

    def bind_vae(self, vae: OccupancyVAE) -> None:
        if vae.latent_dim != self.latent_dim:
            raise ValueError(
                f"conditioner latent_dim={self.latent_dim} but the VAE's is {vae.latent_dim}; "
                "remove latent_dim from the conditioner node (the task supplies it)"
            )
        self._vae[:] = [vae]

    def point_set(
        self, batch: dict[str, torch.Tensor], rng: Random | None = None
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """The encoded set: points ``(B, N, 3)`` and occupancy ``(B, N)``, ``N = n_points``
        (``fill: none``: ``P``, or ``2 P`` with normals).

        Slots ``[0, P)`` hold the measured points (occupied where valid), slots ``[P, 2P)``
        with ``normals`` their empty offset points, the rest random empty fill drawn from
        ``rng`` (``None``: torch's global generator); padded slots hold random points too.
        """
        xyz, directions, mask = grasp_points(batch, self.points, self.normals)
        B, K, _ = xyz.shape
        needed = 2 * K if self.normals else K
        if self.n_points < needed:
            raise ValueError(
                f"n_points={self.n_points} cannot hold {needed} {self.points} points; "
                f"raise n_points to at least {needed}"
            )
        n = self.n_points if self.fill == "random" else needed
        points = (GLOBAL if rng is None else rng).rand((B, n, 3), xyz.device, xyz.dtype) - 0.5
        occ = torch.zeros(B, n, dtype=torch.bool, device=xyz.device)
        m = mask[..., None]
        points[:, :K] = torch.where(m, xyz, points[:, :K])
        occ[:, :K] = mask
        if directions is not None:
            sign = 1.0 if self.points == "contacts" else -1.0  # see the class docstring
            outside = (xyz + sign * self.normal_offset * directions).clamp(-0.5, 0.5)
            points[:, K : 2 * K] = torch.where(m, outside, points[:, K : 2 * K])
        return points, occ

    @torch.no_grad()
    def latent(self, batch: dict[str, torch.Tensor], rng: Random | None = None) -> torch.Tensor:
        if not self._vae:
            raise RuntimeError(f"bind_vae(vae) before encoding {self.points}")
        points, occ = self.point_set(batch, rng)
        return self._vae[0].encode(points, occ, self.pool_mask(batch))[0]

    def pool_mask(self, batch: dict[str, torch.Tensor]) -> torch.Tensor | None:
        """Which slots of :meth:`point_set` the encoder pools over, ``(B, N)`` bool: ``None``
        (all) with ``fill: random``; with ``fill: none`` the valid points (and their offset
        points). A grasp without a valid point pools over its first (empty, random) slot."""
        if self.fill == "random":
            return None
        mask = grasp_points(batch, self.points, self.normals)[2]
        if self.normals:
            mask = torch.cat([mask, mask], dim=1)
        mask = mask.clone()
        mask[:, 0] |= ~mask.any(dim=1)
        return mask

    def project(self, latent: torch.Tensor) -> Condition:
        return Condition(pooled=self.proj(latent))


@CONDITIONERS.register("vae_contacts")
class VAEContactEncoder(VAEPointEncoder):
    """Contacts (and normals) through the frozen VAE encoder: :class:`VAEPointEncoder` with
    ``points="contacts"``.

    Args:
        latent_dim: the VAE's latent size (supplied by the task).
        cond_dim: size of the condition.
        normals: add an empty point ``normal_offset`` outside each contact along its normal.
        normal_offset: distance of those points from the surface (cube side 1).
        n_points: size of the encoded point set, at least ``K`` (``2 K`` with ``normals``).
        fill: ``random`` (the paper's random empty fill up to ``n_points``) or ``none`` (the
            contacts alone, padding masked out of the pool).

    Example:
        >>> enc = VAEContactEncoder(latent_dim=8, cond_dim=16, n_points=32)
        >>> enc.bind_vae(OccupancyVAE(latent_dim=8, hidden=16, layers=1))
        >>> batch = {"contacts": torch.rand(2, 6, 3) - 0.5, "normals": torch.eye(3)[[2] * 6].repeat(2, 1, 1),
        ...          "contact_mask": torch.ones(2, 6, dtype=torch.bool)}
        >>> enc(batch).pooled.shape, enc.latent(batch).shape
        (torch.Size([2, 16]), torch.Size([2, 8]))
    """

    def __init__(
        self,
        latent_dim: int = 32,
        cond_dim: int = 128,
        normals: bool = True,
        normal_offset: float = 0.05,
        n_points: int = 512,
        fill: Literal["random", "none"] = "random",
    ) -> None:
        super().__init__("contacts", latent_dim, cond_dim, normals, normal_offset, n_points, fill)


@CONDITIONERS.register("vae_fingertips")
class VAEFingertipEncoder(VAEPointEncoder):
    """The 4 fingertips and the hand base (5 points) through the frozen VAE encoder:
    :class:`VAEPointEncoder` with ``points="fingertips"``.

    Args:
        latent_dim: the VAE's latent size (supplied by the task).
        cond_dim: size of the condition.
        normals: the orientations: add an empty point ``normal_offset`` behind each fingertip
            (against its pad direction) and behind the palm (against the palm normal). Off by
            default, as Table III's "fingertips (VAE)" row.
        normal_offset: distance of those points (cube side 1).
        n_points: size of the encoded point set, at least 5 (10 with ``normals``).

    Example:
        >>> enc = VAEFingertipEncoder(latent_dim=8, cond_dim=16, n_points=32)
        >>> enc.bind_vae(OccupancyVAE(latent_dim=8, hidden=16, layers=1))
        >>> enc({"fingertips": torch.rand(2, 4, 3) - 0.5, "base_pose": torch.eye(4).repeat(2, 1, 1)}).pooled.shape
        torch.Size([2, 16])
    """

    def __init__(
        self,
        latent_dim: int = 32,
        cond_dim: int = 128,
        normals: bool = False,
        normal_offset: float = 0.05,
        n_points: int = 512,
    ) -> None:
        super().__init__("fingertips", latent_dim, cond_dim, normals, normal_offset, n_points)

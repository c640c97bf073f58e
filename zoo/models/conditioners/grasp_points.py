"""A grasp's measurements as points: :func:`grasp_points`, shared by the grasp encoders of the
tactile-exploration paper's Table III (Sec. III-D); no row of its own.

A grasp batch (DESIGN.md) is a dict of tensors: ``contacts (B, K, 3)``, ``normals (B, K, 3)``
(outward surface normals), ``contact_mask (B, K)`` (padded slots ``False``), ``fingertips
(B, 4, 3)``, ``fingertip_rot (B, 4, 3, 3)`` (columns x = pad direction, y = joint axis, z =
along the distal link; see :mod:`zoo.systems.shape_from_grasp.hand`), ``base_pose (B, 4, 4)`` (hand
base transform: rotation's z column = palm normal / approach direction, translation = base position)
and ``hand_config (B, 18)``. Coordinates are in the cube [-0.5, 0.5]^3.
"""

from __future__ import annotations

from typing import Literal

import torch

Points = Literal["contacts", "fingertips"]

#: number of fingertip points: the 4 fingertips and the hand base
N_FINGERTIP_POINTS = 5
#: the batch keys of the free-space points (:func:`with_free_space`)
FREE_KEYS = ("free_points", "free_mask")


def point_keys(points: str, orientations: bool) -> tuple[str, ...]:
    """The batch keys :func:`grasp_points` reads for ``points`` and ``orientations``."""
    if points == "contacts":
        return (
            ("contacts", "normals", "contact_mask")
            if orientations
            else ("contacts", "contact_mask")
        )
    if points == "fingertips":
        return (
            ("fingertips", "fingertip_rot", "base_pose")
            if orientations
            else ("fingertips", "base_pose")
        )
    raise ValueError(f"points must be 'contacts' or 'fingertips', got {points!r}")


def grasp_points(
    batch: dict[str, torch.Tensor], points: Points, orientations: bool
) -> tuple[torch.Tensor, torch.Tensor | None, torch.Tensor]:
    """A grasp's measurements as a masked point set with optional unit directions.

    Args:
        batch: a grasp batch (see the module docstring).
        points: ``"contacts"``: the ``K`` contacts, directions = their outward normals, mask =
            ``contact_mask``. ``"fingertips"``: the 4 fingertips then the hand base position
            (5 points, all valid), directions = the 4 pad directions (``fingertip_rot[..., :,
            0]``, pointing towards the object) then the palm normal (``base_pose[:, :3, 2]``,
            also facing the object).
        orientations: return the directions (else ``None``, and they are not read).

    Returns:
        ``xyz (B, P, 3)``, ``directions (B, P, 3)`` or ``None``, ``mask (B, P)`` bool, with
        ``P = K`` for contacts and ``P = 5`` for fingertips.

    Example:
        >>> batch = {"fingertips": torch.zeros(2, 4, 3), "base_pose": torch.eye(4).repeat(2, 1, 1)}
        >>> xyz, dirs, mask = grasp_points(batch, "fingertips", orientations=False)
        >>> xyz.shape, dirs, mask.all().item()
        (torch.Size([2, 5, 3]), None, True)
    """
    keys = point_keys(points, orientations)
    missing = [k for k in keys if k not in batch]
    if missing:
        raise KeyError(
            f"points={points!r} with orientations={orientations} reads batch keys {keys}; "
            f"the batch lacks {missing} (it has {sorted(batch)})"
        )
    if points == "contacts":
        xyz = batch["contacts"]
        mask = batch["contact_mask"].bool()
        directions = batch["normals"] if orientations else None
        return xyz, directions, mask
    base = batch["base_pose"]
    xyz = torch.cat([batch["fingertips"], base[:, None, :3, 3]], dim=1)
    mask = torch.ones(xyz.shape[:2], dtype=torch.bool, device=xyz.device)
    directions = None
    if orientations:
        pads = batch["fingertip_rot"][..., :, 0]  # (B, 4, 3): column x of each rotation
        directions = torch.cat([pads, base[:, None, :3, 2]], dim=1)
    return xyz, directions, mask


def with_free_space(
    batch: dict[str, torch.Tensor], x: torch.Tensor, mask: torch.Tensor
) -> tuple[torch.Tensor, torch.Tensor]:
    """Measured points ``x (B, P, C)`` (xyz first) with ``mask (B, P)`` joined by the batch's
    free-space points: returns ``(B, P + F, C + 1)`` and ``(B, P + F)``, the last channel 0 for
    a measured point and 1 for free space, free points' other channels beyond xyz zero."""
    missing = [k for k in FREE_KEYS if k not in batch]
    if missing:
        raise KeyError(
            f"free_space: true reads batch keys {FREE_KEYS}; the batch lacks {missing}: set "
            "data.free_points > 0 (points swept by the closing fingers)"
        )
    free = batch["free_points"].to(x.dtype)
    B, F = free.shape[:2]
    pad = x.new_zeros(B, F, x.shape[-1] - 3)
    flag_measured = x.new_zeros(B, x.shape[1], 1)
    measured = torch.cat([x, flag_measured], dim=-1)
    free_x = torch.cat([free, pad, x.new_ones(B, F, 1)], dim=-1)
    return torch.cat([measured, free_x], dim=1), torch.cat([mask, batch["free_mask"].bool()], dim=1)

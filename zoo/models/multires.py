"""Multiresolution decoding of occupancy grids: a coarse grid, refined only near the surface.

A dense ``R^3`` decode spends nearly all of its decoder calls far from the surface, where a
coarse grid already says inside or outside. This module follows the multiresolution iso-surface
extraction (MISE) of Occupancy Networks (Mescheder et al., "Occupancy Networks: Learning 3D
Reconstruction in Function Space", CVPR 2019, Sec. 3.3): decode a coarse grid, then at each
finer level (x2 per side) decode only the voxels near the level set and fill the others from the
coarser level. It gives the same ``(B, R, R, R)`` probabilities on the same voxel centres as
:func:`zoo.models.vae.decode_grid`, so either can feed :func:`zoo.geometry.meshing.grid_to_mesh`.

Two things differ from MISE, which refines cell *corners* and marks a cell active when its
corners straddle the threshold:

- The grids here are cell-centred (``decode_grid``'s voxel centres), so a finer level shares no
  points with a coarser one. The finer level is first *predicted* by trilinear upsampling of
  the coarser level's **logits**. Logits vary more smoothly across the surface than
  probabilities (which saturate within a voxel or two), and nearest-neighbour upsampling puts
  the predicted surface on coarse voxel faces. All three give the same grid once the band is
  closed (below), so the choice is by cost: on the paper-size decoder fitted to a hollow
  revolution shape and to a composite one, trilinear logits mispredict 10-38 % fewer voxels
  at 64^3 than trilinear probabilities or nearest logits, and decode 6-10 % fewer points.
- The voxels decoded are the narrow band of the prediction's level set, followed along the
  surface until closed: every voxel with a 6-neighbour on the other side of the threshold is
  decoded, and decoding repeats for voxels that the new values put beside the surface, until
  every sign change between 6-neighbours (every marching-cubes edge that carries a vertex) lies
  between two decoded voxels. This replaces a fixed dilation as the safety margin: where the
  prediction was wrong, the band moves with the true surface instead of hoping that the
  surface stays within a cell of the prediction (``dilation`` adds a fixed margin on top).

Assumption (what can be missed): every connected piece of the surface at the output
resolution must come within a voxel of the surface predicted from the coarser level. Thin
features and small parts narrower than a coarse voxel (``1 / base_resolution`` of the cube)
that the coarse grid does not see, and holes or bubbles inside a coarse voxel, are missed: their
voxels keep the coarse prediction. Voxels that are decoded hold exactly the decoder's values;
the others hold the sigmoid of upsampled logits (on the right side of the threshold, but only
approximate probabilities).

Cost: ``base_resolution^3`` points for the coarse grid, then at each level about two voxels per
surface voxel (both sides of the level set) plus the closure's few extra, instead of ``R^3``;
for a shape of surface area ``A`` (in units of the cube's face) about ``2 A R^2`` points at the
finest level, so the saving grows like ``R / (2 A)``. That band is also the floor for any
refinement that reproduces the dense mesh: both ends of every marching-cubes edge that crosses
the surface must be decoded. For the paper-size decoder fitted to procedural shapes
(``benchmarks/shape_estimate.py``) a 64^3 grid from 16^3 takes 11-39 k points (4-15 % of
``R^3``; ``A`` from 0.7 to 3.2), at the dense decode's cost per point. The grid bookkeeping is
a few elementwise passes over ``R^3`` voxels a level; each closure pass after the first costs
``O(points it adds)``.

Gradients are off (``torch.no_grad``, as in ``decode_grid``; not ``inference_mode``, whose
tensors cannot be updated in place outside it, so the result works wherever a dense grid does).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

import torch
import torch.nn.functional as F

from zoo.models.vae import OccupancyVAE

_EPS = 1e-6  # probabilities are clamped to [eps, 1 - eps] before a logit


@dataclass
class MultiresStats:
    """What one :func:`decode_grid_multires` call decoded, level by level (all shapes together).

    Attributes:
        resolutions: voxels per side of each level, coarsest first.
        points: decoder points of each level, all shapes together (``B * base^3`` at the
            base; a voxel of a ``reduce="mean"`` grid counts ``B`` points).
        passes: decoder passes of each level (1 at the base; the band and its closure above).
        decoded: ``(G, R, R, R)`` bool, the voxels of the result that hold decoded values (the
            others hold upsampled ones); ``G`` is ``B``, or 1 for ``reduce="mean"``.
    """

    resolutions: list[int] = field(default_factory=list)
    points: list[int] = field(default_factory=list)
    passes: list[int] = field(default_factory=list)
    decoded: torch.Tensor | None = None

    @property
    def total_points(self) -> int:
        """Decoder points over all levels."""
        return sum(self.points)


def base_resolution_for(resolution: int, near: int = 16) -> int:
    """The valid base resolution (``resolution / 2^k`` for an integer ``k >= 0``) nearest to
    ``near``, the larger one on a tie; ``resolution`` itself (a dense decode) when it is odd."""
    if resolution < 1:
        raise ValueError(f"resolution must be >= 1, got {resolution}")
    candidates = [resolution]
    while candidates[-1] % 2 == 0:
        candidates.append(candidates[-1] // 2)
    return min(candidates, key=lambda c: (abs(c - near), -c))


def _levels(resolution: int, base_resolution: int) -> list[int]:
    if base_resolution < 1 or resolution < base_resolution:
        raise ValueError(
            f"need 1 <= base_resolution <= resolution, got base_resolution={base_resolution} "
            f"and resolution={resolution}"
        )
    ratio, rest = divmod(resolution, base_resolution)
    if rest or ratio & (ratio - 1):
        raise ValueError(
            f"resolution={resolution} is not base_resolution={base_resolution} times a power "
            f"of 2; use base_resolution={base_resolution_for(resolution, base_resolution)} "
            f"(or a resolution of {base_resolution} * 2^k)"
        )
    levels = [base_resolution]
    while levels[-1] < resolution:
        levels.append(levels[-1] * 2)
    return levels


def _axis(resolution: int, like: torch.Tensor) -> torch.Tensor:
    """Voxel-centre coordinates of one axis, computed exactly as ``decode_grid`` does."""
    return (torch.arange(resolution, device=like.device, dtype=like.dtype) + 0.5) / resolution - 0.5


def surface_band(inside: torch.Tensor) -> torch.Tensor:
    """The voxels ``(G, R, R, R)`` (bool) of a thresholded grid ``inside (G, R, R, R)`` that have
    a 6-neighbour on the other side: the ends of the marching-cubes edges that carry a vertex.
    Outside the grid counts as empty (``grid_to_mesh`` pads with empty voxels)."""
    out = torch.zeros_like(inside)
    R = inside.shape[-1]
    for dim in (1, 2, 3):
        change = inside.narrow(dim, 1, R - 1) != inside.narrow(dim, 0, R - 1)
        out.narrow(dim, 1, R - 1).logical_or_(change)
        out.narrow(dim, 0, R - 1).logical_or_(change)
        out.select(dim, 0).logical_or_(inside.select(dim, 0))
        out.select(dim, R - 1).logical_or_(inside.select(dim, R - 1))
    return out


def _unflatten(index: torch.Tensor, R: int) -> tuple[torch.Tensor, ...]:
    """Group and ``x, y, z`` of flat indices into a ``(G, R, R, R)`` grid."""
    return index // R**3, index // R**2 % R, index // R % R, index % R


def _closure(
    decoded: torch.Tensor,
    xyz: tuple[torch.Tensor, ...],
    logits: torch.Tensor,
    known: torch.Tensor,
    level: float,
    R: int,
) -> torch.Tensor:
    """Flat indices of the voxels still to decode after ``decoded`` (flat indices, at ``xyz``):
    their undecoded 6-neighbours on the other side of the level set. Only pairs with a newly
    decoded voxel can have changed, so this costs ``O(len(decoded))``, not ``O(R^3)``.
    ``logits`` and ``known`` are the flattened ``(G, R, R, R)`` grids."""
    side = logits[decoded] >= level
    found = []
    for coord, stride in zip(xyz, (R * R, R, 1), strict=True):
        for step in (-1, 1):
            inside_grid = (coord + step >= 0) & (coord + step < R)
            neighbour = decoded[inside_grid] + step * stride
            other = (logits[neighbour] >= level) != side[inside_grid]
            found.append(neighbour[other & ~known[neighbour]])
    return torch.unique(torch.cat(found))


def _dilate(mask: torch.Tensor, cells: int) -> torch.Tensor:
    """``mask (G, R, R, R)`` grown by ``cells`` voxels (26-neighbourhood)."""
    if cells == 0:
        return mask
    grown = F.max_pool3d(mask[:, None].float(), 2 * cells + 1, stride=1, padding=cells)
    return grown[:, 0] > 0


def _upsample(logits: torch.Tensor, mode: str) -> torch.Tensor:
    """``(G, r, r, r) -> (G, 2r, 2r, 2r)``; ``align_corners=False`` maps voxel centres to voxel
    centres (a fine centre lies a quarter of a coarse voxel from its parent's)."""
    if mode == "nearest":
        return F.interpolate(logits[:, None], scale_factor=2, mode="nearest")[:, 0]
    return F.interpolate(logits[:, None], scale_factor=2, mode="trilinear", align_corners=False)[
        :, 0
    ]


def _to_logits(probs: torch.Tensor) -> torch.Tensor:
    return torch.logit(probs.clamp(_EPS, 1 - _EPS))


@torch.no_grad()
def decode_grid_multires(
    vae: OccupancyVAE,
    z: torch.Tensor,
    resolution: int,
    base_resolution: int = 16,
    threshold: float = 0.5,
    upsample: Literal["trilinear", "nearest"] = "trilinear",
    dilation: int = 0,
    reduce: Literal["none", "mean"] = "none",
    points_per_call: int = 65536,
    stats: MultiresStats | None = None,
) -> torch.Tensor:
    """Occupancy probabilities on the ``R^3`` voxel centres of [-0.5, 0.5]^3, decoded densely
    only on a ``base_resolution^3`` grid and near the ``threshold`` level set above it.

    Interchangeable with :func:`zoo.models.vae.decode_grid` (same voxel centres, same
    ``[b, x, y, z]`` indexing): its thresholded grid is the dense one's unless a surface piece
    is missed (module docstring), and decoded voxels hold the decoder's own values.

    Args:
        vae: the decoder to query (its ``point_features``, ``decode_features`` and
            ``decode_gathered``: the latent's part of the first layer once per shape).
        z: latents ``(B, D)``.
        resolution: voxels per side ``R`` of the result; ``base_resolution * 2^k``.
        base_resolution: voxels per side of the coarse grid decoded densely. Thin parts
            narrower than ``1 / base_resolution`` may be missed; 16 suits 64^3 shape estimates.
        threshold: the probability of the level set that is refined (``grid_to_mesh``'s level).
        upsample: how a level is predicted from the coarser one, on logits: ``trilinear`` (the
            default: a smaller band for the same grid) or ``nearest``.
        dilation: extra voxels decoded around the band at each level (0: the closure alone).
        reduce: ``none``: one grid per latent, ``(B, R, R, R)``. ``mean``: the ``B`` latents are
            samples of one shape; the refined field is their mean probability and the result
            ``(1, R, R, R)`` (every sample is decoded where the mean is near the threshold).
        points_per_call: query points per decoder call (all shapes together); bounds the
            activations' memory (``points_per_call * hidden`` floats a layer).
        stats: filled with the points decoded and passes made per level, when given.

    Returns:
        ``(B, R, R, R)`` probabilities (``(1, R, R, R)`` for ``reduce="mean"``), indexed
        ``[b, x, y, z]``, in ``z``'s dtype.

    Raises:
        ValueError: a resolution that is not ``base_resolution * 2^k``, or another bad argument;
            the message says what to change.
    """
    levels = _levels(resolution, base_resolution)
    if z.ndim != 2:
        raise ValueError(f"z must be (B, D), got shape {tuple(z.shape)}")
    if not 0.0 < threshold < 1.0:
        raise ValueError(f"threshold must lie in (0, 1), got {threshold}")
    if upsample not in ("trilinear", "nearest"):
        raise ValueError(f"upsample must be 'trilinear' or 'nearest', got {upsample!r}")
    if dilation < 0:
        raise ValueError(f"dilation must be >= 0, got {dilation}")
    if reduce not in ("none", "mean"):
        raise ValueError(f"reduce must be 'none' or 'mean', got {reduce!r}")
    if points_per_call < 1:
        raise ValueError(f"points_per_call must be >= 1, got {points_per_call}")
    mean = reduce == "mean"
    level = math.log(threshold / (1 - threshold))
    B = len(z)

    # The coarse grid, decoded densely: point features once for all shapes (decode_grid's way).
    r = levels[0]
    axis = _axis(r, z)
    grid = torch.stack(torch.meshgrid(axis, axis, axis, indexing="ij"), dim=-1).reshape(-1, 3)
    chunk = min(len(grid), points_per_call)
    shapes = max(1, points_per_call // chunk)
    coarse = torch.empty(B, len(grid), device=z.device, dtype=z.dtype)
    for i in range(0, len(grid), chunk):
        features = vae.point_features(grid[i : i + chunk][None])
        for b in range(0, B, shapes):
            coarse[b : b + shapes, i : i + chunk] = vae.decode_features(features, z[b : b + shapes])
    if mean:
        probs = torch.sigmoid(coarse).mean(0, keepdim=True)
        logits = _to_logits(probs)
    else:
        logits, probs = coarse, torch.sigmoid(coarse)
    logits = logits.reshape(-1, r, r, r)
    probs = probs.reshape(-1, r, r, r)
    known = torch.ones_like(logits, dtype=torch.bool)
    if stats is not None:
        stats.resolutions.append(r)
        stats.points.append(B * len(grid))
        stats.passes.append(1)

    for r in levels[1:]:
        axis = _axis(r, z)
        logits = _upsample(logits, upsample)
        probs = torch.sigmoid(logits)  # replaced where decoded
        known = torch.zeros_like(logits, dtype=torch.bool)
        flat_logits, flat_probs, flat_known = logits.view(-1), probs.view(-1), known.view(-1)
        todo = _dilate(surface_band(logits >= level), dilation).view(-1).nonzero().squeeze(1)
        points = passes = 0
        while len(todo):
            group, x, y, zz = _unflatten(todo, r)
            where = torch.stack([axis[x], axis[y], axis[zz]], dim=-1)
            new_logits, new_probs = _decode_at(vae, z, where, group, mean, points_per_call)
            flat_logits[todo] = new_logits.to(logits.dtype)
            flat_probs[todo] = new_probs.to(probs.dtype)
            flat_known[todo] = True
            points += len(todo) * (B if mean else 1)
            passes += 1
            todo = _closure(todo, (x, y, zz), flat_logits, flat_known, level, r)
        if stats is not None:
            stats.resolutions.append(r)
            stats.points.append(points)
            stats.passes.append(passes)
    if stats is not None:
        stats.decoded = known
    return probs


def _decode_at(
    vae: OccupancyVAE,
    z: torch.Tensor,
    points: torch.Tensor,
    index: torch.Tensor,
    mean: bool,
    points_per_call: int,
) -> tuple[torch.Tensor, torch.Tensor]:
    """Logits and probabilities ``(N,)`` at ``points (N, 3)`` of shapes ``index (N,)``; for
    ``mean``, of the mean probability of all ``B`` shapes at each point."""
    logits = torch.empty(len(points), device=z.device, dtype=z.dtype)
    probs = torch.empty_like(logits)
    chunk = max(1, points_per_call // len(z)) if mean else points_per_call
    for i in range(0, len(points), chunk):
        features = vae.point_features(points[i : i + chunk])
        if mean:
            p = torch.sigmoid(vae.decode_features(features[None], z)).mean(0)
            probs[i : i + chunk] = p
            logits[i : i + chunk] = _to_logits(p)
        else:
            lg = vae.decode_gathered(features, z, index[i : i + chunk])
            logits[i : i + chunk] = lg
            probs[i : i + chunk] = torch.sigmoid(lg)
    return logits, probs

"""Several touches of one shape as one condition: the union of their contacts and free space.

A touch set of ``T`` grasp slots, each with ``K`` contact slots and ``F`` free-space slots, is
laid out as one grasp of ``T * K`` contacts and ``T * F`` free points: slot ``t`` of the union
holds touch ``t``'s points, and touches not chosen are masked out. So a point-set conditioner
(``conditioner/pointnet``) reads ``k`` touches as it reads one, and with ``k = 1`` it gets the
one-grasp condition exactly (the other slots are masked, and a masked slot does not enter the
pool).
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import torch

#: per-grasp keys a touch set unites: points with their masks
TOUCH_KEYS = ("contacts", "normals", "contact_mask", "free_points", "free_mask")
#: the mask of each united key
_MASK_OF = {
    "contacts": "contact_mask",
    "normals": "contact_mask",
    "contact_mask": "contact_mask",
    "free_points": "free_mask",
    "free_mask": "free_mask",
}


def touch_keys_read(conditioner: object | None) -> set[str] | None:
    """The batch keys a conditioner reads, or ``None`` when it cannot read a union of touches
    (no conditioner, or one that reads more than :data:`TOUCH_KEYS`: fingertips, the hand's
    configuration)."""
    keys = set(getattr(conditioner, "batch_keys", ()) or ())
    return keys if keys and keys <= set(TOUCH_KEYS) else None


def union_of_touches(
    grasps: Mapping[str, torch.Tensor | np.ndarray], chosen: torch.Tensor | np.ndarray
) -> dict[str, torch.Tensor]:
    """The union of each item's chosen touches.

    Args:
        grasps: per-grasp arrays with ``(B, T)`` in front: ``contacts (B, T, K, 3)``,
            ``normals``, ``contact_mask (B, T, K)`` and optionally ``free_points (B, T, F, 3)``
            and ``free_mask (B, T, F)``; other keys are ignored.
        chosen: ``(B, T)`` bool, the touches that count.

    Returns:
        ``contacts (B, T*K, 3)``, ``normals (B, T*K, 3)``, ``contact_mask (B, T*K)`` and,
        where given, ``free_points (B, T*F, 3)``, ``free_mask (B, T*F)``; a slot of a touch
        not chosen is masked.
    """
    chosen = torch.as_tensor(chosen, dtype=torch.bool)
    out: dict[str, torch.Tensor] = {}
    for key in TOUCH_KEYS:
        if key not in grasps:
            continue
        value = torch.as_tensor(grasps[key])
        if key.endswith("_mask"):
            value = value.bool() & chosen.to(value.device)[..., None]
        B, T = value.shape[:2]
        out[key] = value.reshape(B, T * value.shape[2], *value.shape[3:])
    missing = {_MASK_OF[k] for k in out} - set(out)
    if missing:
        raise KeyError(f"union_of_touches needs the masks {sorted(missing)} beside the points")
    return out


def draw_touches(
    valid: torch.Tensor, first: torch.Tensor, max_touches: int, generator: torch.Generator | None
) -> tuple[torch.Tensor, torch.Tensor]:
    """Random touch sets for training: ``k`` uniform in ``1 .. min(max_touches, valid
    grasps)``, the item's own grasp first, then others of its valid grasps in random order.

    Args:
        valid: ``(B, G)`` bool, the shapes' real grasp slots.
        first: ``(B,)`` each item's own grasp (it is touch 0).
        max_touches: the largest ``k``.
        generator: torch generator of the draw (``None``: the global one).

    Returns:
        ``grasps (B, T)`` grasp indices and ``chosen (B, T)`` bool, ``T = min(max_touches, G)``.
    """
    B, G = valid.shape
    T = min(max_touches, G)
    key = torch.rand(B, G, generator=generator)
    key = torch.where(valid, key, torch.full_like(key, 2.0))
    key[torch.arange(B), first] = -1.0
    grasps = key.argsort(dim=1)[:, :T]
    n_valid = valid.sum(dim=1).clamp(min=1, max=T)
    k = 1 + (torch.rand(B, generator=generator) * n_valid).long().clamp(max=T - 1)
    k = torch.minimum(k, n_valid)
    chosen = torch.arange(T)[None] < k[:, None]
    return grasps, chosen


def gather_touches(
    arrays: Mapping[str, np.ndarray], index: torch.Tensor, grasps: torch.Tensor
) -> dict[str, torch.Tensor]:
    """Per-grasp arrays ``(S, G, ...)`` of a split gathered at shapes ``index (B,)`` and their
    grasps ``grasps (B, T)``: ``(B, T, ...)`` tensors of :data:`TOUCH_KEYS` present."""
    i = index.cpu().numpy()[:, None]
    g = grasps.cpu().numpy()
    return {k: torch.from_numpy(arrays[k][i, g]) for k in TOUCH_KEYS if k in arrays}

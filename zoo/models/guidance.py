"""Classifier-free guidance (Ho and Salimans 2022), once for every task and every objective.

Training drops the condition of a share ``p_uncond`` of the items to a learned null condition
(:meth:`NullCondition.drop`); sampling combines the conditional and unconditional outputs of the
network, ``out = uncond + scale * (cond - uncond)`` (:class:`GuidedDenoiser`). The combination is
linear in whatever the network predicts (a velocity, ε, v, or EDM's network output), so the
wrapper sits between any objective and any denoiser: scale 1 is the conditional model, 0 the
unconditional one, above 1 guidance towards the condition.

The null condition is learned: a pooled vector, and one token (with a mask that keeps it), so
that no attention row is ever all-masked. Only the fields in ``fields`` are dropped; world model
guides on the actions (its ``pooled``/``tokens``) and keeps its past frames (``concat``).
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
from torch import nn

from zoo.models.condition import Condition, ConditionSizes, Field
from zoo.models.item_random import GLOBAL, Random

GUIDED_FIELDS: tuple[Field, ...] = ("pooled", "tokens")


class NullCondition(nn.Module):
    """The learned unconditional condition, and the condition dropout of training.

    Args:
        sizes: the conditioner's field widths (supplied by the task).
        p_uncond: share of training items whose condition is dropped to the null one.
        fields: the fields dropped (``concat`` cannot be: it has no learned null).

    Example:
        >>> null = NullCondition(ConditionSizes(pooled=8, tokens=8), p_uncond=0.5)
        >>> cond = Condition(pooled=torch.ones(3, 8), tokens=torch.ones(3, 2, 8))
        >>> null.null_like(cond).tokens.shape, null.null_like(cond).mask[0].tolist()
        (torch.Size([3, 2, 8]), [True, False])
    """

    def __init__(
        self,
        sizes: ConditionSizes,
        p_uncond: float = 0.1,
        fields: Sequence[Field] = GUIDED_FIELDS,
    ) -> None:
        super().__init__()
        if not 0 <= p_uncond < 1:
            raise ValueError(f"p_uncond must lie in [0, 1), got {p_uncond}")
        if "concat" in fields:
            raise ValueError("classifier-free guidance drops pooled and tokens, not concat")
        self.p_uncond = p_uncond
        self.fields = tuple(f for f in fields if getattr(sizes, f))
        if not self.fields:
            raise ValueError(
                f"the conditioner gives none of the guided fields {list(fields)}: nothing to drop"
            )
        # zeros: making the null condition draws no random number
        self.pooled = nn.Parameter(torch.zeros(sizes.pooled)) if sizes.pooled else None
        self.token = nn.Parameter(torch.zeros(sizes.tokens)) if sizes.tokens else None

    def null_like(self, cond: Condition) -> Condition:
        """The null condition for every item of ``cond`` (same shapes; the null tokens are one
        learned token and masked padding up to ``cond``'s token count)."""
        return self._mixed(cond, torch.ones(len(cond), dtype=torch.bool, device=self._device(cond)))

    def drop(self, cond: Condition, rng: Random | None = None) -> Condition:
        """``cond`` with each item's guided fields replaced by the null ones with probability
        ``p_uncond`` (one uniform number an item, from ``rng``)."""
        if self.p_uncond == 0:
            return cond
        u = (GLOBAL if rng is None else rng).rand((len(cond),), self._device(cond))
        return self._mixed(cond, u < self.p_uncond)

    def _device(self, cond: Condition) -> torch.device:
        return next(v for v in (cond.pooled, cond.tokens, cond.concat) if v is not None).device

    def _mixed(self, cond: Condition, dropped: torch.Tensor) -> Condition:
        """``cond`` with the guided fields of the items ``dropped (B,)`` set to null."""
        pooled, tokens, mask = cond.pooled, cond.tokens, cond.mask
        if "pooled" in self.fields and pooled is not None:
            null = self.pooled.to(pooled.dtype).expand_as(pooled)
            pooled = torch.where(dropped[:, None], null, pooled)
        if "tokens" in self.fields and tokens is not None:
            null = torch.zeros_like(tokens)
            null[:, 0] = self.token.to(tokens.dtype)
            null_mask = torch.zeros_like(mask)
            null_mask[:, 0] = True
            tokens = torch.where(dropped[:, None, None], null, tokens)
            mask = torch.where(dropped[:, None], null_mask, mask)
        return Condition(pooled=pooled, tokens=tokens, mask=mask, concat=cond.concat)


class GuidedDenoiser(nn.Module):
    """A denoiser whose output is guided: ``uncond + scale * (cond - uncond)``.

    Scale 1 calls the network once, on the condition; scale 0 once, on the null condition; any
    other scale once on a batch of both (twice the items: one network evaluation of 2B). Every
    objective's sampler takes it where it takes a denoiser.

    Args:
        denoiser: ``forward(x, t, cond)``.
        null: the task's learned :class:`NullCondition`.
        scale: the guidance scale, >= 0.
    """

    def __init__(self, denoiser: nn.Module, null: NullCondition, scale: float) -> None:
        super().__init__()
        if scale < 0:
            raise ValueError(f"the guidance scale must be >= 0, got {scale}")
        self.denoiser = denoiser
        self.null = null
        self.scale = float(scale)

    def forward(self, x: torch.Tensor, t: torch.Tensor, cond: Condition) -> torch.Tensor:
        if self.scale == 1:
            return self.denoiser(x, t, cond)
        uncond = self.null.null_like(cond)
        if self.scale == 0:
            return self.denoiser(x, t, uncond)
        both = Condition(
            **{
                name: None
                if getattr(cond, name) is None
                else torch.cat([getattr(cond, name), getattr(uncond, name)])
                for name in ("pooled", "tokens", "mask", "concat")
            }
        )
        out_c, out_u = self.denoiser(torch.cat([x, x]), torch.cat([t, t]), both).chunk(2)
        return out_u + self.scale * (out_c - out_u)

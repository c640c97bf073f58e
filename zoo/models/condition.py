"""The condition contract: what a conditioner returns and what a denoiser reads.

A conditioner maps a batch to one :class:`Condition`; a denoiser takes that value and uses the
fields it needs: the MLP family reads the ``pooled`` vector, attention UNets the ``tokens`` (with
their ``mask``), and a UNet stacks ``concat`` on its input channels (the visual-prediction paper's
past frames). Classifier-free guidance drops fields of it by name (:meth:`Condition.drop`).

:class:`ConditionSizes` says how wide each field is. The task learns it from the conditioner
before it builds the denoiser, so that a recipe never spells out a denoiser's condition size.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, fields, replace
from typing import Literal

import torch
from torch import nn

Field = Literal["pooled", "tokens", "concat"]
FIELDS: tuple[Field, ...] = ("pooled", "tokens", "concat")


@dataclass(frozen=True)
class ConditionSizes:
    """The widths of a conditioner's :class:`Condition` fields (0: the field is absent).

    Attributes:
        pooled: ``C`` of ``pooled (B, C)``.
        tokens: ``C`` of ``tokens (B, L, C)`` (any number ``L`` of tokens).
        concat: ``C'`` of ``concat (B, C', *spatial)``.
    """

    pooled: int = 0
    tokens: int = 0
    concat: int = 0

    def __post_init__(self) -> None:
        for name in FIELDS:
            value = getattr(self, name)
            if not isinstance(value, int) or isinstance(value, bool) or value < 0:
                raise ValueError(f"condition size {name} must be an integer >= 0, got {value!r}")

    @property
    def present(self) -> tuple[Field, ...]:
        """The fields with a non-zero width, in the order of :data:`FIELDS`."""
        return tuple(name for name in FIELDS if getattr(self, name))


@dataclass(frozen=True)
class Condition:
    """One batch's condition: a pooled vector, a set of tokens with its mask, stacked channels.

    Any field may be absent (``None``); those present share the batch size ``B``.

    Attributes:
        pooled: ``(B, C)``, one vector per item.
        tokens: ``(B, L, C)``, a set or sequence of ``L`` vectors per item.
        mask: ``(B, L)`` bool, ``True`` for a real token; all ``True`` when tokens come without
            one, and only given with tokens.
        concat: ``(B, C', *spatial)``, stacked on the denoiser input's channels, so its spatial
            size is the latent's.

    Example:
        >>> cond = Condition(pooled=torch.zeros(2, 8), tokens=torch.zeros(2, 5, 16))
        >>> len(cond), cond.mask.shape, cond.sizes
        (2, torch.Size([2, 5]), ConditionSizes(pooled=8, tokens=16, concat=0))
        >>> cond.drop("tokens").tokens is None
        True
    """

    pooled: torch.Tensor | None = None
    tokens: torch.Tensor | None = None
    mask: torch.Tensor | None = None
    concat: torch.Tensor | None = None

    def __post_init__(self) -> None:
        ranks = {"pooled": 2, "tokens": 3}
        for name, rank in ranks.items():
            value = getattr(self, name)
            if value is not None and value.dim() != rank:
                raise ValueError(
                    f"Condition.{name} must have {rank} dimensions, got shape {tuple(value.shape)}"
                )
        if self.concat is not None and self.concat.dim() < 2:
            raise ValueError(
                f"Condition.concat must be (B, C', *spatial), got shape {tuple(self.concat.shape)}"
            )
        if self.mask is not None:
            if self.tokens is None:
                raise ValueError("Condition.mask is the tokens' mask: give tokens with it")
            if self.mask.shape != self.tokens.shape[:2]:
                raise ValueError(
                    f"Condition.mask must be (B, L) = {tuple(self.tokens.shape[:2])} of the tokens, "
                    f"got {tuple(self.mask.shape)}"
                )
            object.__setattr__(self, "mask", self.mask.bool())
        elif self.tokens is not None:
            mask = torch.ones(self.tokens.shape[:2], dtype=torch.bool, device=self.tokens.device)
            object.__setattr__(self, "mask", mask)
        batch = {len(v) for v in (self.pooled, self.tokens, self.concat) if v is not None}
        if len(batch) > 1:
            raise ValueError(f"Condition fields disagree on the batch size: {sorted(batch)}")

    def __len__(self) -> int:
        """The batch size ``B`` (0 for a condition without fields)."""
        for value in (self.pooled, self.tokens, self.concat):
            if value is not None:
                return len(value)
        return 0

    @property
    def sizes(self) -> ConditionSizes:
        """The widths of the fields present."""
        return ConditionSizes(
            pooled=0 if self.pooled is None else self.pooled.shape[-1],
            tokens=0 if self.tokens is None else self.tokens.shape[-1],
            concat=0 if self.concat is None else self.concat.shape[1],
        )

    def drop(self, *names: Field) -> Condition:
        """This condition without the named fields (``"tokens"`` drops the mask with them)."""
        unknown = [n for n in names if n not in FIELDS]
        if unknown:
            raise ValueError(f"unknown condition fields {unknown}; fields: {', '.join(FIELDS)}")
        changes = {name: None for name in names}
        if "tokens" in names:
            changes["mask"] = None
        return replace(self, **changes)

    def map(self, fn: Callable[[torch.Tensor], torch.Tensor]) -> Condition:
        """``fn`` applied to every tensor present (the mask included): ``cond.map(lambda t:
        t[:4])`` takes the first four items, ``cond.map(lambda t: t.to(device))`` moves it."""
        return Condition(
            **{
                f.name: None if getattr(self, f.name) is None else fn(getattr(self, f.name))
                for f in fields(self)
            }
        )


def pooled_or_none(cond: Condition | torch.Tensor | None) -> torch.Tensor | None:
    """The pooled vector ``(B, C)`` of a condition (a plain tensor is taken as one), or ``None``."""
    if cond is None or isinstance(cond, torch.Tensor):
        return cond
    return cond.pooled


class Conditioner(nn.Module):
    """Base class of conditioners: ``forward(batch) -> Condition``.

    A parameter annotated with this class (or ``Factory[Conditioner]``) takes a ``conditioner``
    node in a recipe.

    Attributes:
        sizes: the widths of the :class:`Condition` fields that :meth:`forward` returns; the
            task reads them to build the denoiser. Set it in ``__init__``.
        batch_keys: the batch keys :meth:`forward` reads; a batch of just these keys suffices,
            so a task may feed the conditioner stored arrays of exactly these.
    """

    zoo_kind = "conditioner"
    sizes: ConditionSizes = ConditionSizes()
    batch_keys: tuple[str, ...] = ()

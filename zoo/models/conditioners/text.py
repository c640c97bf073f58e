"""A prompt by a small transformer over the grammar's words: ``conditioner/text``.

Voxel LDM encodes prompts with CLIP; offline, this is the default: the prompt's token ids
(:mod:`zoo.geometry.prompts`) through a learned embedding with learned positions and a few
pre-norm transformer layers, trained with the denoiser. ``text_clip``
(:mod:`.pretrained`) is the paper's frozen CLIP text tower.
"""

from __future__ import annotations

import torch
from torch import nn

from zoo.geometry.prompts import MAX_TOKENS, PAD_ID, VOCABULARY
from zoo.models.condition import Condition, Conditioner, ConditionSizes
from zoo.registry import CONDITIONERS


def prompt_mask(ids: torch.Tensor) -> torch.Tensor:
    """``(B, L)`` bool, ``True`` on a prompt's words; an all-padding prompt keeps its first
    token, so that no attention row is empty."""
    mask = ids != PAD_ID
    mask[:, 0] |= ~mask.any(dim=1)
    return mask


def masked_mean(tokens: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    """The mean ``(B, C)`` of ``tokens (B, L, C)`` over the tokens where ``mask (B, L)``."""
    weights = mask.to(tokens.dtype)[..., None]
    return (tokens * weights).sum(1) / weights.sum(1).clamp_min(1.0)


@CONDITIONERS.register("text")
class PromptTransformer(Conditioner):
    """A transformer encoder over a prompt's grammar tokens.

    Args:
        dim: the token width.
        layers: transformer layers.
        heads: attention heads a layer (``dim`` must divide by it).
        dropout: dropout inside the layers.
        key: the batch key of the token ids.

    Shapes:
        ``forward(batch) -> Condition(pooled (B, dim), tokens (B, L, dim), mask (B, L))`` from
        ``batch[key] (B, L)`` int token ids, ``L <= MAX_TOKENS``; ``pooled`` is the mean of the
        words' tokens.

    Example:
        >>> from zoo.geometry.prompts import tokenize
        >>> enc = PromptTransformer(dim=16, layers=1, heads=2)
        >>> ids = torch.from_numpy(tokenize("a tall box")[0])[None]
        >>> cond = enc({"prompt": ids})
        >>> cond.tokens.shape, cond.mask[0, :4].tolist()
        (torch.Size([1, 16, 16]), [True, True, True, False])
    """

    def __init__(
        self, dim: int = 64, layers: int = 2, heads: int = 4, dropout: float = 0.0,
        key: str = "prompt",
    ) -> None:  # fmt: skip
        super().__init__()
        if dim < 1 or layers < 1 or heads < 1 or dim % heads:
            raise ValueError(
                f"conditioner text: dim ({dim}) must be a multiple of heads ({heads}), both >= 1, "
                f"and layers >= 1 (got {layers})"
            )
        self.key = key
        self.batch_keys = (key,)
        self.sizes = ConditionSizes(pooled=dim, tokens=dim)
        self.embedding = nn.Embedding(len(VOCABULARY), dim, padding_idx=PAD_ID)
        self.position = nn.Parameter(torch.randn(MAX_TOKENS, dim) * 0.02)
        layer = nn.TransformerEncoderLayer(
            dim, heads, 4 * dim, dropout, batch_first=True, norm_first=True
        )
        self.encoder = nn.TransformerEncoder(layer, layers, enable_nested_tensor=False)
        self.norm = nn.LayerNorm(dim)

    def forward(self, batch: dict[str, torch.Tensor]) -> Condition:
        ids = batch[self.key].long()
        if ids.dim() != 2 or ids.shape[1] > MAX_TOKENS:
            raise ValueError(
                f"batch[{self.key!r}] must be (B, L <= {MAX_TOKENS}) token ids, got shape "
                f"{tuple(ids.shape)}"
            )
        if ids.numel() and (ids.min() < 0 or ids.max() >= len(VOCABULARY)):
            raise ValueError(f"token ids outside the grammar's vocabulary [0, {len(VOCABULARY)})")
        mask = prompt_mask(ids)
        x = self.embedding(ids) + self.position[: ids.shape[1]]
        x = self.norm(self.encoder(x, src_key_padding_mask=~mask))
        return Condition(pooled=masked_mean(x, mask), tokens=x, mask=mask)

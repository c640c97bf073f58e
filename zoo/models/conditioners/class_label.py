"""A class label by a learned embedding: ``conditioner/class_label``.

The pre-grasp paper's class-conditional voxel latent diffusion: the shape's family is its class. The
embedding is both the pooled vector (FiLM) and a single token (cross-attention), so that it
feeds either kind of denoiser.
"""

from __future__ import annotations

import torch
from torch import nn

from zoo.models.condition import Condition, Conditioner, ConditionSizes
from zoo.registry import CONDITIONERS


@CONDITIONERS.register("class_label")
class ClassEmbedding(Conditioner):
    """``nn.Embedding`` of ``batch[key]``, as one token and as the pooled vector.

    Args:
        n_classes: the number of classes (supplied by the task: the data's families).
        dim: the embedding's width.
        key: the batch key of the labels, integers in ``[0, n_classes)``.

    Shapes:
        ``forward(batch) -> Condition(pooled (B, dim), tokens (B, 1, dim))`` from
        ``batch[key] (B,)``.

    Example:
        >>> enc = ClassEmbedding(n_classes=3, dim=8)
        >>> cond = enc({"family": torch.tensor([0, 2])})
        >>> cond.pooled.shape, cond.tokens.shape
        (torch.Size([2, 8]), torch.Size([2, 1, 8]))
    """

    def __init__(self, n_classes: int, dim: int = 64, key: str = "family") -> None:
        super().__init__()
        if n_classes < 1 or dim < 1:
            raise ValueError(f"n_classes and dim must be >= 1, got {n_classes} and {dim}")
        self.n_classes = n_classes
        self.key = key
        self.batch_keys = (key,)
        self.sizes = ConditionSizes(pooled=dim, tokens=dim)
        self.embedding = nn.Embedding(n_classes, dim)

    def forward(self, batch: dict[str, torch.Tensor]) -> Condition:
        labels = batch[self.key].long()
        if labels.numel() and (labels.min() < 0 or labels.max() >= self.n_classes):
            raise ValueError(
                f"class labels {batch[self.key].unique().tolist()} outside [0, {self.n_classes})"
            )
        emb = self.embedding(labels)
        return Condition(pooled=emb, tokens=emb[:, None])

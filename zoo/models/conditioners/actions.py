"""The visual-prediction paper's condition of the next frame, ``conditioner/actions``: the K past
frames stacked on the input channels, and the K actions encoded into one vector (FiLM's ``a``).
"""

from __future__ import annotations

import torch
from torch import nn

from zoo.models.condition import Condition, Conditioner, ConditionSizes
from zoo.registry import CONDITIONERS


@CONDITIONERS.register("actions")
class ActionConditioner(Conditioner):
    """Past frames as ``concat`` and an MLP encoding of the actions as ``pooled``.

    Classifier-free guidance drops the ``pooled`` actions and keeps the frames
    (:mod:`zoo.models.guidance`), so the unconditional model is "the same past, no actions".

    Args:
        context_frames: ``K`` (supplied by the task).
        action_dim: ``A``, values of one action (supplied).
        channels: ``C``, channels of a frame (supplied).
        dim: width of the action encoding.
        hidden: hidden width of the encoder's MLP.

    Shapes: ``batch["context"] (B, K, C, H, W)`` in [0, 1], ``batch["actions"] (B, K, A)``
    (standardised) -> ``pooled (B, dim)``, ``concat (B, K * C, H, W)`` in [-1, 1].

    Example:
        >>> enc = ActionConditioner(context_frames=5, action_dim=4, channels=3, dim=32)
        >>> cond = enc({"context": torch.rand(2, 5, 3, 16, 16), "actions": torch.randn(2, 5, 4)})
        >>> cond.pooled.shape, cond.concat.shape
        (torch.Size([2, 32]), torch.Size([2, 15, 16, 16]))
    """

    batch_keys = ("context", "actions")

    def __init__(
        self,
        context_frames: int,
        action_dim: int,
        channels: int = 3,
        dim: int = 128,
        hidden: int = 256,
    ) -> None:
        super().__init__()
        if min(context_frames, action_dim, channels, dim, hidden) < 1:
            raise ValueError("context_frames, action_dim, channels, dim and hidden must be >= 1")
        self.context_frames = context_frames
        self.action_dim = action_dim
        self.encoder = nn.Sequential(
            nn.Linear(context_frames * action_dim, hidden),
            nn.SiLU(),
            nn.Linear(hidden, hidden),
            nn.SiLU(),
            nn.Linear(hidden, dim),
        )
        self.sizes = ConditionSizes(pooled=dim, concat=context_frames * channels)

    def forward(self, batch: dict[str, torch.Tensor]) -> Condition:
        context, actions = batch["context"], batch["actions"]
        k = self.context_frames
        if context.dim() != 5 or context.shape[1] != k:
            raise ValueError(
                f"batch['context'] must be (B, {k}, C, H, W), got {tuple(context.shape)}"
            )
        if actions.shape[1:] != (k, self.action_dim):
            raise ValueError(
                f"batch['actions'] must be (B, {k}, {self.action_dim}), got {tuple(actions.shape)}"
            )
        pooled = self.encoder(actions.flatten(1).to(context.dtype))
        return Condition(pooled=pooled, concat=context.flatten(1, 2) * 2 - 1)

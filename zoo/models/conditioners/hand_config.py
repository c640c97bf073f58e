"""The hand configuration by an MLP: ``conditioner/hand_config``.

Seed Table III row "cond: hand config" (Sec. III-D: hand position and orientation and the three
joint angles of each of the four fingers, an 18-dimensional array, mapped to the condition
dimension by an MLP; no forward kinematics needed).
"""

from __future__ import annotations

import torch
from torch import nn

from zoo.models.condition import Condition, Conditioner, ConditionSizes
from zoo.models.vae import mlp
from zoo.registry import CONDITIONERS

#: ``zoo.systems.shape_from_grasp.hand.HAND_CONFIG_DIM`` (not imported: models stay free of the mesh
# stack)
HAND_CONFIG_DIM = 18


@CONDITIONERS.register("hand_config")
class HandConfigMLP(Conditioner):
    """MLP (``layers`` hidden layers of width ``hidden``, ReLU) on ``hand_config``, then a
    linear layer to the condition.

    ``hand_config`` is ``[0:3]`` base position, ``[3:6]`` base rotation vector, ``[6:18]``
    joint angles in radians (see :mod:`zoo.systems.shape_from_grasp.hand`).

    Args:
        cond_dim: size of the condition.
        hidden: width of the hidden layers.
        layers: number of hidden layers (0: a single linear map).

    Shapes:
        ``forward(batch) -> Condition(pooled (B, cond_dim))`` from ``batch["hand_config"] (B, 18)``.

    Example:
        >>> enc = HandConfigMLP(cond_dim=16, hidden=32, layers=2)
        >>> enc({"hand_config": torch.zeros(2, 18)}).pooled.shape
        torch.Size([2, 16])
    """

    batch_keys = ("hand_config",)

    def __init__(self, cond_dim: int = 128, hidden: int = 128, layers: int = 2) -> None:
        super().__init__()
        if layers < 0:
            raise ValueError(f"layers must be >= 0, got {layers}")
        self.cond_dim = cond_dim
        self.sizes = ConditionSizes(pooled=cond_dim)
        self.net = nn.Sequential(
            mlp(HAND_CONFIG_DIM, hidden, layers),
            nn.Linear(hidden if layers else HAND_CONFIG_DIM, cond_dim),
        )

    def forward(self, batch: dict[str, torch.Tensor]) -> Condition:
        config = batch["hand_config"]
        if config.shape[-1] != HAND_CONFIG_DIM:
            raise ValueError(
                f"hand_config has {config.shape[-1]} numbers per grasp; this conditioner "
                f"expects {HAND_CONFIG_DIM} (position, rotation vector, 12 joint angles)"
            )
        return Condition(pooled=self.net(config))

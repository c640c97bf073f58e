"""The Vision2Touch paper's cluster fusion module (Sec. 3.2, Fig. 2 (2)): a material cluster's
embedding, spread over the generator's bottleneck and passed through 4 residual blocks, joined with
the
generator's innermost features."""

from __future__ import annotations

import torch
from torch import nn

from zoo.models.attention import _groups


class ResidualBlock(nn.Module):
    """``x + conv(GroupNorm-ReLU-conv(GroupNorm-ReLU(x)))``, 3 × 3, widths kept."""

    def __init__(self, channels: int) -> None:
        super().__init__()
        self.body = nn.Sequential(
            nn.GroupNorm(_groups(channels), channels),
            nn.ReLU(),
            nn.Conv2d(channels, channels, 3, padding=1),
            nn.GroupNorm(_groups(channels), channels),
            nn.ReLU(),
            nn.Conv2d(channels, channels, 3, padding=1),
        )

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return x + self.body(x)


class ClusterFusion(nn.Module):
    """``(B,)`` cluster indices -> ``(B, channels, side, side)``: a learned embedding per
    cluster, repeated over the bottleneck's positions, then ``blocks`` residual blocks.

    Example:
        >>> ClusterFusion(clusters=8, channels=16)(torch.tensor([0, 3]), side=5).shape
        torch.Size([2, 16, 5, 5])
    """

    def __init__(self, clusters: int, channels: int, blocks: int = 4) -> None:
        super().__init__()
        self.embedding = nn.Embedding(clusters, channels)
        self.blocks = nn.Sequential(*(ResidualBlock(channels) for _ in range(blocks)))

    def forward(self, clusters: torch.Tensor, side: int) -> torch.Tensor:
        x = self.embedding(clusters)[:, :, None, None].expand(-1, -1, side, side)
        return self.blocks(x.contiguous())

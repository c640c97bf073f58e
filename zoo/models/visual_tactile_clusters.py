"""The Vision2Touch paper's visual-tactile clustering networks (Sec. 3.2): a joint encoder of an
image and its tactile properties whose softmax output is a material's cluster (trained with Deep
Adaptive Clustering, :mod:`zoo.systems.vision_to_touch.clusters`), and a head that predicts that
cluster from the
image alone, for test time, when no tactile data exists."""

from __future__ import annotations

from collections.abc import Sequence

import torch
from torch import nn

from zoo.models.property_cnn import conv_trunk


class VisualTactileClusters(nn.Module):
    """Joint cluster logits of (image, properties) and image-only cluster logits.

    Args:
        clusters: ``K``, the number of clusters.
        properties: ``P``, tactile properties an item (the location means).
        channels: widths of each image trunk's levels (:func:`~zoo.models.property_cnn.conv_trunk`).
        hidden: width of the tactile MLP and of the joint layer.
        sharpness: the joint logits' scale. DAC reinforces the pair similarities it starts
            from; outputs near uniform at initialisation make every pair look alike, sharper ones
            start from a partition that follows the inputs (measured: on the built-in
            properties alone, adjusted Rand index with the types 0.96 at 30, 0.06 at 1).

    The properties enter standardised by the training set's per-property mean and std
    (:meth:`set_property_statistics`).

    Example:
        >>> net = VisualTactileClusters(clusters=4, channels=(8, 8), hidden=16)
        >>> images, values = torch.rand(3, 3, 32, 32), torch.rand(3, 15) * 100
        >>> net.joint_logits(images, values).shape, net.head_logits(images).shape
        (torch.Size([3, 4]), torch.Size([3, 4]))
    """

    def __init__(
        self,
        clusters: int = 8,
        properties: int = 15,
        channels: Sequence[int] = (16, 32, 64),
        hidden: int = 64,
        sharpness: float = 30.0,
    ) -> None:
        super().__init__()
        if clusters < 2:
            raise ValueError(f"clusters must be >= 2, got {clusters}")
        self.clusters = clusters
        self.sharpness = sharpness
        self.register_buffer("property_mean", torch.zeros(properties))
        self.register_buffer("property_std", torch.ones(properties))
        self.image_trunk, width = conv_trunk(3, channels)
        self.tactile = nn.Sequential(
            nn.Linear(properties, hidden), nn.SiLU(), nn.Linear(hidden, hidden)
        )
        self.joint = nn.Sequential(
            nn.Linear(width + hidden, hidden), nn.SiLU(), nn.Linear(hidden, clusters)
        )
        self.head_trunk, head_width = conv_trunk(3, channels)
        self.head = nn.Linear(head_width, clusters)

    def joint_logits(self, images: torch.Tensor, values: torch.Tensor) -> torch.Tensor:
        """``images (B, 3, S, S)`` in [0, 1], ``values (B, P)`` -> ``(B, K)``."""
        seen = self.image_trunk(images * 2 - 1).mean(dim=(2, 3))
        felt = self.tactile((values - self.property_mean) / self.property_std)
        return self.sharpness * self.joint(torch.cat([seen, felt], dim=1))

    def set_property_statistics(self, values: torch.Tensor) -> None:
        """Standardise the properties by those of ``values (N, P)`` (the training set's)."""
        self.property_mean.copy_(values.mean(0))
        self.property_std.copy_(values.std(0).clamp_min(1e-6))

    def head_logits(self, images: torch.Tensor) -> torch.Tensor:
        """``images (B, 3, S, S)`` -> ``(B, K)``: the cluster guessed from the image alone."""
        return self.head(self.head_trunk(images * 2 - 1).mean(dim=(2, 3)))

    def assign(self, images: torch.Tensor, values: torch.Tensor) -> torch.Tensor:
        """``(B,)`` long: each material's cluster, from its image and properties."""
        return self.joint_logits(images, values).argmax(dim=1)

    def predict(self, images: torch.Tensor) -> torch.Tensor:
        """``(B,)`` long: the cluster predicted from the image alone."""
        return self.head_logits(images).argmax(dim=1)

"""What every tactile code provides: an exact image of a property array and its inverse."""

from __future__ import annotations

import torch
from torch import nn


class TactileCode(nn.Module):
    """Codes ``(B, L, P)`` property values (``L`` locations, ``P`` properties, each within
    ``[0, value_range]``) as ``(B, 1, S, S)`` images in ``[-1, 1]``, and reads them back.

    A subclass sets :attr:`size` (``S``, the side the networks see) and implements
    :meth:`encode` and :meth:`decode_locations`; :meth:`decode` averages the locations.
    """

    zoo_kind = "tactile_code"
    #: the side of the code images
    size: int
    #: locations and properties per item
    locations: int
    properties: int

    def encode(self, values: torch.Tensor) -> torch.Tensor:
        """``(B, L, P)`` values -> ``(B, 1, S, S)`` code images."""
        raise NotImplementedError

    def encode_uniform(self, values: torch.Tensor) -> torch.Tensor:
        """``(B, P)`` values, the same at every location (an estimate of the location mean)
        -> ``(B, 1, S, S)`` code images."""
        return self.encode(values[:, None].expand(-1, self.locations, -1))

    def decode_locations(self, images: torch.Tensor) -> torch.Tensor:
        """``(B, 1, S, S)`` code images (real or generated) -> ``(B, L, P)`` values."""
        raise NotImplementedError

    def decode(self, images: torch.Tensor) -> torch.Tensor:
        """``(B, 1, S, S)`` code images -> ``(B, P)``: each property averaged over its
        locations."""
        return self.decode_locations(images).mean(dim=1)

    def forward(self, values: torch.Tensor) -> torch.Tensor:
        return self.encode(values)

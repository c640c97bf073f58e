"""Plain ``torch.nn.Module`` components: encodings, VAEs, denoisers, objectives, conditioners.

Importing this package registers zoo's own models.
"""

from zoo.models.encodings import IdentityEncoding, PositionalEncoding, SinusoidalEncoding
from zoo.models.vae import OccupancyVAE, decode_grid

__all__ = [
    "IdentityEncoding",
    "OccupancyVAE",
    "PositionalEncoding",
    "SinusoidalEncoding",
    "decode_grid",
]

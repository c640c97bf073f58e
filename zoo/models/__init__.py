"""Plain ``torch.nn.Module`` components: encodings, VAEs, denoisers, objectives, conditioners.

Importing this package registers zoo's own models.
"""

from zoo.models.conditioners import Conditioner, VAEContactEncoder
from zoo.models.denoisers import Denoiser, ResMLP
from zoo.models.encodings import IdentityEncoding, PositionalEncoding, SinusoidalEncoding
from zoo.models.objectives import FlowMatching, Objective
from zoo.models.time_embedding import SinusoidalTimeEmbedding
from zoo.models.vae import OccupancyVAE, decode_grid, encode_shapes

__all__ = [
    "Conditioner",
    "Denoiser",
    "FlowMatching",
    "IdentityEncoding",
    "Objective",
    "OccupancyVAE",
    "PositionalEncoding",
    "ResMLP",
    "SinusoidalEncoding",
    "SinusoidalTimeEmbedding",
    "VAEContactEncoder",
    "decode_grid",
    "encode_shapes",
]

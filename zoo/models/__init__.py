"""Plain ``torch.nn.Module`` components: encodings, VAEs, denoisers, objectives, conditioners,
and the condition contract between the last two (:mod:`zoo.models.condition`).

Importing this package registers zoo's own models.
"""

from zoo.models.condition import Condition, Conditioner, ConditionSizes
from zoo.models.conditioners import (
    ClassEmbedding,
    HandConfigMLP,
    LatentConditioner,
    LinearFingertipEncoder,
    PointNetEncoder,
    VAEContactEncoder,
    VAEFingertipEncoder,
)
from zoo.models.denoisers import MLP, Denoiser, DiT, ResMLP, UNet, UNet1D, VectorDenoiser
from zoo.models.encodings import (
    FourierFeatureEncoding,
    IdentityEncoding,
    LearnableEncoding,
    PositionalEncoding,
    SinusoidalEncoding,
)
from zoo.models.guidance import GuidedDenoiser, NullCondition
from zoo.models.multires import decode_grid_multires
from zoo.models.objectives import DDPM, EDM, FlowMatching, Objective, Regression
from zoo.models.time_embedding import SinusoidalTimeEmbedding
from zoo.models.vae import OccupancyVAE, decode_grid, encode_shapes
from zoo.models.voxel_vae import VoxelVAE

__all__ = [
    "ClassEmbedding",
    "GuidedDenoiser",
    "NullCondition",
    "UNet",
    "VoxelVAE",
    "DDPM",
    "EDM",
    "MLP",
    "Condition",
    "ConditionSizes",
    "Conditioner",
    "Denoiser",
    "DiT",
    "FlowMatching",
    "FourierFeatureEncoding",
    "HandConfigMLP",
    "IdentityEncoding",
    "LatentConditioner",
    "LearnableEncoding",
    "LinearFingertipEncoder",
    "Objective",
    "OccupancyVAE",
    "PointNetEncoder",
    "PositionalEncoding",
    "Regression",
    "ResMLP",
    "SinusoidalEncoding",
    "SinusoidalTimeEmbedding",
    "UNet1D",
    "VAEContactEncoder",
    "VAEFingertipEncoder",
    "VectorDenoiser",
    "decode_grid",
    "decode_grid_multires",
    "encode_shapes",
]

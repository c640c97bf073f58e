"""Denoisers, registered as ``denoiser/<name>``; the MLP family of the tactile-exploration paper's
Table II.

Every denoiser has the signature ``forward(x (B, *shape), t (B,), cond: Condition | None) ->
(B, *shape)`` with ``t`` in [0, 1] whatever the objective, so any denoiser trains under any
objective; the task supplies the latent's and the condition's sizes to its constructor
(:mod:`zoo.models.denoisers.base`). The MLP family below flattens the latent and reads the
condition's pooled vector (:class:`~zoo.models.denoisers.base.VectorDenoiser`).

=========  ==================================  =============================================
name       class                               architecture
=========  ==================================  =============================================
mlp        :class:`~.mlp.MLP`                  plain MLP, time concatenated or by FiLM
resmlp     :class:`~.resmlp.ResMLP`            residual MLP with FiLM (the paper's best)
unet1d     :class:`~.unet1d.UNet1D`            1D conv UNet over the latent dimensions
dit        :class:`~.dit.DiT`                  adaLN-Zero transformer, per_dim or flat tokens
unet       :class:`~.unet.UNet`                2D/3D UNet of spatial latents (seeds 001, 003)
resnet_    :class:`~.resnet_unet.ResNetUNet`   2D UNet with a ResNet-34 encoder (the
visual-prediction paper's
unet                                           pretrained option)
=========  ==================================  =============================================

Importing this package registers all of them.
"""

from zoo.models.denoisers.base import Denoiser, TimeCondEmbedding, VectorDenoiser
from zoo.models.denoisers.dit import DiT
from zoo.models.denoisers.mlp import MLP
from zoo.models.denoisers.resmlp import ResMLP
from zoo.models.denoisers.resnet_unet import ResNetUNet
from zoo.models.denoisers.unet import UNet
from zoo.models.denoisers.unet1d import UNet1D

__all__ = [
    "MLP",
    "Denoiser",
    "DiT",
    "ResMLP",
    "ResNetUNet",
    "TimeCondEmbedding",
    "UNet",
    "UNet1D",
    "VectorDenoiser",
]

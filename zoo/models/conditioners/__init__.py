"""Condition encoders of grasp measurements (seed Table III), registered as
``conditioner/<name>``; importing this package registers them all.

A conditioner maps a grasp batch (see :mod:`zoo.models.conditioners.grasp_points`) to a
:class:`~zoo.models.condition.Condition`; each of these returns its ``pooled (B, cond_dim)``
vector:

=========================  ==========================================  =====================
name                       Table III rows                              module
=========================  ==========================================  =====================
``pointnet``               contacts / fingertips (+normals) (PointNet)  :mod:`.pointnet`
``vae_contacts``           contacts (+normals) (VAE), warm init         :mod:`.vae_points`
``vae_fingertips``         fingertips (VAE)                             :mod:`.vae_points`
``linear_fingertips``      fingertips (+normals)                        :mod:`.linear`
``hand_config``            hand config                                  :mod:`.hand_config`
=========================  ==========================================  =====================

``class_label`` (:mod:`.class_label`) embeds a class, seed 001's class-conditional voxel
diffusion: a pooled vector and one token.
"""

from zoo.models.condition import Condition, Conditioner, ConditionSizes
from zoo.models.conditioners.class_label import ClassEmbedding
from zoo.models.conditioners.grasp_points import grasp_points, point_keys
from zoo.models.conditioners.hand_config import HandConfigMLP
from zoo.models.conditioners.linear import LinearFingertipEncoder
from zoo.models.conditioners.pointnet import PointNetEncoder
from zoo.models.conditioners.vae_points import (
    LatentConditioner,
    VAEContactEncoder,
    VAEFingertipEncoder,
    VAEPointEncoder,
)

__all__ = [
    "ClassEmbedding",
    "Condition",
    "ConditionSizes",
    "Conditioner",
    "HandConfigMLP",
    "LatentConditioner",
    "LinearFingertipEncoder",
    "PointNetEncoder",
    "VAEContactEncoder",
    "VAEFingertipEncoder",
    "VAEPointEncoder",
    "grasp_points",
    "point_keys",
]

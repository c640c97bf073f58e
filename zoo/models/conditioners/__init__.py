"""Condition encoders of grasp measurements (seed Table III), registered as
``conditioner/<name>``; importing this package registers them all.

A conditioner maps a grasp batch (see :mod:`zoo.models.conditioners.base`) to a condition
``(B, out_features)``, ``out_features == cond_dim``:

=========================  ==========================================  =====================
name                       Table III rows                              module
=========================  ==========================================  =====================
``pointnet``               contacts / fingertips (+normals) (PointNet)  :mod:`.pointnet`
``vae_contacts``           contacts (+normals) (VAE), warm init         :mod:`.vae_points`
``vae_fingertips``         fingertips (VAE)                             :mod:`.vae_points`
``linear_fingertips``      fingertips (+normals)                        :mod:`.linear`
``hand_config``            hand config                                  :mod:`.hand_config`
=========================  ==========================================  =====================
"""

from zoo.models.conditioners.base import Conditioner, grasp_points, point_keys
from zoo.models.conditioners.hand_config import HandConfigMLP
from zoo.models.conditioners.linear import LinearFingertipEncoder
from zoo.models.conditioners.pointnet import PointNetEncoder
from zoo.models.conditioners.vae_points import (
    VAEContactEncoder,
    VAEFingertipEncoder,
    VAEPointEncoder,
)

__all__ = [
    "Conditioner",
    "HandConfigMLP",
    "LinearFingertipEncoder",
    "PointNetEncoder",
    "VAEContactEncoder",
    "VAEFingertipEncoder",
    "VAEPointEncoder",
    "grasp_points",
    "point_keys",
]

"""Condition encoders of grasp measurements (the tactile-exploration paper's Table III), registered
as ``conditioner/<name>``; importing this package registers them all.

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

The pre-grasp paper's voxel diffusion reads a class, a prompt or views; each of these returns a
pooled vector and tokens (with their mask):

=========================  ==========================================  =====================
name                       condition                                   module
=========================  ==========================================  =====================
``class_label``            the class (family): a learned embedding     :mod:`.class_label`
``text``                   the prompt: a small transformer, trained    :mod:`.text`
``text_clip``              the prompt: CLIP's text tower, frozen       :mod:`.pretrained`
``image``                  depth+normal views: a small CNN, trained    :mod:`.image`
``image_dinov2``           depth+normal views: DINOv2, frozen          :mod:`.pretrained`
=========================  ==========================================  =====================

The visual-prediction paper's world model reads the past frames and the actions:

=========================  ==========================================  =====================
name                       condition                                   module
=========================  ==========================================  =====================
``actions``                K past frames (concat) and the K actions    :mod:`.actions`
                           through an MLP (pooled, FiLM's scale)
=========================  ==========================================  =====================
"""

from zoo.models.condition import Condition, Conditioner, ConditionSizes
from zoo.models.conditioners.actions import ActionConditioner
from zoo.models.conditioners.class_label import ClassEmbedding
from zoo.models.conditioners.grasp_points import grasp_points, point_keys
from zoo.models.conditioners.hand_config import HandConfigMLP
from zoo.models.conditioners.image import ViewCNN
from zoo.models.conditioners.linear import LinearFingertipEncoder
from zoo.models.conditioners.pointnet import PointNetEncoder
from zoo.models.conditioners.pretrained import CLIPTextEncoder, DINOv2ImageEncoder
from zoo.models.conditioners.text import PromptTransformer
from zoo.models.conditioners.vae_points import (
    LatentConditioner,
    VAEContactEncoder,
    VAEFingertipEncoder,
    VAEPointEncoder,
)

__all__ = [
    "ActionConditioner",
    "CLIPTextEncoder",
    "ClassEmbedding",
    "DINOv2ImageEncoder",
    "Condition",
    "ConditionSizes",
    "Conditioner",
    "HandConfigMLP",
    "LatentConditioner",
    "LinearFingertipEncoder",
    "PointNetEncoder",
    "PromptTransformer",
    "VAEContactEncoder",
    "VAEFingertipEncoder",
    "VAEPointEncoder",
    "ViewCNN",
    "grasp_points",
    "point_keys",
]

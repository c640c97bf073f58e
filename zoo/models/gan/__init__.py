"""Networks of the Vision2Touch paper's conditional GAN: the ``generator`` and ``discriminator``
kinds (a U-Net from an image to a code image, a PatchGAN critic of image and code pairs) and the
cluster
fusion branch that joins a material cluster's embedding to the generator's bottleneck."""

from zoo.models.gan.base import Discriminator, Generator
from zoo.models.gan.cluster_fusion import ClusterFusion
from zoo.models.gan.patch_critic import PatchCritic, receptive_field
from zoo.models.gan.unet_generator import UNetGenerator

__all__ = [
    "ClusterFusion",
    "Discriminator",
    "Generator",
    "PatchCritic",
    "UNetGenerator",
    "receptive_field",
]

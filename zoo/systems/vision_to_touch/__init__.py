"""Vision to touch: the tactile properties of a surface predicted from its image.

After *Vision2Touch: Imaging Estimation of Surface Tactile Physical Properties*: 15 tactile
properties encoded as a Gramian Angular Summation Field image, predicted from a photograph by
a U-Net generator against a PatchGAN critic (WGAN-GP, feature matching, visual-tactile cluster
fusion; ``task/gasf_gan``), beside a CNN regression baseline (``task/tactile_regression``), the
FID feature stage of the code images (``task/code_features``) and the clusters
(``task/vt_clusters``). Main recipe: ``recipes/vision_to_touch.yaml``.

What the folder holds: the tasks ``gan`` (with ``gan_losses``), ``regression``, ``estimation``
(what both estimators share), ``code_features``, ``clusters``, ``property_rows`` (the
evaluation table), ``perturbations`` (the robustness study), ``surface_data``;
``materials`` (the procedural surfaces), ``datamodule`` (``datamodule/surfaces``) and
``surface_folder`` (a real folder of images and a CSV); ``pictures``; ``sample`` (``zoo
sample`` of a tactile checkpoint).
"""

from zoo.moved import lazy_exports

__all__ = [
    "CodeFeatureTask",
    "GASFGANTask",
    "TactileEstimationTask",
    "TactileRegressionTask",
    "VisualTactileClusterTask",
]
__getattr__ = lazy_exports(
    __name__,
    {
        "CodeFeatureTask": "zoo.systems.vision_to_touch.code_features",
        "GASFGANTask": "zoo.systems.vision_to_touch.gan",
        "TactileEstimationTask": "zoo.systems.vision_to_touch.estimation",
        "TactileRegressionTask": "zoo.systems.vision_to_touch.regression",
        "VisualTactileClusterTask": "zoo.systems.vision_to_touch.clusters",
    },
)

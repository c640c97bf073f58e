# The pre-grasp paper's text-conditional voxel latent diffusion: the voxel VAE and the classifier stages of
# voxel_ldm_class.yaml (reused when fitted), then flow matching in the VAE's 8^3 x 4 latent space
# with the attention 3D UNet reading a prompt through cross-attention (its tokens) and FiLM (their
# mean). The prompts come from the shapes' generator parameters by a fixed grammar (docs/DATA.md);
# the `text` conditioner is a small transformer trained with the model, the offline stand-in for
# the paper's CLIP (conditioner `text_clip` reads a local CLIP folder). 10% of the prompts are
# dropped for classifier-free guidance. Evaluated on test and on the held-out family's ood_test: PointFlow's
# set metrics, the classifier's accuracy against the family the prompt names (val), and whether
# the samples are as tall or flat as their prompts say; beside unconditional samples, the training
# shape of the nearest prompt, and the VAE's reconstruction. CPU size: about 13 minutes here once
# the VAE and classifier stages exist, about 22 from an empty cache.
base: [voxel_ldm_class.yaml]   # the same stages, UNet, objective, guidance and budget
description: text-conditional voxel LDM (prompt transformer, flow matching, 3D UNet, CFG), CPU size
task:
  conditioner: {name: text, dim: 64, layers: 2, heads: 4}

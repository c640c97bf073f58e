# The pre-grasp paper's image-conditional voxel latent diffusion: the voxel VAE and the classifier stages of
# voxel_ldm_class.yaml (reused when fitted), then flow matching in the VAE's 8^3 x 4 latent space
# with the attention 3D UNet reading one 64x64 depth+normal view (camera 0, fixed in the world
# frame, so the shape's yaw is visible) through cross-attention (the CNN's 8x8 tokens) and FiLM.
# The `image` conditioner is a small CNN trained with the model, the offline stand-in for the
# paper's DINOv2 (conditioner `image_dinov2` reads a local DINOv2 folder). 10% of the views are
# dropped for classifier-free guidance. Evaluated on test and on the held-out family's ood_test: IoU and
# Chamfer distance against the shape the view shows, PointFlow's set metrics and the classifier's
# accuracy (val); beside unconditional samples, the training shape of the nearest view, and the
# VAE's reconstruction. CPU size: about 13 minutes here once
# the VAE and classifier stages exist, about 22 from an empty cache.
base: [voxel_ldm_class.yaml]   # the same stages, UNet, objective, guidance and budget
description: image-conditional voxel LDM (view CNN, flow matching, 3D UNet, CFG), CPU size
task:
  conditioner: {name: image, dim: 64, channels: [32, 64], views: [0]}

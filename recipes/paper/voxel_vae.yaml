# The pre-grasp paper's voxel VAE (light) at a GPU size: channels 32 / 64 / 128, trained longer. The paper
# gives no layer widths; this size and the UNet of voxel_ldm_class.yaml put the whole model near
# the paper's 1.4 GB of weights.
base: [../voxel_vae.yaml]
description: voxel VAE (light), GPU size
task:
  vae:
    channels: [32, 64, 128]
trainer:
  max_steps: 20000
  check_val_every_n_epoch: 20

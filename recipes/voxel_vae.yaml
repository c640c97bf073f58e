# The pre-grasp paper's 3D convolutional VAE of 32^3 occupancy grids to 8^3 x 4 latents, the `light`
# variant (one conv per level, pooling down, nearest up, window attention at the end), at a size
# that learns on a 2-core CPU in a few minutes. variant: xcube is the paper's other
# implementation. The shapes are the grasp data's (same families, seeds and splits).
description: voxel VAE (light) on the built-in shapes, 32^3 -> 8^3 x 4, CPU size
seed: 0
data:
  name: voxels
  n_shapes: 2000
  val_fraction: 0.1
  heldout_family: composite
  n_heldout: 100
  resolution: 32
  batch_size: 16
task:
  name: voxel_vae
  vae:
    name: voxel
    variant: light
    resolution: 32
    channels: [8, 32, 64]      # 8 at 32^3: the full-resolution convolutions dominate the cost
    latent_channels: 4
    heads: 4
    window: 4
  lr: 2.0e-3
  kl_weight: 1.0e-5
  occupied_weight: 2.0
trainer:
  max_steps: 336            # 3 epochs of 112 batches of 16, each validated
  accelerator: auto
  devices: 1
  check_val_every_n_epoch: 1
  log_every_n_steps: 20
logger: wandb

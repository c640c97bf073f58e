# The pre-grasp paper's class-conditional voxel latent diffusion at about the paper's size (1.4 GB of
# weights): a UNet of 224 / 448 / 896 channels, two blocks a level, attention at 4^3 and 2^3,
# 100 sampling steps. For a GPU: benchmarks/voxel_sampling.py --paper times a few steps of it
# on this machine and extrapolates.
base: [../voxel_ldm_class.yaml]
description: class-conditional voxel LDM at the paper's size, for a GPU
task:
  denoiser:
    channels: 224
    channel_mult: [1, 2, 4]
    blocks: 2
    attention_levels: [1, 2]
    heads: 8
  conditioner: {name: class_label, dim: 512}
  sample_steps: 100
  batch_size: 64
trainer:
  max_steps: 200000
  check_val_every_n_epoch: 50

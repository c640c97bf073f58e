# A small 3D CNN that tells the training families apart from their 32^3 grids: it scores the
# class-conditional samples of recipes/voxel_ldm_class.yaml (voxel LDM). CPU size, about a minute.
description: 3D CNN classifier of the voxel shapes' families, CPU size
seed: 0
data: ${requires.vae.data}
requires: {vae: voxel_vae.yaml}
task:
  name: voxel_classifier
  n_classes: 4
  channels: [16, 32, 64]
  lr: 2.0e-3
trainer:
  max_steps: 896            # 8 epochs of 112 batches of 16, validated after the 4th and the 8th
  accelerator: auto
  devices: 1
  check_val_every_n_epoch: 4
  log_every_n_steps: 20
logger: wandb

# Warm-init conditional latent flow matching at the paper's sizes, for a GPU.
base: [../cond_fm_contacts_warm.yaml]
description: latent FM from contacts + normals (VAE encoder), warm-init source, the paper's sizes
requires: {vae: vae_occupancy.yaml}
task:
  conditioner: {n_points: 1024}
  sample_steps: 100
  iou_shapes: 64
  eval_shapes: null
trainer:
  max_steps: 100000
  val_check_interval: 1.0
  check_val_every_n_epoch: 50

# Occupancy VAE (the tactile-exploration paper, Sec. III-B) at a size that learns on a 2-core CPU in
# about 6.5 minutes, its data's preparation (2 minutes) aside.
# The paper's own sizes are in recipes/paper/vae_occupancy.yaml (for a GPU).
description: occupancy VAE on the built-in grasp dataset, CPU size
seed: 0
data:
  name: grasps
  n_shapes: 2000
  val_fraction: 0.1
  heldout_family: composite
  n_heldout: 100             # 50 in ood_val, 50 in ood_test; test: 200 shapes, as many as val
  grid_resolution: 32
  batch_size: 32
  # touches beyond one grasp (recipes/cond_fm_touches.yaml, refinement): the space each grasp's
  # closing fingers swept without touching, and 8 grasps of every shape outside train
  free_points: 64
  eval_grasps_per_shape: 8
task:
  name: vae
  vae:
    name: occupancy
    latent_dim: 32
    hidden: 128
    layers: 4
    encoding: {name: sinusoidal, n_freqs: 6}
    latent_every_layer: true   # +0.01 val IoU, +0.03 held-out at the same steps (main_job.md)
  # A KL weight of 1e-3 squeezed the latent to about 14 nats and capped val IoU near 0.5; at
  # 1e-4 it keeps about 100 and the ceiling reaches 0.7 (docs/results/main_job.md). The cosine
  # decay settles the last weights, so runs that differ in data order end alike.
  lr: 2.0e-3
  lr_schedule: cosine
  warmup_steps: 100
  kl_weight: 1.0e-4
  kl_ramp_steps: 1000
  # 512 points encoded and a different 512 decoded each step: cheaper than all 1024 and it
  # learns on a CPU budget (DESIGN.md, "Measured on this machine").
  encode_points: 512
  decode_points: 512
  cross_view: true
  iou_shapes: 64
trainer:
  max_steps: 2400
  accelerator: auto
  devices: 1
  # one validation, at the last step: the checkpoint is the cosine schedule's end, not a pick
  val_check_interval: ${trainer.max_steps}
  check_val_every_n_epoch: null
  log_every_n_steps: 20
logger: wandb

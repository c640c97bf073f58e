# Occupancy VAE at the paper's sizes (Sec. III-B: 4 hidden layers of 256, bottleneck 32,
# sinusoidal encoding, max pooling, all 1024 points), for a GPU.
base: [../vae_occupancy.yaml]
description: occupancy VAE on the built-in grasp dataset, the paper's sizes
task:
  vae:
    hidden: 256
    layers: 4
  encode_points: null
  decode_points: null
  cross_view: false
trainer:
  max_steps: 50000
  val_check_interval: 1.0
  check_val_every_n_epoch: 20

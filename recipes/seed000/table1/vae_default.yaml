# The tactile-exploration paper, Table I, row "bottleneck = 32 (default)": the occupancy VAE of the table's other
# rows, at CPU size: 2 hidden layers of 128, sinusoidal encoding, a 32-d bottleneck, and the same
# 512 query points encoded and decoded each step. Every other row of the table changes one thing.
base: [../../vae_occupancy.yaml]
description: "Table I: bottleneck = 32 (default), sinusoidal encoding, 2 layers"
# The settings Table I was made with (the main job's VAE has since moved to KL 1e-4 and a cosine
# learning rate, docs/results/main_job.md).
task:
  vae:
    layers: 2
    latent_every_layer: false  # Table I's decoder: z enters the first layer only
  lr: 1.0e-3
  lr_schedule: constant
  warmup_steps: 0
  kl_weight: 1.0e-3
  encode_points: 512
  decode_points: null
  cross_view: false
# Validated once, at the last step (vae_occupancy.yaml's trainer): the table reports the last
# weights, not a mid-training pick.

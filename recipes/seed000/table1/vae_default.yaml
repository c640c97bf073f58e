# Seed 000, Table I, row "bottleneck = 32 (default)": the occupancy VAE of the table's other
# rows, at CPU size: 2 hidden layers of 128, sinusoidal encoding, a 32-d bottleneck, and the same
# 512 query points encoded and decoded each step. Every other row of the table changes one thing.
base: [../../vae_occupancy.yaml]
description: "Table I: bottleneck = 32 (default), sinusoidal encoding, 2 layers"
task:
  vae:
    layers: 2
  encode_points: 512
  decode_points: null
  cross_view: false

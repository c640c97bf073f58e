# Seed 003's next-frame-target world model at the seed's size, for a GPU (see
# world_model_diff.yaml beside this file).
base: [world_model_diff.yaml]
description: action-conditioned next-frame prediction at the seed's size, next-frame target, for a GPU
task:
  target: frame

# The visual-prediction paper's next-frame-target world model at the paper's size, for a GPU (see
# world_model_diff.yaml beside this file).
base: [world_model_diff.yaml]
description: action-conditioned next-frame prediction at the paper's size, next-frame target, for a GPU
task:
  target: frame

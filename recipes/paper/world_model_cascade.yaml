# The visual-prediction paper's best model at about the paper's size, for a GPU: a cascade of 5 difference-target
# UNets of hidden width 256 (paper/world_model_diff.yaml's), horizon 10, each stage trained on
# the previous stage's rollouts over every training window (64x64 frames).
base: [world_model_diff.yaml]
description: cascade of 5 flow-matching UNets at the paper's size (hidden 256), for a GPU
cascade:
  stages: 5
task:
  cascade_stage: ${cascade.stage}
  cascade_windows: 100000     # every training window (1,800 episodes x 35, fewer the first m)
  report_steps: [1, 5, 10]

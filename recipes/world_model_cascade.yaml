# The visual-prediction paper's cascaded UNets (its Sections 3.4 and 4.3): a chain of N world models, each trained
# on the predictions of the one before it. Stage 1 is the difference model on ground-truth
# windows; before stage i trains, stage i - 1 rolls min(i - 1, 5) frames forward from a true
# window (feeding back its own predictions), and those frames become the last ones of stage i's
# context; the target is the next true frame. The last stage samples. N = cascade.stages
# (`zoo fit recipes/world_model_cascade.yaml cascade.stages=5` reuses the first 3 stages).
# CPU size, smaller than world_model_diff.yaml so that a stage, its predictions included, trains
# in 5 to 6 minutes here: 32x32 wrist frames, 1,000 steps, 2,048 predicted training windows a
# stage. About 17 minutes for 3 stages from an empty cache on a 2-core CPU. recipes/paper/ has
# the paper's size.
base: [world_model_diff.yaml]
description: cascaded flow-matching UNets (difference target), each stage trained on the previous one's predictions, CPU size
cascade:
  stages: 3
data:
  frame_size: 32
task:
  cascade_stage: ${cascade.stage}
  cascade_windows: 2048
  horizon: 10
  report_steps: [1, 5, 10]
trainer:
  max_steps: 1000

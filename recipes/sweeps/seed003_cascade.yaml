# The visual-prediction paper's comparison (its Sections 4.1-4.4) at the CPU size of recipes/world_model_cascade.yaml
# (32x32 frames, 1,000 steps a stage): next-frame flow matching, the difference target (= a
# cascade of 1), cascades of 3 and 5 (and of 3 whose stages start from the previous stage's
# weights instead of a new network), the ResNet-34 encoder pretrained on the training frames
# (its own stage, reused by hash) as a single model and as a cascade of 3, the same ResNet-34
# UNet from scratch (what the pretraining itself brings). Every row is evaluated by 10-frame
# rollouts of the wrist camera; the baseline rows (copy-last-frame, and the zeroed- and
# shuffled-action rollouts) are the first row's. The exterior camera has its own table
# (recipes/sweeps/seed003_exterior.yaml), beside its own copy-last-frame.
# Every fit evaluates test and ood_test when it finishes (issue 38), and its table is of those
# splits; docs/results/world_model_cascade_table.md is the val table this sweep wrote before
# the test splits existed, kept as it was (claims.md's provisional verdicts cited it).
# Run:   zoo sweep recipes/sweeps/seed003_cascade.yaml
# Table: zoo compare recipes/sweeps/seed003_cascade.yaml --out docs/results/world_model_cascade_test
description: "World model: frame and difference targets, cascades of 1, 3 and 5, a pretrained encoder (CPU size)"
recipe: ../world_model_cascade.yaml
points:
  - {label: "difference (cascade of 1)", set: {cascade.stages: 1}}
  - {label: "next-frame FM", set: {cascade.stages: 1, task.target: frame}}
  - {label: "cascade of 3", set: {cascade.stages: 3}}
  - {label: "cascade of 5", set: {cascade.stages: 5}}
  - {label: "cascade of 3, each stage started from the previous", set: {cascade.stages: 3, task.cascade_init: previous}}
  - {label: "pretrained encoder, single", recipe: ../world_model_cascade_pretrained.yaml, set: {cascade.stages: 1}}
  - {label: "pretrained encoder, cascade of 3", recipe: ../world_model_cascade_pretrained.yaml, set: {cascade.stages: 3}}
  - {label: "ResNet-34 from scratch, single", recipe: ../world_model_cascade_resnet.yaml, set: {cascade.stages: 1}}
  - {label: "ResNet-34 from scratch, cascade of 3", recipe: ../world_model_cascade_resnet.yaml, set: {cascade.stages: 3}}

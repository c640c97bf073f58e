# The visual-prediction paper's exterior camera (its Section 3.6): the difference model of
# recipes/world_model_cascade.yaml on the fixed exterior camera instead of the wrist's, beside
# its own copy-last-frame baseline (a camera that barely moves between frames). The paper found
# that there "even models outputting the last ground-truth frame" come close to the truth.
# The next-frame row (issue 39) asks whether the difference target relies on the actions more
# than the next-frame one where the camera barely moves (claim 003-05).
# Its table is of test and ood_test; docs/results/world_model_exterior.md is the val table of
# its first row, written before the test splits existed.
# Run:   zoo sweep recipes/sweeps/seed003_exterior.yaml
# Table: zoo compare recipes/sweeps/seed003_exterior.yaml --out docs/results/world_model_exterior_test
description: "World model: the exterior camera (CPU size)"
recipe: ../world_model_cascade.yaml
points:
  - {label: "exterior camera, difference", set: {cascade.stages: 1, data.camera: exterior}}
  - {label: "exterior camera, next-frame", set: {cascade.stages: 1, data.camera: exterior, task.target: frame}}

# The Vision2Touch paper, Table 2's robustness rows for the single-image CNN baseline: one trained
# checkpoint of recipes/tactile_regression.yaml (reused by hash after `zoo fit`) evaluated again
# under each perturbation of the evaluation images: lighting up and down, Gaussian, salt, pepper
# and salt-and-pepper noise, and viewing angles 1-25° and 1-45° from the training view. A few
# minutes: evaluation only.
# Run:   zoo sweep recipes/sweeps/seed002_robustness.yaml
# Table: zoo compare recipes/sweeps/seed002_robustness.yaml --metric 'mean_*' --metric fid --out docs/results/vision_to_touch_robustness
description: "The Vision2Touch paper's Table 2 (robustness): the CNN baseline under perturbed evaluation images"
recipe: ../tactile_regression.yaml
points:
  - {label: "CNN regressor"}
evaluate:
  perturbation: [none, lighting_up, lighting_down, gaussian, salt, pepper, salt_pepper, angle_25, angle_45]
  pictures: 0

# The Vision2Touch paper, Table 2's robustness rows: one trained checkpoint of recipes/vision_to_touch.yaml
# (reused by hash after `zoo fit`) evaluated again under each perturbation of the evaluation
# images: lighting up and down, Gaussian, salt, pepper and salt-and-pepper noise, and viewing
# angles 1-25° and 1-45° from the training view. Evaluation only: a few minutes. Its table holds
# the CNN regressor's and the training mean's rows beside the GAN's, under the same images.
# Run:   zoo sweep recipes/sweeps/seed002_gan_robustness.yaml
# Table: zoo compare recipes/sweeps/seed002_gan_robustness.yaml --metric 'mean_*' --metric fid --out docs/results/vision_to_touch_gan_robustness_test
# (docs/results/vision_to_touch_gan_robustness.md is the same on val, made before test splits)
description: "The Vision2Touch paper's Table 2 (robustness): the GAN under perturbed evaluation images"
recipe: ../vision_to_touch.yaml
points:
  - {label: "Ours"}
evaluate:
  perturbation: [none, lighting_up, lighting_down, gaussian, salt, pepper, salt_pepper, angle_25, angle_45]
  pictures: 0

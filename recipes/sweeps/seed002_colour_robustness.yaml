# Issue 39: seed 002's Table 2 robustness rows (recipes/sweeps/seed002_gan_robustness.yaml) on
# surfaces whose colour does not carry the material type (`data.colour: independent`, see
# recipes/sweeps/seed002_colour.yaml). On the colour-by-type surfaces lighting x0.6 drops the
# GAN's mean R² far below 0 because the model reads the type off the colour; the seed reports
# lighting costing its GAN almost nothing. One trained checkpoint (seed002_colour_ablation.yaml's
# "Ours", reused by hash) evaluated under each perturbation; evaluation only, a few minutes
# after it. One seed, marked as such in docs/results/claims.md.
# Run:   zoo sweep recipes/sweeps/seed002_colour_robustness.yaml
# Table: zoo compare recipes/sweeps/seed002_colour_robustness.yaml --metric 'mean_*' --metric fid --out docs/results/vision_to_touch_colour_robustness
description: "Issue 39: the Vision2Touch Table 2 robustness rows on colour-independent surfaces (one seed)"
recipe: ../vision_to_touch.yaml
set:
  requires.features.data.colour: independent
points:
  - {label: "Ours, colour independent of type"}
evaluate:
  perturbation: [none, lighting_up, lighting_down, gaussian, salt, pepper, salt_pepper, angle_25, angle_45]
  pictures: 0

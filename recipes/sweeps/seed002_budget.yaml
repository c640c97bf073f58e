# Issue 39: seed 002's GAN and CNN at equal budgets. vision_to_touch.yaml gives the GAN 2,800
# steps (560 generator updates, the critic 5 a generator step), tactile_regression.yaml the CNN
# 1,680 updates, and the GAN's val mean R² was still rising. Here both networks get the same
# number of updates of the network that predicts (1,680: the GAN 8,400 steps, its critic 5 a
# generator step as in the paper), validated every 20 epochs (every 10 for the CNN). A fit
# records its validation curve (validation.csv in the run folder) and, in metrics.json's
# `validation_curve.late_change`, how far val/mean_r2 moved over the last 20 % of its steps:
# "trained until flat" is a change below 0.01. The GAN at 560 updates is today's row (reused
# by hash after `zoo fit recipes/vision_to_touch.yaml`).
# About 30 minutes a seed for the long GAN here (a 2-core CPU).
# Run: zoo sweep recipes/sweeps/seed002_budget.yaml
# Table: zoo compare recipes/sweeps/seed002_budget.yaml --metric 'mean_*' --metric fid --out docs/results/vision_to_touch_budget_test
description: "Issue 39: vision to touch's GAN and CNN at equal numbers of updates"
recipe: ../vision_to_touch.yaml
points:
  - {label: "GAN, 560 generator updates (today's)"}
  - {label: "GAN, 1,680 generator updates (the CNN's)", set: {trainer.max_steps: 8400}}
seeds: [0, 1, 2]

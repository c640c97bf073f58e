# The Vision2Touch paper's single-image baseline: a CNN from a surface's -45° image straight to its 15 tactile
# properties, beside the per-property training mean, with per-property R² and MAE, their means
# and the FID of the GASF codes on test and on the held-out types' test half (ood_test; best.ckpt is
# chosen on val). The built-in surfaces
# stand in for the Surface Property Synesthesia data (docs/DATA.md). CPU size, a few minutes.
# Robustness (the paper's Table 2): zoo eval CKPT task.perturbation=gaussian (README, "Vision to touch").
description: CNN regression of 15 tactile properties from one surface image, CPU size
seed: 0
# the GASF features the FID is measured in: one network for every seed (a seed varies the
# models compared, not the instrument that measures them)
requires: {features: {recipe: gasf_features.yaml, seed: 0}}
data: ${requires.features.data}
task:
  name: tactile_regression
  code: ${requires.features.task.code}
  fid_extractor: ${requires.features.task.encoder}
  channels: [32, 64, 128, 256]
  lr: 1.0e-3
  weight_decay: 1.0e-4
  pictures: 4
trainer:
  max_steps: 1680           # 60 epochs of 28 batches, validated every 10
  accelerator: auto
  devices: 1
  check_val_every_n_epoch: 10
  log_every_n_steps: 20
logger: wandb

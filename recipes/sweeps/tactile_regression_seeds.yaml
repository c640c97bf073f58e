# Issue 38: the tactile regression (the Vision2Touch paper's single-image CNN baseline) on test
# and on the held-out types' test half (ood_test), over three seeds that vary initialisation,
# training order and noise of both its stages (the GASF features behind its FID, and the CNN);
# the data stay fixed (data.seed). Rows: the CNN and the per-property training mean. About 6
# minutes a seed on a 2-core CPU.
# Run: zoo sweep recipes/sweeps/tactile_regression_seeds.yaml
# Table: zoo compare recipes/sweeps/tactile_regression_seeds.yaml --metric 'mean_*' --metric fid --out docs/results/tactile_regression_test
description: "Issue 38: the tactile regression on test and ood_test, three seeds"
recipe: ../tactile_regression.yaml
points:
  - {label: "CNN from one -45° image"}
seeds: [0, 1, 2]

# Issue 38: the world model (the visual-prediction paper's main variant: flow matching of the
# wrist camera's next frame, difference target) on test and on the held-out colours' test half
# (ood_test), over three seeds that vary initialisation, training order and sampling noise; the
# episodes stay fixed (data.seed). Rows: the model's autoregressive rollouts, the same rollouts
# with zeroed and with shuffled actions (does it use the actions?), and the copy-last-frame
# baseline, each pooled over the seeds, with the model's paired differences against each. The
# seed-0 point is `zoo fit recipes/world_model_diff.yaml`, reused by hash. About 10 minutes a
# seed on this 2-core CPU.
# Run: zoo sweep recipes/sweeps/world_model_seeds.yaml
# Table: zoo compare recipes/sweeps/world_model_seeds.yaml --metric psnr --metric psnr_1 --metric psnr_10 --metric ssim --metric moved --out docs/results/world_model_test
description: "Issue 38: the world model on test and ood_test, three seeds"
recipe: ../world_model_diff.yaml
points:
  - {label: "model: flow matching, difference target"}
seeds: [0, 1, 2]

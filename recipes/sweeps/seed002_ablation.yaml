# The Vision2Touch paper, Table 2's ablation rows: the GAN of recipes/vision_to_touch.yaml without feature
# matching (alpha 0), without the estimation MSE (beta 0) and without cluster fusion, beside the
# full model (reused by hash after `zoo fit recipes/vision_to_touch.yaml`). Each point trains a
# GAN: about 10 minutes each here. The robustness rows: seed002_gan_robustness.yaml.
# Run:   zoo sweep recipes/sweeps/seed002_ablation.yaml
# Table: zoo compare recipes/sweeps/seed002_ablation.yaml --metric 'mean_*' --metric fid --out docs/results/vision_to_touch_ablation_test
# (docs/results/vision_to_touch_ablation.md is the same on val, made before test splits)
description: "The Vision2Touch paper's Table 2 (ablation): the GAN without L_fm, without L_est, without cluster fusion"
recipe: ../vision_to_touch.yaml
points:
  - {label: "Ours"}
  - {label: "w/o L_fm", set: {task.alpha: 0}}
  - {label: "w/o L_est", set: {task.beta: 0}}
  - {label: "w/o cluster fusion", set: {task.cluster_fusion: false}}

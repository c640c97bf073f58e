# Issue 38: vision to touch (the Vision2Touch paper's GAN: GASF-encoded tactile properties
# predicted from one image) on test and on the held-out types' test half (ood_test), over three
# seeds that vary initialisation, training order and noise of every stage (the GASF features
# behind its FID, the material clusters, the CNN it is compared with, and the GAN); the data
# stay fixed (data.seed). Rows: the GAN, the single-image CNN and the per-property training
# mean, each pooled over the seeds. The seed-0 point is `zoo fit recipes/vision_to_touch.yaml`,
# reused by hash.
# Run: zoo sweep recipes/sweeps/vision_to_touch_seeds.yaml
# Table: zoo compare recipes/sweeps/vision_to_touch_seeds.yaml --metric 'mean_*' --metric fid --out docs/results/vision_to_touch_test
# Per property: zoo compare recipes/sweeps/vision_to_touch_seeds.yaml --metric 'r2_*' --out docs/results/vision_to_touch_test_r2
description: "Issue 38: vision to touch's GAN on test and ood_test, three seeds"
recipe: ../vision_to_touch.yaml
points:
  - {label: "GAN from one -45° image"}
seeds: [0, 1, 2]

# Issue 40: the several-touches flow models over three seeds: today's (stored grasps alone) and
# the one trained on candidate touches too. A seed varies the initialisation, training order and
# sampling noise of every stage (the VAE and the warm-init stage are the main job's seeds, reused
# by hash; each flow is fitted once per seed); the data stay fixed. `zoo touches` then reads a
# model's three checkpoints together (docs/results/touches.md). The seed-0 points are
# `zoo fit recipes/cond_fm_touches.yaml` and `zoo fit recipes/cond_fm_touches_candidates.yaml`,
# reused by hash. About 8 minutes a fit on a 2-core CPU.
# Run: zoo sweep recipes/sweeps/touches_seeds.yaml
# Table (each fit's own evaluation, one stored grasp a shape): zoo compare recipes/sweeps/touches_seeds.yaml --metric iou --metric chamfer --out docs/results/touches_one_grasp
# Touches: zoo touches <a model's three best.ckpt> (docs/results/touches.md gives the commands)
description: "Issue 40: the several-touches flow models, three seeds"
recipe: ../cond_fm_touches.yaml
points:
  - {label: "stored grasps"}
  - {label: "stored grasps and candidate touches", recipe: ../cond_fm_touches_candidates.yaml}
seeds: [0, 1, 2]

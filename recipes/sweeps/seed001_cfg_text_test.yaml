# Issue 39: the pre-grasp paper's §4.2.4 on test, once. recipes/sweeps/seed001_cfg_text.yaml
# compared guidance scales 0-5 on val at one seed and chose scale 2 (the main recipe's; the
# attribute peaked at 1); this sweep evaluates scales 0, 1, 2 and 5 on test and ood_test for each
# of the three seeds of recipes/sweeps/voxel_ldm_text_seeds.yaml (checkpoints reused by hash,
# nothing is fitted) and chooses nothing: it shows what guidance adds to the plain conditional
# model (scale 1) and what it costs in diversity (COV-CD), with the seeds' spread. 50 shapes a
# split, as on val; about 10 minutes on a quiet 2-core CPU.
# Run: zoo sweep recipes/sweeps/seed001_cfg_text_test.yaml
# Table: zoo compare recipes/sweeps/seed001_cfg_text_test.yaml --out docs/results/voxel_ldm_cfg_text_test
description: "Voxel LDM: guidance scale against COV-CD, 1-NNA and class accuracy and the attribute on test, text-conditional, 3 seeds"
recipe: ../voxel_ldm_text.yaml
points:
  - {label: "text"}
seeds: [0, 1, 2]
evaluate:
  guidance_scale: [0, 1, 2, 5]
  eval_shapes: 50
  pictures: false

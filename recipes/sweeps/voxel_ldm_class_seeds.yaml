# Issue 38: the class-conditional voxel LDM (the pre-grasp paper's) on test and on the held-out
# family's test half (ood_test, unconditional: the family has no class), over three seeds that
# vary initialisation, training order and sampling noise of every stage (the voxel VAE, the
# classifier that scores the samples, and the LDM); the shapes stay fixed (data.seed). Rows:
# the class-conditional samples, unconditional ones, a random training shape of the class
# (retrieval) and the VAE's reconstruction (the ceiling), each pooled over the seeds. The seed-0
# point is `zoo fit recipes/voxel_ldm_class.yaml`, reused by hash.
# Run: zoo sweep recipes/sweeps/voxel_ldm_class_seeds.yaml
# Table: zoo compare recipes/sweeps/voxel_ldm_class_seeds.yaml --metric mmd_cd --metric cov_cd --metric 1nna_cd --metric accuracy --metric occupancy --out docs/results/voxel_ldm_class_test
description: "Issue 38: the class-conditional voxel LDM on test and ood_test, three seeds"
recipe: ../voxel_ldm_class.yaml
points:
  - {label: "class-conditional flow matching, guidance 2"}
seeds: [0, 1, 2]

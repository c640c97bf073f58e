# Issue 38: the text-conditional voxel LDM (the pre-grasp paper's) on test and on the held-out
# family's test half (ood_test; a prompt describes a held-out shape too), over three seeds that
# vary initialisation, training order and sampling noise of every stage (the voxel VAE, the
# classifier that scores the samples, and the LDM); the shapes and prompts stay fixed
# (data.seed). Rows: the samples from the prompt, unconditional ones, the training shape of the
# nearest prompt (retrieval) and the VAE's reconstruction (the ceiling), pooled over the seeds.
# The seed-0 point is `zoo fit recipes/voxel_ldm_text.yaml`, reused by hash.
# Run: zoo sweep recipes/sweeps/voxel_ldm_text_seeds.yaml
# Table: zoo compare recipes/sweeps/voxel_ldm_text_seeds.yaml --metric mmd_cd --metric cov_cd --metric 1nna_cd --metric attribute --metric occupancy --out docs/results/voxel_ldm_text_test
description: "Issue 38: the text-conditional voxel LDM on test and ood_test, three seeds"
recipe: ../voxel_ldm_text.yaml
points:
  - {label: "text-conditional flow matching, guidance 2"}
seeds: [0, 1, 2]

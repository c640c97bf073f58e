# Issue 38: the image-conditional voxel LDM (the pre-grasp paper's image-to-3D) on test and on
# the held-out family's test half (ood_test; a view shows a held-out shape too), over three
# seeds that vary initialisation, training order and sampling noise of every stage (the voxel
# VAE, the classifier that scores the samples, and the LDM); the shapes and views stay fixed
# (data.seed). Rows: the samples from one depth+normal view, unconditional ones, the training
# shape of the nearest view (retrieval) and the VAE's reconstruction (the ceiling), pooled over
# the seeds. The seed-0 point is `zoo fit recipes/voxel_ldm_image.yaml`, reused by hash.
# Run: zoo sweep recipes/sweeps/voxel_ldm_image_seeds.yaml
# Table: zoo compare recipes/sweeps/voxel_ldm_image_seeds.yaml --metric iou --metric chamfer --metric mmd_cd --metric cov_cd --metric 1nna_cd --out docs/results/voxel_ldm_image_test
description: "Issue 38: the image-conditional voxel LDM on test and ood_test, three seeds"
recipe: ../voxel_ldm_image.yaml
points:
  - {label: "image-conditional flow matching, guidance 2"}
seeds: [0, 1, 2]

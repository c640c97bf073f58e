# Issue 39: the pre-grasp paper's VAE claim (its Sec. 5.1: implementation 2 "performed
# significantly better qualitatively and quantitatively" and was 4x more parameter efficient),
# tested at equal steps over three seeds. Implementation 2 "otherwise matches" implementation 1,
# the bottleneck's attention included, which zoo's light VAE had left out: the second row adds
# it (`task.vae.bottleneck_attention: true`). Rows: light as it was (the voxel recipes' own
# VAE, reused by hash), light with the bottleneck attention, xcube; all at the CPU size of
# recipes/voxel_vae.yaml (336 steps), reported on test and ood_test.
# About 6 minutes a run here (a 2-core CPU): 9 runs.
# Run: zoo sweep recipes/sweeps/seed001_vae_seeds.yaml
# Table: zoo compare recipes/sweeps/seed001_vae_seeds.yaml --metric iou --metric bce --metric parameters --out docs/results/voxel_ldm_vae_test
description: "Issue 39: the voxel VAE's implementations 1 and 2 at equal steps, three seeds"
recipe: ../voxel_vae.yaml
points:
  - {label: "implementation 2: light (no bottleneck attention)", set: {task.vae.variant: light}}
  - {label: "implementation 2: light, bottleneck attention", set: {task.vae.variant: light, task.vae.bottleneck_attention: true}}
  - {label: "implementation 1: xcube", set: {task.vae.variant: xcube}}
seeds: [0, 1, 2]

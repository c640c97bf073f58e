# Voxel LDM, VAE ablation (§5.1): implementation 1 (`xcube`: two convs a level, average pooling,
# attention at the bottleneck, a learned up-sampling mask) against implementation 2 (`light`:
# one conv a level, max pooling, nearest up-sampling, window attention at full resolution), both
# at the CPU size of recipes/voxel_vae.yaml (336 steps). The light row is the voxel recipes' own
# VAE, reused by hash once any of them ran. About 12 minutes on a quiet 2-core CPU.
# Run: zoo sweep recipes/sweeps/seed001_vae.yaml
# Table: zoo compare recipes/sweeps/seed001_vae.yaml --out docs/results/voxel_ldm_vae
description: "Voxel LDM VAE ablation: xcube-like against light (CPU size)"
recipe: ../voxel_vae.yaml
points:
  - {label: "implementation 2: light", set: {task.vae.variant: light}}
  - {label: "implementation 1: xcube", set: {task.vae.variant: xcube}}

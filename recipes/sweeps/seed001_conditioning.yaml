# Voxel LDM: conditioning (class / text / image) x objective (flow matching, DDPM, EDM) of the
# voxel latent diffusion, every point the main recipe of its condition with the objective
# swapped, at a third of the main recipes' budget (840 steps, 15 epochs) and the first 50 shapes
# of val and of the held-out family evaluated, so that the nine points run in about an hour on a
# quiet 2-core CPU. The VAE and classifier stages are shared by every point (reused by hash).
# Run: zoo sweep recipes/sweeps/seed001_conditioning.yaml
# Table: zoo compare recipes/sweeps/seed001_conditioning.yaml --out docs/results/voxel_ldm_conditioning
description: "Voxel LDM: conditioning x objective (CPU size)"
recipe: ../voxel_ldm_class.yaml
set:
  trainer.max_steps: 840
  trainer.check_val_every_n_epoch: 15
  task.eval_shapes: 50
  task.pictures: false
points:
  - {label: "class, flow matching", recipe: ../voxel_ldm_class.yaml}
  - {label: "class, DDPM", recipe: ../voxel_ldm_class.yaml, set: {task.objective: {name: ddpm, prediction: eps, sampler: ddim}}}
  - {label: "class, EDM", recipe: ../voxel_ldm_class.yaml, set: {task.objective: {name: edm}}}
  - {label: "text, flow matching", recipe: ../voxel_ldm_text.yaml}
  - {label: "text, DDPM", recipe: ../voxel_ldm_text.yaml, set: {task.objective: {name: ddpm, prediction: eps, sampler: ddim}}}
  - {label: "text, EDM", recipe: ../voxel_ldm_text.yaml, set: {task.objective: {name: edm}}}
  - {label: "image, flow matching", recipe: ../voxel_ldm_image.yaml}
  - {label: "image, DDPM", recipe: ../voxel_ldm_image.yaml, set: {task.objective: {name: ddpm, prediction: eps, sampler: ddim}}}
  - {label: "image, EDM", recipe: ../voxel_ldm_image.yaml, set: {task.objective: {name: edm}}}

# Issue 19's VAE levers: each row changes one thing of the main job's VAE
# (recipes/vae_occupancy.yaml), all at half its steps (1,200) so that the table runs in about
# 25 minutes on a 2-core CPU. The ceiling of every latent model is the VAE's own reconstruction
# IoU on val; recipes/sweeps/main_job_vae_seeds.yaml has the full-size VAE over three seeds.
# Run: zoo sweep recipes/sweeps/main_job_vae.yaml
# Table: zoo compare recipes/sweeps/main_job_vae.yaml --metric iou --metric bce --metric kl --out docs/results/main_job_vae
description: "Issue 19: VAE levers of the main job (CPU size, 1,200 steps)"
recipe: ../vae_occupancy.yaml
set:
  trainer.max_steps: 1200
  trainer.val_check_interval: 1200
points:
  - {label: "main job's VAE (KL 1e-4, cosine lr, latent into every layer)"}
  - {label: "KL weight 1e-3 (before)", set: {task.kl_weight: 1.0e-3}}
  - {label: "latent into the first decoder layer only (before)", set: {task.vae.latent_every_layer: false}}
  - {label: "sharp edge sampling", set: {data.surface_sampler: sharp_edges}}
# a sweep that chooses a setting: every point is also evaluated on val and ood_val, and its
# table (zoo compare) is of those splits; the chosen setting is then reported on test once
evaluate_splits: [val, ood_val]

# Issue 19, goal 2: the main job's VAE ceiling on three seeds that change only the order of the
# data and the initial weights (the data node's own seed, and so the shapes, stay the same).
# The seed-0 row is the main job's VAE, reused by hash. About 10 minutes a row on a 2-core CPU.
# Run: zoo sweep recipes/sweeps/main_job_vae_seeds.yaml
# Table: zoo compare recipes/sweeps/main_job_vae_seeds.yaml --metric iou --metric bce --out docs/results/main_job_vae_seeds
description: "Issue 19: the main job's VAE ceiling over seeds"
recipe: ../vae_occupancy.yaml
points:
  - {label: "main job's VAE"}
seeds: [0, 1, 2]

# Issue 19, goal 2 against goal 3: the main job's VAE ceiling (val IoU) against its training
# steps; each row's fit seconds are in its run's metrics.json (wall_time_s.fit). The 2,400-step
# row is the main job's VAE and the 1,200-step row main_job_vae.yaml's first, both reused by
# hash; the 600-step row takes about 3 minutes on a 2-core CPU.
# Run: zoo sweep recipes/sweeps/main_job_vae_steps.yaml
# Table: zoo compare recipes/sweeps/main_job_vae_steps.yaml --metric iou --metric bce --out docs/results/main_job_vae_steps
description: "Issue 19: the VAE ceiling against training steps"
recipe: ../vae_occupancy.yaml
points:
  - {label: "600 steps", set: {trainer.max_steps: 600, trainer.val_check_interval: 600}}
  - {label: "1,200 steps", set: {trainer.max_steps: 1200, trainer.val_check_interval: 1200}}
  - {label: "2,400 steps (main job)"}
# a sweep that chooses a setting: every point is also evaluated on val and ood_val, and its
# table (zoo compare) is of those splits; the chosen setting is then reported on test once
evaluate_splits: [val, ood_val]

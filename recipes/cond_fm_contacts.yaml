# The main job: tactile shape estimation from one grasp (shape from grasp). The occupancy VAE stage
# (reused when already fitted), then conditional latent flow matching on the grasp's contacts
# and normals through a PointNet trained with the flow (the best encoder of Table III), with a
# Gaussian source. It is evaluated on test and on the held-out family's test half (ood_test;
# settings are chosen on val and ood_val, docs/EXPERIMENTS.md) beside the paper's own
# encoding (the frozen VAE encoder with warm init, recipes/cond_fm_contacts_warm.yaml), the
# VAE's reconstruction (the ceiling), a random training latent, and the training shape nearest
# to the contacts (retrieval), with paired bootstrap intervals of the model minus each; the
# model's samples refined to agree with the touch (contacts and the fingers' free space) are a
# row of their own. CPU size: the whole job runs on a 2-core machine in about 7 minutes from an
# empty cache (the data 1, the VAE 3.5, the warm-init stage 1, this stage 1.7; README);
# recipes/paper/ has the paper's sizes.
base: [cond_fm_contacts_warm.yaml]
description: latent FM from contacts + normals (PointNet), Gaussian source, CPU size
requires:
  vae: vae_occupancy.yaml
  warm: cond_fm_contacts_warm.yaml
task:
  conditioner: {name: pointnet, points: contacts, normals: true, cond_dim: 128}
  source: gaussian
  # sampling from half the source's spread: samples nearer each grasp's most likely shape
  # (chosen on val over seeds 0-2: IoU 0.545 -> 0.578 for the same weights, and only at 0.5
  # the gain over retrieval excludes 0; docs/results/main_job_temperature.md)
  sample_temperature: 0.5
  # contact-consistent refinement of every sample (its own row in the table, flow_gaussian_refined),
  # chosen on val over seeds 0-2: IoU +0.015, extDF and RayV lower, each paired interval
  # excluding 0; on ood_val every interval holds 0 (docs/results/main_job_temperature.md)
  refine_steps: 20
  compare_with: [warm]
  baselines: true            # the warm-init stage leaves them to this table

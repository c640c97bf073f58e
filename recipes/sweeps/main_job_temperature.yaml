# Issue 38: the choice of the main job's sampling temperature, made on val and ood_val (never on
# test): the main job's three seeds (the runs of main_job_seeds.yaml, reused by hash), each
# checkpoint evaluated at the source's full spread (1.0) and at half of it (0.5, the recipe's
# setting), beside the baselines and the paired differences. Evaluation only: about 1 minute
# an evaluation on a 2-core CPU once main_job_seeds.yaml ran.
# Run: zoo sweep recipes/sweeps/main_job_temperature.yaml
# Table: zoo compare recipes/sweeps/main_job_temperature.yaml --metric iou --metric extdf --metric rayv --out docs/results/main_job_temperature
description: "Issue 38: the main job's sampling temperature, chosen on val"
recipe: ../cond_fm_contacts.yaml
points:
  - {label: "model: contacts+normals (PointNet), Gaussian source"}
seeds: [0, 1, 2]
evaluate:
  sample_temperature: [1.0, 0.5]
  pictures: 0
evaluate_splits: [val, ood_val]

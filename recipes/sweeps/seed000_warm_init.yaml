# Issue 39: the tactile-exploration paper's own method, given a fair chance. Its condition is the
# contacts (+ normals) through the frozen VAE encoder, and its warm init centres the flow's
# source on that encoding. zoo's default (warm_sigma 1, in standardised latent units) makes
# the source as wide as the data, a shifted Gaussian rather than a start near the answer, and
# its fill of 480 random empty points dilutes the 32 measured ones. This sweep chooses both on
# val and ood_val: warm_sigma from 0.05 to 1 with the random fill and with none, each row
# sampled at the main job's temperature (0.5, chosen on val in main_job_temperature.yaml), beside
# the main job (PointNet, Gaussian source; reused by hash after `zoo fit` of it, as is
# today's warm row: the temperature is an evaluation setting, applied to trained checkpoints). The chosen
# row is then judged on test, at 3 seeds, against Table III's rows (docs/results/claims.md).
# About 5 minutes a row here (a 2-core CPU).
# Run: zoo sweep recipes/sweeps/seed000_warm_init.yaml
# Table: zoo compare recipes/sweeps/seed000_warm_init.yaml --metric iou --metric chamfer --metric extdf --out docs/results/seed000_warm_init_val
description: "Issue 39: the seed's warm init and VAE condition, warm_sigma and fill chosen on val"
recipe: ../cond_fm_contacts_warm.yaml
evaluate:                  # a sampling setting: the trained checkpoints are evaluated at it
  sample_temperature: 0.5
points:
  - {label: "main job: contacts+normals (PointNet), Gaussian source", recipe: ../cond_fm_contacts.yaml}
  - {label: "warm init, sigma 1, random fill (today's)", set: {task.warm_sigma: 1.0}}
  - {label: "warm init, sigma 0.5, random fill", set: {task.warm_sigma: 0.5}}
  - {label: "warm init, sigma 0.2, random fill", set: {task.warm_sigma: 0.2}}
  - {label: "warm init, sigma 0.05, random fill", set: {task.warm_sigma: 0.05}}
  - {label: "warm init, sigma 1, no fill", set: {task.warm_sigma: 1.0, task.conditioner.fill: none}}
  - {label: "warm init, sigma 0.5, no fill", set: {task.warm_sigma: 0.5, task.conditioner.fill: none}}
  - {label: "warm init, sigma 0.2, no fill", set: {task.warm_sigma: 0.2, task.conditioner.fill: none}}
  - {label: "warm init, sigma 0.05, no fill", set: {task.warm_sigma: 0.05, task.conditioner.fill: none}}
evaluate_splits: [val, ood_val]

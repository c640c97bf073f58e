# Issue 39: the tactile-exploration paper's own method on test, once, at the settings chosen on
# val by recipes/sweeps/seed000_warm_init.yaml (docs/results/seed000_warm_init_val.md): the
# highest val IoU among the warm rows is warm_sigma 0.05 with no random fill (0.4345; sigma 1
# without the fill is level, 0.4337, and the fill costs about 0.03 at every sigma). Three seeds,
# each on the VAE of its own seed (reused by hash from recipes/sweeps/main_job_seeds.yaml),
# sampled at the main job's temperature; the main job's rows on test are
# docs/results/main_job_test.md, on the same shapes and VAEs. About 3 minutes a seed here.
# Run: zoo sweep recipes/sweeps/seed000_warm_init_test.yaml
# Table: zoo compare recipes/sweeps/seed000_warm_init_test.yaml --metric iou --metric chamfer --metric extdf --metric rayv --out docs/results/seed000_warm_init_test
description: "Issue 39: the seed's warm init and VAE condition on test at the settings chosen on val, three seeds"
recipe: ../cond_fm_contacts_warm.yaml
set:
  task.warm_sigma: 0.05
  task.conditioner.fill: none
evaluate:                  # a sampling setting: the trained checkpoints are evaluated at it
  sample_temperature: 0.5
points:
  - {label: "warm init, sigma 0.05, no fill (chosen on val)"}
seeds: [0, 1, 2]

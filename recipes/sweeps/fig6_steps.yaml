# The tactile-exploration paper, Fig. 6: extDF (and the other shape metrics) against the number of sampling steps,
# warm init against a Gaussian source. The two models are Table III's rows at the same size (so
# after table3_cond.yaml they are reused by hash and only evaluated): each checkpoint is
# evaluated with 1 to 100 Euler steps on the first 50 test and ood_test shapes, a few minutes.
# Run: zoo sweep recipes/sweeps/fig6_steps.yaml
# Plot: zoo compare recipes/sweeps/fig6_steps.yaml --out docs/results/fig6_steps_test
# (docs/results/fig6_steps.md is the figure before test splits, on val)
description: "The tactile-exploration paper's Fig. 6: shape metrics against sampling steps, warm init vs Gaussian"
recipe: ../seed000/table3/cond_contacts_normals_vae.yaml
set:
  trainer.max_steps: 1000
  task.eval_shapes: 50
  task.pictures: 2
points:
  - {label: "warm init", recipe: ../seed000/table3/cond_warm_contacts_normals_vae.yaml}
  - {label: "gaussian source", recipe: ../seed000/table3/cond_contacts_normals_vae.yaml}
evaluate:
  sample_steps: [1, 2, 5, 10, 20, 50, 100]
  baselines: false
  pictures: 0

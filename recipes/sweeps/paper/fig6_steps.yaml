# The tactile-exploration paper, Fig. 6 at the paper's sizes, for a GPU: Table III's two rows of paper/table3_cond.yaml
# (reused by hash), each evaluated with 1 to 100 sampling steps on every test and ood_test shape.
# Run: zoo sweep recipes/sweeps/paper/fig6_steps.yaml
# Plot: zoo compare recipes/sweeps/paper/fig6_steps.yaml --out fig6_steps_paper
name: fig6_steps_paper
description: "The tactile-exploration paper's Fig. 6: shape metrics against sampling steps (the paper's sizes, GPU)"
recipe: ../../seed000/table3/cond_contacts_normals_vae.yaml
set:
  requires.vae.task.vae.hidden: 256
  requires.vae.task.encode_points: null
  requires.vae.task.decode_points: null
  requires.vae.task.cross_view: false
  requires.vae.trainer.max_steps: 50000
  requires.vae.trainer.check_val_every_n_epoch: 20
  requires.vae.trainer.val_check_interval: 1.0
  trainer.max_steps: 100000
  task.sample_steps: 100
  task.eval_shapes: null
points:
  - {label: "warm init", recipe: ../../seed000/table3/cond_warm_contacts_normals_vae.yaml}
  - {label: "gaussian source", recipe: ../../seed000/table3/cond_contacts_normals_vae.yaml}
evaluate:
  sample_steps: [1, 2, 5, 10, 20, 50, 100]
  baselines: false
  pictures: 0

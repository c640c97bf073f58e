# The tactile-exploration paper, Table III at the paper's sizes, for a GPU: the VAE of recipes/paper/vae_occupancy.yaml,
# 100,000 steps a row, 100 sampling steps, every test and ood_test shape evaluated.
# Run: zoo sweep recipes/sweeps/paper/table3_cond.yaml
# Table: zoo compare recipes/sweeps/paper/table3_cond.yaml --out table3_cond_paper
name: table3_cond_paper
description: "The tactile-exploration paper's Table III: conditional flow matching (the paper's sizes, GPU)"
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
  - {label: "FM FiLM, cond: hand config", recipe: ../../seed000/table3/cond_hand_config.yaml}
  - {label: "FM FiLM, cond: fingertips", recipe: ../../seed000/table3/cond_fingertips.yaml}
  - {label: "FM FiLM, cond: fingertips (PointNet)", recipe: ../../seed000/table3/cond_fingertips_pointnet.yaml}
  - {label: "FM FiLM, cond: fingertips (VAE)", recipe: ../../seed000/table3/cond_fingertips_vae.yaml}
  - {label: "FM FiLM, cond: fingertips+normals", recipe: ../../seed000/table3/cond_fingertips_normals.yaml}
  - {label: "FM FiLM, cond: fingertips+normals (PointNet)", recipe: ../../seed000/table3/cond_fingertips_normals_pointnet.yaml}
  - {label: "FM FiLM, cond: contacts (PointNet)", recipe: ../../seed000/table3/cond_contacts_pointnet.yaml}
  - {label: "FM FiLM, cond: contacts+normals (PointNet)", recipe: ../../seed000/table3/cond_contacts_normals_pointnet.yaml}
  - {label: "FM FiLM, cond: contacts (VAE)", recipe: ../../seed000/table3/cond_contacts_vae.yaml}
  - {label: "FM FiLM, cond: contacts+normals (VAE)", recipe: ../../seed000/table3/cond_contacts_normals_vae.yaml}
  - {label: "FM FiLM, warm init, cond: contacts+normals (VAE)", recipe: ../../seed000/table3/cond_warm_contacts_normals_vae.yaml}
  - {label: "regressor (MLP), cond: contacts+normals (VAE)", recipe: ../../seed000/table3/cond_regressor_contacts_normals_vae.yaml}

# The tactile-exploration paper, Table III: conditional latent flow matching, one row per condition encoder (each a
# recipe of recipes/seed000/table3/), plus the deterministic regressor baseline; the nearest
# training shape by contact fit, the VAE reconstruction and a random training latent come with
# every run. All rows share the main job's VAE (reused by hash). 1,000 steps a row, validated
# once at the last step, the first 50 shapes of test and the 50 of ood_test evaluated: about 30
# minutes on a quiet 2-core CPU. The contacts+normals PointNet row (the main job's condition) at
# seeds 0, 1 and 2: its spread is the scale of the table's differences.
# Run: zoo sweep recipes/sweeps/table3_cond.yaml
# Table: zoo compare recipes/sweeps/table3_cond.yaml --out docs/results/table3_cond_test
# (docs/results/table3_cond.md is the table before test splits, on val)
description: "The tactile-exploration paper's Table III: conditional flow matching (CPU size)"
recipe: ../seed000/table3/cond_contacts_normals_vae.yaml
set:
  trainer.max_steps: 1000
  task.eval_shapes: 50
  task.pictures: 2
points:
  - {label: "FM FiLM, cond: hand config", recipe: ../seed000/table3/cond_hand_config.yaml}
  - {label: "FM FiLM, cond: fingertips", recipe: ../seed000/table3/cond_fingertips.yaml}
  - {label: "FM FiLM, cond: fingertips (PointNet)", recipe: ../seed000/table3/cond_fingertips_pointnet.yaml}
  - {label: "FM FiLM, cond: fingertips (VAE)", recipe: ../seed000/table3/cond_fingertips_vae.yaml}
  - {label: "FM FiLM, cond: fingertips+normals", recipe: ../seed000/table3/cond_fingertips_normals.yaml}
  - {label: "FM FiLM, cond: fingertips+normals (PointNet)", recipe: ../seed000/table3/cond_fingertips_normals_pointnet.yaml}
  - {label: "FM FiLM, cond: contacts (PointNet)", recipe: ../seed000/table3/cond_contacts_pointnet.yaml}
  - {label: "FM FiLM, cond: contacts+normals (PointNet)", recipe: ../seed000/table3/cond_contacts_normals_pointnet.yaml, seeds: [0, 1, 2]}
  - {label: "FM FiLM, cond: contacts (VAE)", recipe: ../seed000/table3/cond_contacts_vae.yaml}
  - {label: "FM FiLM, cond: contacts+normals (VAE)", recipe: ../seed000/table3/cond_contacts_normals_vae.yaml}
  - {label: "FM FiLM, warm init, cond: contacts+normals (VAE)", recipe: ../seed000/table3/cond_warm_contacts_normals_vae.yaml}
  - {label: "regressor (MLP), cond: contacts+normals (VAE)", recipe: ../seed000/table3/cond_regressor_contacts_normals_vae.yaml}

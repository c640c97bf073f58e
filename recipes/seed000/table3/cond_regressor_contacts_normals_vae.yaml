# The tactile-exploration paper, Table III, row "baseline: deterministic regressor, cond: contacts+normals (VAE)".
base: [cond_contacts_normals_vae.yaml]
description: "Table III: baseline: deterministic regressor, cond: contacts+normals (VAE)"
task:
  objective: {name: regression}

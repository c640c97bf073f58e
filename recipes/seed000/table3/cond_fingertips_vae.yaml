# The tactile-exploration paper, Table III, row "FM FiLM, cond: fingertips (VAE)".
base: [cond_contacts_normals_vae.yaml]
description: "Table III: FM FiLM, cond: fingertips (VAE)"
task:
  conditioner: {name: vae_fingertips, cond_dim: 128, normals: false}

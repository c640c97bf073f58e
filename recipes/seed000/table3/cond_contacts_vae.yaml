# The tactile-exploration paper, Table III, row "FM FiLM, cond: contacts (VAE)".
base: [cond_contacts_normals_vae.yaml]
description: "Table III: FM FiLM, cond: contacts (VAE)"
task:
  conditioner: {normals: false}

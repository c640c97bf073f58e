# The tactile-exploration paper, Table III, row "FM FiLM, cond: fingertips+normals".
base: [cond_contacts_normals_vae.yaml]
description: "Table III: FM FiLM, cond: fingertips+normals"
task:
  conditioner: {name: linear_fingertips, cond_dim: 128, normals: true}

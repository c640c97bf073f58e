# The tactile-exploration paper, Table III, row "FM FiLM, cond: contacts (PointNet)".
base: [cond_contacts_normals_vae.yaml]
description: "Table III: FM FiLM, cond: contacts (PointNet)"
task:
  conditioner: {name: pointnet, points: contacts, normals: false, cond_dim: 128}

# The tactile-exploration paper, Table III, row "FM FiLM, cond: contacts+normals (PointNet)".
base: [cond_contacts_normals_vae.yaml]
description: "Table III: FM FiLM, cond: contacts+normals (PointNet)"
task:
  conditioner: {name: pointnet, points: contacts, normals: true, cond_dim: 128}

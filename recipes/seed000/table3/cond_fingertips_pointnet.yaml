# The tactile-exploration paper, Table III, row "FM FiLM, cond: fingertips (PointNet)".
base: [cond_contacts_normals_vae.yaml]
description: "Table III: FM FiLM, cond: fingertips (PointNet)"
task:
  conditioner: {name: pointnet, points: fingertips, normals: false, cond_dim: 128}

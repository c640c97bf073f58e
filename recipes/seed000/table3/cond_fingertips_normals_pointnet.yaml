# The tactile-exploration paper, Table III, row "FM FiLM, cond: fingertips+normals (PointNet)".
base: [cond_contacts_normals_vae.yaml]
description: "Table III: FM FiLM, cond: fingertips+normals (PointNet)"
task:
  conditioner: {name: pointnet, points: fingertips, normals: true, cond_dim: 128}

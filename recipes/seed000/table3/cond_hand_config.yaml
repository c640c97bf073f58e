# The tactile-exploration paper, Table III, row "FM FiLM, cond: hand config".
base: [cond_contacts_normals_vae.yaml]
description: "Table III: FM FiLM, cond: hand config"
task:
  conditioner: {name: hand_config, cond_dim: 128, hidden: 128, layers: 2}

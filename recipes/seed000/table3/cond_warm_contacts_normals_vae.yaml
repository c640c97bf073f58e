# The tactile-exploration paper, Table III, row "FM FiLM, warm init, cond: contacts+normals (VAE)".
base: [cond_contacts_normals_vae.yaml]
description: "Table III: FM FiLM, warm init, cond: contacts+normals (VAE)"
task:
  source: warm
  # the main job's warm-init stage itself (the same run, by hash): the table's other rows
  # report the baselines
  baselines: false

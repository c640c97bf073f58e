# The tactile-exploration paper, Table III, row "FM FiLM, cond: contacts+normals (VAE)": the main job's model on its
# own (recipes/cond_fm_contacts.yaml evaluates it beside the warm-init row). Every row of the
# table is this recipe with another condition encoder; all share the main job's VAE (by hash)
# and report the generative and the shape metrics beside the nearest training shape by contact
# fit, the VAE's reconstruction and a random training latent. CPU size.
base: [../../cond_fm_contacts_warm.yaml]
description: "Table III: FM FiLM, cond: contacts+normals (VAE)"
task:
  source: gaussian
  baselines: true   # every row reports them (its base, the warm-init stage, does not)

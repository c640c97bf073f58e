# The main job at the seed's sizes (VAE 4 x 256 on all 1,024 points, FM ResMLP 512, 100
# sampling steps), for a GPU.
base: [cond_fm_contacts_warm.yaml]
description: latent FM from contacts + normals (VAE encoder), Gaussian source, the seed's sizes
requires:
  vae: vae_occupancy.yaml
  warm: cond_fm_contacts_warm.yaml
task:
  source: gaussian
  compare_with: [warm]

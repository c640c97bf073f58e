# The main job: tactile shape estimation from one grasp (seed 000). The occupancy VAE stage
# (reused when already fitted), then conditional latent flow matching on contacts + normals
# through the frozen VAE encoder with a Gaussian source, evaluated on val and on the held-out
# family beside the warm-init variant, the VAE's own reconstruction (the ceiling), a random
# training latent, and the nearest training shape by contact fit. CPU size: the whole job runs
# on a 2-core machine in about a quarter of an hour; recipes/paper/ has the seed's sizes.
base: [cond_fm_contacts_warm.yaml]
description: latent FM from contacts + normals (VAE encoder), Gaussian source, CPU size
requires:
  vae: vae_occupancy.yaml
  warm: cond_fm_contacts_warm.yaml
task:
  source: gaussian
  compare_with: [warm]

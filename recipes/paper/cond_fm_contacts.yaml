# The main job at the paper's sizes (VAE 4 x 256 on all 1,024 points, FM ResMLP 512, 100
# sampling steps), for a GPU: contacts + normals through a PointNet, Gaussian source, beside
# the paper's warm-init VAE encoding.
base: [cond_fm_contacts_warm.yaml]
description: latent FM from contacts + normals (PointNet), Gaussian source, the paper's sizes
requires:
  vae: vae_occupancy.yaml
  warm: cond_fm_contacts_warm.yaml
task:
  conditioner: {name: pointnet, points: contacts, normals: true, cond_dim: 128}
  source: gaussian
  compare_with: [warm]
  baselines: true            # the warm-init stage leaves them to this table

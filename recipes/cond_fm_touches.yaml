# Shape estimation from several touches: the main job's flow model (PointNet, Gaussian source,
# temperature 0.5) reading the union of up to 5 grasps' contacts and normals and the free space
# their closing fingers swept without touching. Each training item unites k of its shape's
# grasps, k drawn from 1 to min(5, its grasps). `zoo touches` on its checkpoint chooses the
# touches of val and held-out shapes, actively or at random (docs/results/touches.md).
base: [cond_fm_contacts_warm.yaml]
description: latent FM from up to 5 touches (contacts, normals, free space; PointNet), CPU size
task:
  conditioner:
    name: pointnet
    points: contacts
    normals: true
    free_space: true
    cond_dim: 128
    # a union of 4 touches is up to 320 points an item: a per-point MLP of 64 x 2 keeps a
    # step as cheap as the main job's (128 x 3 costs 5x the time on a CPU)
    hidden: 64
    layers: 2
  source: gaussian
  sample_temperature: 0.5
  touches: 5
  baselines: true            # its own table (its base, the warm-init stage, leaves them out)

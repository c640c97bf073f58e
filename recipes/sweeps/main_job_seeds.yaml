# Issue 38: the main job's table on test and the held-out family's test half (ood_test), over
# three seeds. A seed varies initialisation, training order and sampling noise of every stage
# (the VAE, the warm-init stage and the model, each fitted once per seed); the data stay fixed
# (data.seed). The rows: the model, its refined samples, the seed's encoding (warm init), and
# the baselines (the VAE's reconstruction: the ceiling; a random training latent; retrieval of
# the training shape nearest to the contacts), each pooled over the seeds, with the paired
# differences of the model against each pooled the same way. Coverage and density are left
# out of the table: on this many shapes they saturate (docs/results/main_job.md says why).
# The seed-0 point is `zoo fit recipes/cond_fm_contacts.yaml`, reused by hash. About 13
# minutes a seed on a 2-core CPU.
# Run: zoo sweep recipes/sweeps/main_job_seeds.yaml
# Table: zoo compare recipes/sweeps/main_job_seeds.yaml --metric iou --metric chamfer --metric extdf --metric rayv --out docs/results/main_job_test
description: "Issue 38: the main job on test and ood_test, three seeds"
recipe: ../cond_fm_contacts.yaml
points:
  - {label: "model: contacts+normals (PointNet), Gaussian source"}
seeds: [0, 1, 2]

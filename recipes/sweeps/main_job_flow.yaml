# Issue 19's condition and flow levers at the main job's size, all on the main job's VAE
# (reused by hash): the main job's model and its compared row (both reused after `zoo fit` of
# the main job), then one change a row. Every row is evaluated on all 200 val and 100 held-out
# shapes beside the baselines (VAE reconstruction, random latent, retrieval). About 5 minutes a
# new row on a 2-core CPU.
# Run: zoo sweep recipes/sweeps/main_job_flow.yaml
# Table: zoo compare recipes/sweeps/main_job_flow.yaml --metric iou --metric extdf --metric chamfer --metric rayv --out docs/results/main_job_flow
description: "Issue 19: condition and flow levers of the main job (CPU size)"
recipe: ../cond_fm_contacts.yaml
points:
  - {label: "main job: contacts+normals (PointNet), Gaussian source"}
  - {label: "seed's: contacts+normals (VAE, random fill), warm init", recipe: ../cond_fm_contacts_warm.yaml}
  - label: "contacts+normals (VAE, random fill), Gaussian source"
    recipe: ../cond_fm_contacts_warm.yaml
    set: {task.source: gaussian}
  - label: "contacts+normals (VAE, no fill), Gaussian source"
    recipe: ../cond_fm_contacts_warm.yaml
    set: {task.source: gaussian, task.conditioner.fill: none}
  - label: "PointNet, logit-normal times"
    set: {task.compare_with: [], task.objective.time_sampling: logit_normal}
# a sweep that chooses a setting: every point is also evaluated on val and ood_val, and its
# table (zoo compare) is of those splits; the chosen setting is then reported on test once
evaluate_splits: [val, ood_val]

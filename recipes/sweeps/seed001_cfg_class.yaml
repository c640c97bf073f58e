# The pre-grasp paper's §4.2.4: classifier-free guidance scale 0-5 against fidelity (1-NNA, classifier
# accuracy) and diversity (COV-CD) of the class-conditional voxel LDM (seed001_cfg_text.yaml: the
# text-conditional one). The model is the main recipe's, reused by hash once fitted, so this only
# evaluates: the checkpoint at six scales on the first 50 shapes of val and of the held-out
# family, about 5 minutes on a quiet 2-core CPU after the recipe ran (fitting it first: 13 more).
# Run: zoo sweep recipes/sweeps/seed001_cfg_class.yaml
# Plot: zoo compare recipes/sweeps/seed001_cfg_class.yaml --out docs/results/voxel_ldm_cfg_class
description: "Voxel LDM: guidance scale against COV-CD, 1-NNA and class accuracy, class-conditional"
recipe: ../voxel_ldm_class.yaml
points:
  - {label: "class", recipe: ../voxel_ldm_class.yaml}
evaluate:
  guidance_scale: [0, 1, 2, 3, 4, 5]
  eval_shapes: 50
  pictures: false
# a sweep that chooses a setting: every point is also evaluated on val and ood_val, and its
# table (zoo compare) is of those splits; the chosen setting is then reported on test once
evaluate_splits: [val, ood_val]

# Issue 40: the several-touches flow model (recipes/cond_fm_touches.yaml) trained on the touches
# it is evaluated on. Besides its 4 stored grasps (quality grasps, planned from the shape), each
# training shape gets 8 touches from `zoo touches`' fixed candidate poses, executed once and
# cached; a training touch set draws from all 12, any of them first. `zoo touches` on its
# checkpoint (docs/results/touches.md).
base: [cond_fm_touches.yaml]
description: latent FM from up to 5 touches, trained on stored grasps and candidate touches
task:
  candidate_touches: 8

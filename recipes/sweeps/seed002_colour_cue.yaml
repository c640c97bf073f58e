# Issue 39, a diagnostic for claims 002-01 to 002-10: what zoo's single-image CNN reads off a
# surface image. On surfaces whose colour is independent of the type
# (docs/results/vision_to_touch_colour_test.md) neither the CNN nor the GAN beats the training
# mean, not even on the texture properties the relief shows (mTX, mRG, mCO, uRO, uCO), and the
# CNN's val R² falls from its first validation on: it memorises the training materials'
# colours. Rows: the CNN on the three colour settings, `by_type` (the default, reused by hash),
# `independent` and `grey` (one neutral colour on every material: nothing in colour to read or
# to memorise). If the CNN learns the texture properties on grey surfaces, colour is a shortcut
# that keeps it from reading the relief; if not, the relief at 64×64 is too faint a cue for it
# at this budget. One seed; the fit's own test and ood_test (a diagnostic chooses nothing).
# About 10 minutes a row here.
# Run: zoo sweep recipes/sweeps/seed002_colour_cue.yaml
# Table: zoo compare recipes/sweeps/seed002_colour_cue.yaml --metric 'mean_*' --metric 'r2_m*' --metric 'r2_u*' --out docs/results/vision_to_touch_colour_cue
description: "Issue 39: the single-image CNN on the three colour settings of the surfaces (diagnostic)"
recipe: ../tactile_regression.yaml
points:
  - {label: "CNN, colour by type"}
  - {label: "CNN, colour independent of type", set: {requires.features.data.colour: independent}}
  - {label: "CNN, one grey for every material", set: {requires.features.data.colour: grey}}

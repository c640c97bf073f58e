# Issue 39, the second half of the diagnostic recipes/sweeps/seed002_colour_cue.yaml: on grey
# surfaces (one neutral colour on every material) the CNN reads the relief (test R² of mTX
# 0.7505 and uCO 0.7527, docs/results/vision_to_touch_colour_cue.md), which it does not on
# surfaces of random colours. This is the Vision2Touch paper's Table 1 on those grey surfaces:
# the GAN, the CNN and the training mean, where the relief is the only cue and nothing in colour
# can be memorised. One seed (a diagnostic; the fit's own test and ood_test). About 25 minutes here.
# Run: zoo sweep recipes/sweeps/seed002_grey.yaml
# Table: zoo compare recipes/sweeps/seed002_grey.yaml --metric 'mean_*' --metric 'r2_m*' --metric 'r2_u*' --out docs/results/vision_to_touch_grey
description: "Issue 39: vision to touch on grey surfaces, the relief the only cue (diagnostic, one seed)"
recipe: ../vision_to_touch.yaml
set:
  requires.features.data.colour: grey
points:
  - {label: "GAN from one -45° image, one grey for every material"}

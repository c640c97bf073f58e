# The tactile-exploration paper, Table I, row "crossview": 512 points encoded and a different 512 decoded each step.
base: [vae_default.yaml]
description: "Table I: crossview"
task:
  encode_points: 512
  decode_points: 512
  cross_view: true

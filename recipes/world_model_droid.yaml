# The visual-prediction paper's difference-prediction world model (world_model_diff.yaml) on a LeRobot dataset on
# your disk: DROID-100, the paper's data, or any other (datamodule/lerobot reads the v2.x and v3.0
# layouts; nothing is downloaded). Point data.root at the folder holding meta/, data/ and
# videos/:
#   zoo fit recipes/world_model_droid.yaml data.root=/path/to/droid_100
# The keys below are the wrist camera and the action of LeRobot's DROID port; a dataset without
# them stops with one line listing the keys it has (set data.camera, data.action, and
# task.action_dim to the action's width, which the error gives too).
base: [world_model_diff.yaml]
description: world model (difference target) on a local LeRobot dataset such as DROID-100
data:
  name: lerobot
  root: data/droid_100
  camera: observation.images.wrist_left
  action: action
  frame_size: 64
  context_frames: 5
  val_fraction: 0.1
  heldout_episodes: []
  batch_size: 32
task:
  action_dim: 7

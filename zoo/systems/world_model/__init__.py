"""World model: robot camera frames predicted from past frames and the robot's actions.

After *Action-Conditioned Visual Prediction for Robotic Manipulation*: a 2D UNet with FiLM on
the actions and the time, over K stacked past frames, trained by flow matching on the next frame
or its difference (``task/world_model``, a thin specialisation of
:class:`~zoo.tasks.latent_generative.LatentGenerativeTask`), cascaded so that each stage trains
on the rollouts of the one before, rolled out autoregressively with guidance on the actions;
``task/frame_denoiser`` pretrains an encoder on the frames. Main recipe:
``recipes/world_model_diff.yaml``; the paper's best, the cascade:
``recipes/world_model_cascade.yaml``.

What the folder holds: the tasks ``task``, ``frame_denoiser`` and ``evaluation`` (the rollout
table); ``tabletop`` and ``tabletop_render`` (the procedural table scene and its cameras);
``video_episodes`` (what the video datamodules share), ``robot_video``
(``datamodule/robot_video``) and ``lerobot`` (``datamodule/lerobot``, local LeRobot datasets
such as DROID); ``video`` (frame strips and rollout GIFs); ``sample`` (``zoo sample`` of a world
model checkpoint: a rollout).
"""

from zoo.moved import lazy_exports

__all__ = ["FrameDenoiserTask", "RolloutMetrics", "WorldModelTask"]
__getattr__ = lazy_exports(
    __name__,
    {
        "RolloutMetrics": "zoo.systems.world_model.evaluation",
        "FrameDenoiserTask": "zoo.systems.world_model.frame_denoiser",
        "WorldModelTask": "zoo.systems.world_model.task",
    },
)

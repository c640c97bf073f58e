"""Pre-grasps: parallel-jaw grasps on a partial view, fine-tuned on generated shapes.

After *Fine-tuning Pre-Grasps through 3D Object Generation* (Almutwakel Hassan, Chaitanya
Chawla, Eyob Dagnachew), its grasping half: a PointNet++-style evaluator scores antipodal
candidates on one depth view of a shape (``task/grasp_net``), trained on real shapes and
fine-tuned on shapes that the voxel LDM (:mod:`zoo.systems.voxel_ldm`, the one system this one
may import) generates. Main recipe: ``recipes/grasp_finetune_generated.yaml`` (the experiment),
``recipes/grasp_net.yaml`` (the model alone).

What the folder holds: the tasks ``grasp_net`` and ``generated_shapes`` (the derived dataset of
the LDM's shapes); ``datamodule`` (``datamodule/grasp_views``) and ``acronym``
(``datamodule/acronym``, ACRONYM's h5 files); the gripper and its judge (``gripper``,
``antipodal``, ``grasp_quality``, ``depth_view``); ``grasps_on_meshes`` (pictures);
``sample`` (``zoo sample`` of a grasp_net checkpoint: the top-k grasps on a mesh).
"""

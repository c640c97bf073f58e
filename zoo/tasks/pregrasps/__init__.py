"""Seed 001's pre-grasps: a grasp evaluator of parallel-jaw candidates (``task/grasp_net``) and
the shapes a voxel LDM generates for it to fine-tune on. It sits on top of two systems: the
grasp views' data and seed 001's voxel LDM (:mod:`zoo.tasks.voxels`)."""

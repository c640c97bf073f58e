"""Seed 000's flow stage: shapes estimated from grasps (``task/latent_flow``), a thin
specialisation of the generic core (:mod:`zoo.tasks.latent_generative`), with its retrieval
baseline, its evaluation rows and its pictures."""

from zoo.tasks.grasps.latent_flow import LatentFlowTask
from zoo.tasks.grasps.retrieval import ContactRetrieval
from zoo.tasks.grasps.shape_metrics import HIGHER_IS_BETTER, ShapeRowMetrics

__all__ = ["HIGHER_IS_BETTER", "ContactRetrieval", "LatentFlowTask", "ShapeRowMetrics"]

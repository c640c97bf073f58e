"""Shape and generative metrics as ``torchmetrics.Metric`` subclasses.

Importable without the rest of zoo: ``from zoo.metrics import OccupancyIoU`` needs only torch,
torchmetrics, scipy and this package. Each metric is also registered as ``metric/<name>``.
"""

from zoo.metrics.bootstrap import paired_bootstrap
from zoo.metrics.chamfer import ChamferDistance
from zoo.metrics.exterior_distance import ExteriorDistanceFieldError
from zoo.metrics.mmd import MMD2
from zoo.metrics.occupancy_entropy import OccupancyEntropy
from zoo.metrics.occupancy_iou import OccupancyIoU
from zoo.metrics.point_cloud_sets import (
    CoverageChamfer,
    MMDChamfer,
    OneNearestNeighborAccuracy,
    PointFlowMetrics,
)
from zoo.metrics.posterior_spread import PosteriorSigmaSpread
from zoo.metrics.prdc import Coverage, Density
from zoo.metrics.precision_at_k import PrecisionAtK, rank_candidates
from zoo.metrics.ray_visibility import RayVisibilityError

__all__ = [
    "MMD2",
    "MMDChamfer",
    "ChamferDistance",
    "Coverage",
    "CoverageChamfer",
    "Density",
    "ExteriorDistanceFieldError",
    "OccupancyEntropy",
    "OccupancyIoU",
    "OneNearestNeighborAccuracy",
    "PointFlowMetrics",
    "PosteriorSigmaSpread",
    "PrecisionAtK",
    "RayVisibilityError",
    "paired_bootstrap",
    "rank_candidates",
]

"""Shape and generative metrics as ``torchmetrics.Metric`` subclasses.

Importable without the rest of zoo: ``from zoo.metrics import OccupancyIoU`` needs only torch,
torchmetrics and this package. Each metric is also registered as ``metric/<name>``.
"""

from zoo.metrics.occupancy_iou import OccupancyIoU

__all__ = ["OccupancyIoU"]

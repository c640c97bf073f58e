"""zoo.metrics against independent computations."""

from __future__ import annotations

import numpy as np
import torch

from zoo.metrics import OccupancyIoU


def test_occupancy_iou_matches_numpy_per_shape_mean():
    rng = np.random.default_rng(0)
    preds = rng.random((3, 6, 6, 6))
    target = rng.random((3, 6, 6, 6)) > 0.6
    target[2] = False
    preds[2] = 0.1  # both empty: counts as 1
    expected = []
    for p, t in zip(preds >= 0.5, target, strict=True):
        union = (p | t).sum()
        expected.append(1.0 if union == 0 else (p & t).sum() / union)
    metric = OccupancyIoU()
    metric.update(torch.from_numpy(preds[:2]), torch.from_numpy(target[:2]))
    metric.update(torch.from_numpy(preds[2:]), torch.from_numpy(target[2:]))
    assert abs(metric.compute().item() - np.mean(expected)) < 1e-6


def test_occupancy_iou_rejects_mismatched_shapes():
    metric = OccupancyIoU()
    try:
        metric.update(torch.zeros(1, 4, 4, 4), torch.zeros(1, 5, 5, 5).bool())
    except ValueError as exc:
        assert "same shape" in str(exc)
    else:
        raise AssertionError("mismatched shapes were accepted")


def test_metrics_import_without_the_rest_of_zoo():
    import subprocess
    import sys

    code = (
        "import sys; from zoo.metrics import OccupancyIoU; "
        "bad = [m for m in sys.modules if m.split('.')[0] in ('lightning', 'pytorch_lightning', 'open3d') "
        "or m.startswith(('zoo.tasks', 'zoo.models', 'zoo.geometry', 'zoo.data', 'zoo.systems'))]; "
        "print(bad); assert not bad"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0, out.stdout + out.stderr

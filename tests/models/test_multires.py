"""The multiresolution decode against the dense one: same grid, far fewer decoder points."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
import torch

from zoo.models.encodings import SinusoidalEncoding
from zoo.models.multires import (
    MultiresStats,
    base_resolution_for,
    decode_grid_multires,
    surface_band,
)
from zoo.models.vae import OccupancyVAE, decode_grid


class AnalyticVAE(OccupancyVAE):
    """A decoder with a known smooth field: the point features are the coordinates, and the
    logit is ``sharpness * (z0 - d)`` with ``d`` a sphere's distance (``z1 = 1``) or a box's
    (``z1 = 0``) from the centre ``(0.1, -0.05, 0.02)``, so ``z0`` is the radius. Everything
    is elementwise, so the dense and gathered calls give bit-identical logits."""

    sharpness = 30.0

    def __init__(self) -> None:
        super().__init__(latent_dim=2, hidden=3, layers=1)
        self.points_decoded = 0

    def point_features(self, points: torch.Tensor) -> torch.Tensor:
        self.points_decoded += points[..., 0].numel()
        return points

    def _logits(self, features: torch.Tensor, radius: torch.Tensor, sphere: torch.Tensor):
        x, y, z = (features[..., 0] - 0.1), (features[..., 1] + 0.05), (features[..., 2] - 0.02)
        ball = (x * x + y * y + z * z).sqrt()
        box = torch.maximum(torch.maximum(x.abs(), y.abs()), z.abs())
        distance = sphere * ball + (1 - sphere) * box
        return self.sharpness * (radius - distance)

    def decode_features(self, features: torch.Tensor, z: torch.Tensor) -> torch.Tensor:
        return self._logits(features, z[:, None, 0], z[:, None, 1])

    def decode_gathered(self, features, z, index):
        return self._logits(features, z[index, 0], z[index, 1])


def iou(a: torch.Tensor, b: torch.Tensor) -> float:
    return float((a & b).sum() / (a | b).sum())


SHAPES = torch.tensor([[0.3, 1.0], [0.22, 0.0], [0.12, 1.0]])  # sphere, box, small sphere


def test_analytic_field_matches_the_dense_grid_and_is_exact_where_decoded():
    vae = AnalyticVAE()
    dense = decode_grid(vae, SHAPES, 64)
    stats = MultiresStats()
    multi = decode_grid_multires(vae, SHAPES, 64, base_resolution=16, stats=stats)
    assert multi.shape == dense.shape == (3, 64, 64, 64)
    for b in range(3):
        assert iou(multi[b] >= 0.5, dense[b] >= 0.5) >= 0.99
    decoded = stats.decoded
    assert decoded.shape == (3, 64, 64, 64) and decoded.any()
    # the logits are bit-identical; torch's sigmoid may round differently by one ulp between
    # its vectorised body and scalar tail, which fall on different voxels in the two layouts
    torch.testing.assert_close(multi[decoded], dense[decoded], atol=1.2e-7, rtol=0)
    # closed band: every sign change between 6-neighbours lies between decoded voxels
    band = surface_band(multi >= 0.5)
    assert band.any() and decoded[band].all()
    assert torch.equal(band, surface_band(dense >= 0.5))
    assert stats.resolutions == [16, 32, 64] and stats.passes[0] == 1


@pytest.mark.parametrize("upsample", ["trilinear", "nearest"])
@pytest.mark.parametrize("dilation", [0, 1])
def test_variants_agree_with_dense(upsample, dilation):
    vae = AnalyticVAE()
    dense = decode_grid(vae, SHAPES, 32) >= 0.5
    multi = decode_grid_multires(vae, SHAPES, 32, 8, upsample=upsample, dilation=dilation)
    assert torch.equal(multi >= 0.5, dense)


def test_far_fewer_points_than_the_dense_grid():
    vae = AnalyticVAE()
    stats = MultiresStats()
    decode_grid_multires(vae, SHAPES[:1], 64, 16, stats=stats)
    assert vae.points_decoded == stats.total_points
    assert stats.points[0] == 16**3
    assert stats.total_points < 64**3 / 10, stats
    vae.points_decoded = 0
    decode_grid(vae, SHAPES[:1], 64)
    assert vae.points_decoded == 64**3


def test_mean_of_samples_is_refined_near_the_mean_level_set():
    vae = AnalyticVAE()
    samples = torch.tensor([[0.25, 1.0], [0.3, 1.0], [0.2, 0.0]])
    dense = decode_grid(vae, samples, 32).mean(0, keepdim=True)
    stats = MultiresStats()
    multi = decode_grid_multires(vae, samples, 32, 8, reduce="mean", stats=stats)
    assert multi.shape == (1, 32, 32, 32)
    assert iou(multi >= 0.5, dense >= 0.5) >= 0.99
    assert torch.allclose(multi[stats.decoded], dense[stats.decoded], atol=1e-6)


def tiny_vae() -> tuple[OccupancyVAE, torch.Tensor]:
    torch.manual_seed(0)
    vae = OccupancyVAE(latent_dim=4, hidden=16, layers=2, encoding=SinusoidalEncoding(2)).eval()
    # centre the untrained field on the threshold, so that each shape has a surface
    z = torch.randn(3, 4)
    with torch.no_grad():
        vae.decoder[-1].bias -= torch.logit(decode_grid(vae, z, 16)).median()
    return vae, z


def test_real_vae_agrees_with_decode_grid_in_shape_and_indexing():
    vae, z = tiny_vae()
    dense = decode_grid(vae, z, 16)
    stats = MultiresStats()
    multi = decode_grid_multires(vae, z, 16, base_resolution=4, points_per_call=50, stats=stats)
    assert multi.shape == dense.shape and multi.dtype == dense.dtype
    assert 0.01 < (dense >= 0.5).float().mean() < 0.99
    agree = ((multi >= 0.5) == (dense >= 0.5)).float().mean()
    assert agree >= 0.99
    torch.testing.assert_close(multi[stats.decoded], dense[stats.decoded], atol=1e-5, rtol=0)
    # one latent at a time gives the same grid as all together
    torch.testing.assert_close(decode_grid_multires(vae, z[1:2], 16, 4)[0], multi[1])


def test_decode_gathered_is_decode_per_shape():
    vae, z = tiny_vae()
    points = torch.rand(3, 10, 3) - 0.5
    features = vae.point_features(points.reshape(-1, 3))
    index = torch.arange(3).repeat_interleave(10)
    gathered = vae.decode_gathered(features, z, index).reshape(3, 10)
    torch.testing.assert_close(gathered, vae.decode(points, z))


def test_a_single_level_is_the_dense_decode():
    vae, z = tiny_vae()
    torch.testing.assert_close(decode_grid_multires(vae, z, 8, 8), decode_grid(vae, z, 8))


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"resolution": 48, "base_resolution": 16}, "use base_resolution=12"),
        ({"resolution": 60, "base_resolution": 16}, "use base_resolution=15"),
        ({"resolution": 8, "base_resolution": 16}, "base_resolution <= resolution"),
        ({"resolution": 64, "threshold": 1.0}, "threshold must lie in"),
        ({"resolution": 64, "upsample": "cubic"}, "upsample must be"),
        ({"resolution": 64, "dilation": -1}, "dilation must be"),
        ({"resolution": 64, "reduce": "max"}, "reduce must be"),
    ],
)
def test_bad_arguments_say_what_to_change(kwargs, message):
    with pytest.raises(ValueError, match=message):
        decode_grid_multires(AnalyticVAE(), SHAPES, **kwargs)


def test_base_resolution_for():
    assert base_resolution_for(64) == 16
    assert base_resolution_for(48) == 12
    assert base_resolution_for(16) == 16
    assert base_resolution_for(33) == 33
    assert base_resolution_for(8) == 8


def test_zoo_sample_estimate_is_multires_by_default_and_dense_on_request():
    from zoo.systems.shape_from_grasp.sample import estimate_shape

    vae = AnalyticVAE()
    samples = torch.tensor([[0.25, 1.0], [0.3, 1.0]])
    task = SimpleNamespace(vae=vae, generate=lambda batch, steps: samples)
    grasp = {"contacts": np.zeros((2, 3), np.float32), "normals": np.zeros((2, 3), np.float32)}
    multi = estimate_shape(task, grasp, samples=2, resolution=64)
    points = vae.points_decoded
    dense = estimate_shape(task, grasp, samples=2, resolution=64, dense=True)
    assert vae.points_decoded - points == 2 * 64**3 and points < 2 * 64**3 / 10
    assert multi.probability.shape == dense.probability.shape == (64, 64, 64)
    a, b = multi.probability >= 0.5, dense.probability >= 0.5
    assert (a & b).sum() / (a | b).sum() >= 0.99


def test_zoo_sample_of_a_flow_checkpoint_takes_a_dense_flag():
    import argparse

    from zoo.systems.shape_from_grasp.sample import ShapeSampler

    parser = argparse.ArgumentParser()
    ShapeSampler().add_arguments(parser)
    assert not parser.parse_args(["--val-index", "0"]).dense
    assert parser.parse_args(["--val-index", "0", "--dense"]).dense

"""The pre-grasp paper's depth+normal views: against a ray-box intersection computed by hand, PNG
files
written and read back, and the errors of a wrong image."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
from PIL import Image

from zoo.errors import UsageError
from zoo.geometry.occupancy import OccupancyOracle
from zoo.systems.voxel_ldm.views import (
    FAR,
    N_VIEWS,
    NEAR,
    camera_frames,
    decode_views,
    encode_views,
    normals_from_depth,
    read_view_png,
    render_views,
    write_view_png,
)


def ray_box(origin: np.ndarray, direction: np.ndarray, half: float) -> tuple[float, np.ndarray]:
    """Entry distance and outward normal of a ray into the box [-half, half]^3 (slab method)."""
    t_near = (-np.sign(direction) * half - origin) / direction
    axis = int(np.argmax(t_near))
    normal = np.zeros(3)
    normal[axis] = -np.sign(direction[axis])
    return float(t_near[axis]), normal


@pytest.fixture(scope="module")
def box_views() -> np.ndarray:
    return render_views(OccupancyOracle(trimesh.creation.box(extents=(0.5, 0.5, 0.5))))


def test_the_centre_pixel_of_each_view_hits_the_box_where_the_slabs_say(box_views):
    assert box_views.shape == (N_VIEWS, 4, 64, 64)
    for view, (right, up, forward) in enumerate(camera_frames()):
        # the pixel just right of and below the image centre: its ray passes (u, v) = half a pixel
        pixel = 2 * 0.8 / 64
        origin = -forward * 1.0 + 0.5 * pixel * right - 0.5 * pixel * up
        t, normal = ray_box(origin, forward, 0.25)
        depth = (FAR - t) / (FAR - NEAR)
        assert box_views[view, 0, 32, 32] == pytest.approx(depth, abs=1e-5)
        assert np.allclose(box_views[view, 1:, 32, 32], normal, atol=1e-6)
    assert (box_views[:, 0, 0, 0] == 0).all() and (box_views[:, 1:, 0, 0] == 0).all()


def test_cameras_are_orthonormal_and_look_down_at_the_centre():
    for right, up, forward in camera_frames():
        assert np.allclose(
            np.stack([right, up, forward]) @ np.stack([right, up, forward]).T, np.eye(3)
        )
        assert forward[2] < 0 and up[2] > 0 and abs(right[2]) < 1e-12


def test_normals_estimated_from_depth_match_the_rendered_ones():
    sphere = trimesh.creation.icosphere(subdivisions=4, radius=0.35)
    views = render_views(OccupancyOracle(sphere))
    for view in range(N_VIEWS):
        estimated = normals_from_depth(views[view, 0], view)
        inner = views[view, 0] > 0.05  # away from the silhouette, where differences straddle it
        inner &= (
            np.roll(inner, 2, 0)
            & np.roll(inner, -2, 0)
            & np.roll(inner, 2, 1)
            & np.roll(inner, -2, 1)
        )
        cosine = (estimated * views[view, 1:]).sum(0)[inner]
        assert np.median(cosine) > 0.99 and cosine.min() > 0.8


def test_views_round_trip_through_uint8_and_png(tmp_path, box_views):
    decoded = decode_views(encode_views(box_views))
    assert np.abs(decoded - box_views).max() <= 1 / 127.5 + 1e-6
    path = write_view_png(box_views[1], tmp_path / "view.png")
    assert Image.open(path).mode == "RGBA"
    assert np.array_equal(read_view_png(path, view=1), decoded[1])


def test_a_depth_png_gets_normals_and_a_wrong_image_is_one_line(tmp_path, box_views):
    depth = Image.fromarray(np.round(box_views[2, 0] * 255).astype(np.uint8), mode="L")
    depth.save(tmp_path / "depth.png")
    view = read_view_png(tmp_path / "depth.png", view=2)
    surface = box_views[2, 0] > 0
    assert np.allclose(view[0], np.round(box_views[2, 0] * 255) / 255)
    assert (view[1:, ~surface] == 0).all() and np.linalg.norm(
        view[1:, surface], axis=0
    ).min() > 0.99
    Image.new("RGBA", (32, 32)).save(tmp_path / "small.png")
    with pytest.raises(UsageError, match="32x32 pixels, the model takes 64x64"):
        read_view_png(tmp_path / "small.png")
    Image.new("RGB", (64, 64)).save(tmp_path / "rgb.png")
    with pytest.raises(UsageError, match="mode RGB"):
        read_view_png(tmp_path / "rgb.png")
    (tmp_path / "broken.png").write_bytes(b"not a png")
    with pytest.raises(UsageError, match="not a readable image"):
        read_view_png(tmp_path / "broken.png")

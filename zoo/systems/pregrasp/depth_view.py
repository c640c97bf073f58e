"""What a robot sees of an object: one depth view from a camera on the upper hemisphere.

The camera looks at the cube's centre from ``distance`` cube units, its elevation drawn
uniformly in ``[min_elevation, max_elevation]`` degrees above the horizon and its azimuth
uniformly; open3d casts one ray a pixel (a pinhole of ``fov`` degrees, ``resolution`` pixels a
side) into the mesh. The hits are the partial point cloud; its normals are estimated from the
points alone (open3d's PCA over the ``normal_neighbours`` nearest points, turned towards the
camera), as a robot's would be from its depth image. The depth is noise-free.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from zoo.geometry.occupancy import OccupancyOracle


@dataclass(frozen=True)
class PartialView:
    """A partial point cloud seen from ``camera``.

    Attributes:
        points: ``(N, 3)`` float32, in the object cube.
        normals: ``(N, 3)`` float32 unit normals estimated from the points, towards the camera.
        camera: ``(3,)`` the camera's position.
    """

    points: np.ndarray
    normals: np.ndarray
    camera: np.ndarray


def random_camera(
    rng: np.random.Generator,
    distance: float = 1.5,
    min_elevation: float = 15.0,
    max_elevation: float = 75.0,
) -> np.ndarray:
    """A camera position ``(3,)`` on the upper hemisphere of radius ``distance``."""
    if not 0 <= min_elevation <= max_elevation <= 90:
        raise ValueError(
            f"need 0 <= min_elevation <= max_elevation <= 90, got {min_elevation}, {max_elevation}"
        )
    elevation = np.radians(rng.uniform(min_elevation, max_elevation))
    azimuth = rng.uniform(0.0, 2 * np.pi)
    return distance * np.array(
        [
            np.cos(elevation) * np.cos(azimuth),
            np.cos(elevation) * np.sin(azimuth),
            np.sin(elevation),
        ]
    )


def depth_view(
    oracle: OccupancyOracle,
    camera: np.ndarray,
    rng: np.random.Generator,
    n_points: int = 1024,
    resolution: int = 96,
    fov: float = 45.0,
    normal_neighbours: int = 16,
) -> PartialView:
    """The partial cloud of the mesh behind ``oracle`` seen from ``camera``, ``n_points`` of its
    hits drawn at random (all, repeated to ``n_points``, when there are fewer).

    Raises:
        ValueError: when the view sees nothing of the object.
    """
    import open3d as o3d

    rays = (
        o3d.t.geometry.RaycastingScene.create_rays_pinhole(
            fov_deg=fov,
            center=[0.0, 0.0, 0.0],
            eye=np.asarray(camera, dtype=np.float64).tolist(),
            up=[0.0, 0.0, 1.0],
            width_px=resolution,
            height_px=resolution,
        )
        .numpy()
        .reshape(-1, 6)
    )
    directions = rays[:, 3:] / np.linalg.norm(rays[:, 3:], axis=1, keepdims=True)
    t_hit, _ = oracle.cast_rays(rays[:, :3], directions)
    hit = np.isfinite(t_hit)
    if hit.sum() < 3:
        raise ValueError(f"the camera at {np.round(camera, 3).tolist()} sees nothing of the object")
    points = rays[hit, :3] + t_hit[hit, None] * directions[hit]
    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points))
    cloud.estimate_normals(o3d.geometry.KDTreeSearchParamKNN(normal_neighbours))
    cloud.orient_normals_towards_camera_location(np.asarray(camera, dtype=np.float64))
    normals = np.asarray(cloud.normals)
    pick = rng.choice(len(points), n_points, replace=len(points) < n_points)
    return PartialView(
        points[pick].astype(np.float32),
        normals[pick].astype(np.float32),
        np.asarray(camera, dtype=np.float32),
    )

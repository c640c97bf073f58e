"""Depth and normal views of a shape from fixed cameras: the pre-grasp paper's image condition.

Four orthographic cameras sit on a ring 30° above the object, at azimuths 45°, 135°, 225° and
315° about z, each looking at the cube's centre with z up in its image. The cameras are fixed
in the world frame, so a view shows the shape's yaw. A view is 4 channels of ``R x R`` pixels
(default 64), indexed ``[channel, row, column]`` with row 0 at the top of the image:

=======  =========================================================================
channel  meaning
=======  =========================================================================
0        depth: 1 at the nearest possible point of the cube, 0 at the farthest and
         on the background (``(FAR - t) / (FAR - NEAR)`` of the ray's distance ``t``)
1-3      the surface's outward unit normal in the world frame (x, y, z), facing the
         camera; 0 on the background
=======  =========================================================================

The image plane spans ``±HALF_WIDTH`` of the cube's units, which holds any shape of the cube
``[-0.45, 0.45]^3`` (the default margin) from any direction. Stored as ``uint8``
(:func:`encode_views`, :func:`decode_views`); written and read as RGBA PNG files
(:func:`write_view_png`, :func:`read_view_png`), which also reads a plain depth PNG and
estimates its normals from the depth's gradients (:func:`normals_from_depth`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from zoo.errors import UsageError
from zoo.geometry.occupancy import OccupancyOracle

N_VIEWS = 4
VIEW_RESOLUTION = 64
ELEVATION_DEG = 30.0
AZIMUTHS_DEG: tuple[float, ...] = (45.0, 135.0, 225.0, 315.0)
#: the cameras' distance from the cube's centre, and the depth range they encode
CAMERA_DISTANCE = 1.0
NEAR, FAR = CAMERA_DISTANCE - 0.8, CAMERA_DISTANCE + 0.8
HALF_WIDTH = 0.8


def camera_frames() -> np.ndarray:
    """The cameras' frames ``(N_VIEWS, 3, 3)``: rows ``right``, ``up`` and ``forward`` (the
    viewing direction, from the camera to the cube's centre), unit vectors in the world frame."""
    frames = []
    elevation = np.deg2rad(ELEVATION_DEG)
    for azimuth in np.deg2rad(AZIMUTHS_DEG):
        position = np.array(
            [
                np.cos(elevation) * np.cos(azimuth),
                np.cos(elevation) * np.sin(azimuth),
                np.sin(elevation),
            ]
        )
        forward = -position
        right = np.cross(forward, [0.0, 0.0, 1.0])
        right /= np.linalg.norm(right)
        up = np.cross(right, forward)
        frames.append(np.stack([right, up, forward]))
    return np.stack(frames)


def _pixel_offsets(resolution: int) -> tuple[np.ndarray, np.ndarray]:
    """Each pixel's ``(u, v)`` on the image plane, ``(R * R,)`` each, row-major from the top."""
    axis = (np.arange(resolution) + 0.5) / resolution * 2 * HALF_WIDTH - HALF_WIDTH
    v, u = np.meshgrid(-axis, axis, indexing="ij")  # row 0 is the top (largest up)
    return u.reshape(-1), v.reshape(-1)


def render_views(oracle: OccupancyOracle, resolution: int = VIEW_RESOLUTION) -> np.ndarray:
    """The shape's views ``(N_VIEWS, 4, R, R)`` float32 (module docstring), by open3d ray
    casting: one ray a pixel, all views in one query."""
    frames = camera_frames()
    u, v = _pixel_offsets(resolution)
    origins, directions = [], []
    for right, up, forward in frames:
        centre = -forward * CAMERA_DISTANCE
        origins.append(centre + u[:, None] * right + v[:, None] * up)
        directions.append(np.broadcast_to(forward, (len(u), 3)))
    t_hit, normals = oracle.cast_rays(np.concatenate(origins), np.concatenate(directions))
    hit = np.isfinite(t_hit)
    depth = np.where(hit, (FAR - np.where(hit, t_hit, FAR)) / (FAR - NEAR), 0.0)
    facing = np.sign(-(normals * np.concatenate(directions)).sum(1, keepdims=True))
    normals = normals * np.where(facing == 0, 1.0, facing)  # a ray from inside sees the back
    views = np.concatenate([depth[:, None], normals], axis=1).astype(np.float32)
    n = len(frames)
    return views.reshape(n, resolution, resolution, 4).transpose(0, 3, 1, 2).copy()


def encode_views(views: np.ndarray) -> np.ndarray:
    """Views ``(..., 4, R, R)`` float as ``uint8``: depth ``* 255``, normals ``(n + 1) * 127.5``."""
    views = np.asarray(views, dtype=np.float32)
    out = np.empty(views.shape, dtype=np.uint8)
    out[..., 0, :, :] = np.round(np.clip(views[..., 0, :, :], 0, 1) * 255)
    out[..., 1:, :, :] = np.round((np.clip(views[..., 1:, :, :], -1, 1) + 1) * 127.5)
    return out


def decode_views(encoded: np.ndarray) -> np.ndarray:
    """The float views ``(..., 4, R, R)`` of :func:`encode_views`; normals 0 on the
    background (depth 0)."""
    encoded = np.asarray(encoded)
    views = np.empty(encoded.shape, dtype=np.float32)
    views[..., 0, :, :] = encoded[..., 0, :, :] / 255.0
    views[..., 1:, :, :] = encoded[..., 1:, :, :] / 127.5 - 1.0
    views[..., 1:, :, :] *= encoded[..., :1, :, :] > 0
    return views


def normals_from_depth(depth: np.ndarray, view: int = 0) -> np.ndarray:
    """World-frame unit normals ``(3, R, R)`` estimated from a depth image ``(R, R)`` (this
    module's convention) of camera ``view``, by central differences; 0 on the background.

    With ``h(u, v)`` the surface's height towards the camera (the depth in the cube's units)
    over the image's right and up axes, ``n ∝ -forward - (dh / du) * right - (dh / dv) * up``.
    """
    depth = np.asarray(depth, dtype=np.float64)
    resolution = depth.shape[0]
    pixel = 2 * HALF_WIDTH / resolution
    distance = depth * (FAR - NEAR)  # towards the camera, in cube units
    d_row, d_col = np.gradient(distance, pixel)
    right, up, forward = camera_frames()[view]
    # rows grow downwards: the slope along ``up`` is minus the slope along rows
    normals = (
        -forward[:, None, None]
        - d_col[None] * right[:, None, None]
        + d_row[None] * up[:, None, None]
    )
    normals /= np.linalg.norm(normals, axis=0, keepdims=True)
    return (normals * (depth > 0)[None]).astype(np.float32)


def write_view_png(view: np.ndarray, path: str | Path) -> Path:
    """Write one view ``(4, R, R)`` float as an RGBA PNG (R: depth, G/B/A: normals, encoded as
    :func:`encode_views`), the format ``zoo sample --image`` reads."""
    from PIL import Image

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    Image.fromarray(encode_views(view).transpose(1, 2, 0), mode="RGBA").save(path)
    return path


def read_view_png(path: str | Path, view: int = 0, resolution: int = VIEW_RESOLUTION) -> np.ndarray:
    """One view ``(4, R, R)`` float from a PNG file: an RGBA file of :func:`write_view_png`, or a
    grayscale depth image (normals estimated by :func:`normals_from_depth` for camera ``view``).

    Raises:
        UsageError: unreadable, not ``resolution`` pixels square, or neither RGBA nor grayscale.
    """
    from PIL import Image, UnidentifiedImageError

    try:
        with Image.open(path) as image:
            image.load()
            mode, size = image.mode, image.size
            pixels = np.asarray(image)
    except (OSError, UnidentifiedImageError) as exc:
        raise UsageError(f"image {path}: not a readable image ({exc})") from exc
    if size != (resolution, resolution):
        raise UsageError(
            f"image {path}: {size[0]}x{size[1]} pixels, the model takes {resolution}x{resolution} "
            "views (a 4-channel depth+normal PNG, or a depth PNG)"
        )
    if mode == "RGBA":
        return decode_views(pixels.transpose(2, 0, 1))
    if mode in ("L", "I", "I;16", "F"):
        scale = {"L": 255.0, "I;16": 65535.0, "I": 65535.0, "F": 1.0}[mode]
        depth = np.clip(pixels.astype(np.float64) / scale, 0.0, 1.0)
        return np.concatenate([depth[None], normals_from_depth(depth, view)]).astype(np.float32)
    raise UsageError(
        f"image {path}: mode {mode}; give a 4-channel RGBA depth+normal PNG (as zoo writes them) "
        "or a grayscale depth PNG"
    )

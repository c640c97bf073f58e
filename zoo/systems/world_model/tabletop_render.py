"""Cameras over the table scene of :mod:`zoo.systems.world_model.tabletop`, rendered by numpy
rasterisation (no OpenGL here): every pixel's footprint on the table is tested against the scene's
shapes, painter's order, with ``supersample^2`` samples a pixel averaged.

Two cameras, both looking straight down:

- ``exterior``: fixed, the whole table and the arm's base (DROID's exterior camera);
- ``wrist``: a crop :data:`WRIST_HALF_WIDTH` wide centred on the grasp point and turned with the
  gripper, its heading pointing up the image; the gripper stays in place while the table, with
  its grid of boards, slides under it (the view with the most optical flow, as in the seed).

Images are ``(H, W, 3)`` uint8, row 0 at the top (the table's ``+y`` for the exterior camera).
"""

from __future__ import annotations

import numpy as np

from zoo.systems.world_model.tabletop import (
    BLOCK_SIZE,
    COLOUR_NAMES,
    COLOURS,
    GRASP_OFFSET,
    SceneState,
    gripper_pose,
    joint_positions,
)

CAMERAS = ("exterior", "wrist")
EXTERIOR_CENTRE = np.array([0.0, -0.2])
EXTERIOR_HALF_WIDTH = 0.85
WRIST_HALF_WIDTH = 0.4
FLOOR = np.array([0.25, 0.25, 0.28])
ARM = np.array([0.55, 0.57, 0.6])
GRIPPER = np.array([0.2, 0.2, 0.22])
LINK_RADIUS = 0.045


def camera_frame(state: SceneState, camera: str) -> tuple[np.ndarray, float, float]:
    """``(centre (2,), rotation, half width)`` of ``camera`` at ``state``: the table point at the
    image's centre, the angle of the image's up axis from the table's ``+y``, and half the
    side the image covers."""
    if camera == "exterior":
        return EXTERIOR_CENTRE, 0.0, EXTERIOR_HALF_WIDTH
    if camera == "wrist":
        centre, yaw = gripper_pose(state.q)
        return centre, yaw - np.pi / 2, WRIST_HALF_WIDTH
    raise ValueError(f"camera must be one of {CAMERAS}, got {camera!r}")


def pixel_points(size: int, supersample: int, centre: np.ndarray, rotation: float, half: float):
    """Table points ``(size * s, size * s, 2)`` of the sub-pixel centres of an image."""
    n = size * supersample
    coords = (np.arange(n) + 0.5) / n * 2 * half - half
    u, v = np.meshgrid(coords, coords[::-1])  # row 0 at the top: +v
    c, s = np.cos(rotation), np.sin(rotation)
    x = centre[0] + c * u - s * v
    y = centre[1] + s * u + c * v
    return np.stack([x, y], axis=-1)


def table_colour(points: np.ndarray) -> np.ndarray:
    """The table's colour ``(..., 3)`` at ``points (..., 2)``: wooden boards with a dark seam
    every quarter unit (the texture the wrist camera sees move), the floor beyond the edge."""
    x, y = points[..., 0], points[..., 1]
    grain = 0.9 + 0.08 * np.sin(23 * x + 3 * np.sin(4 * y)) + 0.04 * np.sin(57 * y + x)
    seam = (np.abs(((y + 1) % 0.25) - 0.125) > 0.115) | (np.abs(((x + 1) % 0.5) - 0.25) > 0.242)
    wood = np.array([0.78, 0.64, 0.46])
    colour = wood * np.where(seam, 0.6, grain)[..., None]
    outside = (np.abs(x) > 1) | (np.abs(y) > 1)
    return np.where(outside[..., None], FLOOR, colour)


def _in_box(points: np.ndarray, centre, angle: float, half_x: float, half_y: float) -> np.ndarray:
    """Mask of ``points`` inside the rectangle of half sides ``half_x, half_y`` at ``centre``
    turned by ``angle``."""
    d = points - np.asarray(centre)
    c, s = np.cos(angle), np.sin(angle)
    local_x = c * d[..., 0] + s * d[..., 1]
    local_y = -s * d[..., 0] + c * d[..., 1]
    return (np.abs(local_x) <= half_x) & (np.abs(local_y) <= half_y)


def _in_capsule(points: np.ndarray, a: np.ndarray, b: np.ndarray, radius: float) -> np.ndarray:
    """Mask of ``points`` within ``radius`` of the segment ``a``-``b``."""
    ab = b - a
    t = np.clip(((points - a) @ ab) / max(float(ab @ ab), 1e-12), 0.0, 1.0)
    closest = a + t[..., None] * ab
    return np.sum((points - closest) ** 2, axis=-1) <= radius**2


def _paint(image: np.ndarray, mask: np.ndarray, colour) -> None:
    image[mask] = colour


def render(state: SceneState, camera: str, size: int = 64, supersample: int = 2) -> np.ndarray:
    """The ``camera``'s image ``(size, size, 3)`` uint8 of ``state`` (module docstring)."""
    centre, rotation, half = camera_frame(state, camera)
    points = pixel_points(size, supersample, centre, rotation, half)
    image = table_colour(points)
    grasp, yaw = gripper_pose(state.q)
    blocks = [(i, b) for i, b in enumerate(state.blocks) if i != state.held]
    for i, block in blocks:
        colour = np.asarray(COLOURS[COLOUR_NAMES[state.colours[i]]])
        # a darker rim makes each block's turn visible
        _paint(
            image,
            _in_box(points, block[:2], block[2], BLOCK_SIZE / 2, BLOCK_SIZE / 2),
            colour * 0.7,
        )
        inner = BLOCK_SIZE / 2 - 0.02
        _paint(image, _in_box(points, block[:2], block[2], inner, inner), colour)
    joints = joint_positions(state.q)
    for a, b in zip(joints[:-1], joints[1:], strict=True):
        _paint(image, _in_capsule(points, a, b, LINK_RADIUS), ARM)
    _paint(image, np.sum((points - joints[0]) ** 2, axis=-1) <= 0.08**2, ARM * 0.8)
    if state.held >= 0:  # carried above the table, under the fingers
        block = state.blocks[state.held]
        colour = np.asarray(COLOURS[COLOUR_NAMES[state.colours[state.held]]])
        _paint(image, _in_box(points, block[:2], block[2], BLOCK_SIZE / 2, BLOCK_SIZE / 2), colour)
    _draw_gripper(image, points, grasp, yaw, state.opening, state.lowered)
    pooled = image.reshape(size, supersample, size, supersample, 3).mean(axis=(1, 3))
    return np.clip(np.round(pooled * 255), 0, 255).astype(np.uint8)


def _draw_gripper(
    image: np.ndarray, points: np.ndarray, grasp: np.ndarray, yaw: float, opening: float, down: bool
) -> None:
    """The palm across the wrist and two fingers either side of the grasp point; lowered, the
    gripper is darker (it sits on the table)."""
    forward = np.array([np.cos(yaw), np.sin(yaw)])
    side = np.array([-forward[1], forward[0]])
    shade = GRIPPER * (0.7 if down else 1.0)
    palm = grasp - GRASP_OFFSET * forward
    _paint(image, _in_box(points, palm, yaw, 0.025, opening / 2 + 0.03), shade)
    for sign in (-1, 1):
        finger = grasp + sign * (opening / 2 + 0.012) * side - 0.01 * forward
        _paint(image, _in_box(points, finger, yaw, GRASP_OFFSET - 0.01, 0.012), shade)


def render_episode(
    states: list[SceneState], cameras: tuple[str, ...], size: int = 64
) -> np.ndarray:
    """Frames ``(n_cameras, T + 1, 3, size, size)`` uint8 of an episode's states."""
    return np.stack(
        [np.stack([render(s, c, size).transpose(2, 0, 1) for s in states]) for c in cameras]
    )

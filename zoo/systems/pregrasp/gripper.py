"""A parallel-jaw gripper, Franka-like, and its collision checks against meshes and point clouds.

The hand frame is ACRONYM's (and the Franka hand's): the origin at the hand's base, ``z`` the
approach direction (from the palm towards the fingertips), ``x`` the closing axis (the fingers
move along it), ``y = z x x``. A grasp pose ``T (4, 4)`` maps hand coordinates to object
coordinates, ``p_object = T[:3, :3] @ p_hand + T[:3, 3]``.

Sizes are in metres (:data:`FRANKA`, after the Franka Emika hand that ACRONYM simulates):

============== ============================================ =====================
part           box in the hand frame                        metres
============== ============================================ =====================
finger (each)  x: the opening's side, 0.01 thick;           0.010 x 0.020 x 0.046
               y: +-0.01; z: 0.0659 to 0.112
palm           x: +-0.102; y: +-0.025; z: 0.0 to 0.0659     0.204 x 0.050 x 0.066
opening        0.08 between the pads at most
pad centre     z = 0.089: where a candidate's contacts are put
============== ============================================ =====================

Objects live in zoo's cube [-0.5, 0.5]^3, so the gripper is scaled into it with the object:
:meth:`ParallelJawGripper.scaled` multiplies every length by ``scale``, the cube units of one
metre of the object. zoo's built-in shapes are taken to be :data:`BUILTIN_CUBE_SIDE_M` = 0.15 m
across the cube (their longest side, 0.9 of it, is 0.135 m: a can, a mug, a small box), so
``scale = 1 / 0.15``: the 0.08 m opening is 0.53 cube units, wider than the narrow side of most
of them. An ACRONYM object carries its own scale (:mod:`zoo.systems.pregrasp.acronym`).

Collisions are checked in one query for many candidates: every candidate's gripper sample
points go to open3d's occupancy query at once (:meth:`mesh_collisions`), and a cloud's points
are moved into every candidate's frame at once (:meth:`cloud_collisions`).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from zoo.geometry.occupancy import OccupancyOracle

#: the cube side, in metres, that zoo's built-in shapes are taken to span
BUILTIN_CUBE_SIDE_M = 0.15


@dataclass(frozen=True)
class ParallelJawGripper:
    """Two finger boxes, a palm box and a maximum opening (module docstring for the frame).

    Args:
        opening: the largest distance between the two pads.
        finger_thickness: each finger's extent along ``x``, outwards from its pad.
        finger_width: each finger's extent along ``y``.
        finger_base: ``z`` where the fingers leave the palm.
        finger_tip: ``z`` of the fingertips.
        palm_half_width: the palm's half extent along ``x``.
        palm_half_depth: the palm's half extent along ``y``.
        pad_depth: ``z`` of the pads' centre, where a sampled grasp puts its contacts.

    Example:
        >>> g = ParallelJawGripper.franka().scaled(1 / BUILTIN_CUBE_SIDE_M)
        >>> round(g.opening, 3)
        0.533
    """

    opening: float = 0.08
    finger_thickness: float = 0.01
    finger_width: float = 0.02
    finger_base: float = 0.0659
    finger_tip: float = 0.112
    palm_half_width: float = 0.102
    palm_half_depth: float = 0.025
    pad_depth: float = 0.089

    def __post_init__(self) -> None:
        if not self.opening > 0:
            raise ValueError(f"the gripper's opening must be > 0, got {self.opening}")
        if not 0 <= self.finger_base < self.pad_depth < self.finger_tip:
            raise ValueError(
                "the gripper needs 0 <= finger_base < pad_depth < finger_tip, got "
                f"{self.finger_base}, {self.pad_depth}, {self.finger_tip}"
            )

    @classmethod
    def franka(cls, opening: float = 0.08) -> ParallelJawGripper:
        """The Franka-like gripper of the module docstring, in metres."""
        return cls(opening=opening)

    def scaled(self, scale: float) -> ParallelJawGripper:
        """The same gripper with every length multiplied by ``scale`` (cube units a metre)."""
        if not scale > 0:
            raise ValueError(f"the gripper's scale must be > 0, got {scale}")
        return replace(self, **{k: v * scale for k, v in self.__dict__.items()})

    # -- geometry ---------------------------------------------------------------------------------

    def boxes(self) -> np.ndarray:
        """The collision boxes ``(3, 2, 3)``: left finger, right finger, palm; each its ``[low,
        high]`` corner in the hand frame, with the fingers fully open."""
        half, t, w = self.opening / 2, self.finger_thickness, self.finger_width / 2
        z0, z1 = self.finger_base, self.finger_tip
        return np.array(
            [
                [[-half - t, -w, z0], [-half, w, z1]],
                [[half, -w, z0], [half + t, w, z1]],
                [
                    [-self.palm_half_width, -self.palm_half_depth, 0.0],
                    [self.palm_half_width, self.palm_half_depth, z0],
                ],
            ]
        )

    def closing_region(self) -> np.ndarray:
        """The box ``(2, 3)`` swept by the pads as the jaws close: between the open fingers."""
        half, w = self.opening / 2, self.finger_width / 2
        return np.array([[-half, -w, self.finger_base], [half, w, self.finger_tip]])

    def sample_points(self, spacing: float | None = None) -> np.ndarray:
        """Points ``(P, 3)`` filling the collision boxes on grids at most ``spacing`` apart
        (``None``: an eighth of the opening), faces included: a mesh part thinner than
        ``spacing`` can slip between them."""
        spacing = self.opening / 8 if spacing is None else spacing
        points = []
        for low, high in self.boxes():
            counts = np.maximum(2, np.ceil((high - low) / spacing).astype(int) + 1)
            axes = [np.linspace(lo, hi, n) for lo, hi, n in zip(low, high, counts, strict=True)]
            points.append(np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3))
        return np.concatenate(points)

    def pad_rays(self, rows: int = 4, columns: int = 3) -> tuple[np.ndarray, np.ndarray]:
        """Rays from the open pads towards each other, ``rows x columns`` on each pad.

        Returns:
            origins: ``(2, R, 3)`` on the left (``x = -opening/2``) and right pads, hand frame.
            directions: ``(2, 3)``, ``+x`` for the left pad and ``-x`` for the right.
        """
        half, w = self.opening / 2, 0.8 * self.finger_width / 2
        z = np.linspace(self.finger_base + 0.1 * (self.finger_tip - self.finger_base),
                        self.finger_tip, rows)  # fmt: skip
        y = np.linspace(-w, w, columns)
        yz = np.stack(np.meshgrid(y, z, indexing="ij"), -1).reshape(-1, 2)
        left = np.column_stack([np.full(len(yz), -half), yz])
        right = np.column_stack([np.full(len(yz), half), yz])
        return np.stack([left, right]), np.array([[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]])

    # -- collisions -------------------------------------------------------------------------------

    def mesh_collisions(
        self, oracle: OccupancyOracle, poses: np.ndarray, spacing: float | None = None
    ) -> np.ndarray:
        """Whether the open gripper at each pose ``(C, 4, 4)`` has a sample point
        (:meth:`sample_points`) inside the mesh: ``(C,)`` bool, from one occupancy query of
        all ``C x P`` points."""
        poses = check_poses(poses)
        if len(poses) == 0:
            return np.zeros(0, dtype=bool)
        local = self.sample_points(spacing)
        world = to_object_frame(poses, local)
        return oracle.contains(world.reshape(-1, 3)).reshape(len(poses), -1).any(axis=1)

    def cloud_collisions(self, points: np.ndarray, poses: np.ndarray) -> np.ndarray:
        """Whether any point of ``points (N, 3)`` lies in a collision box of the open gripper at
        each pose ``(C, 4, 4)``: ``(C,)`` bool."""
        local = _axes_first(to_hand_frame(check_poses(poses), points))  # (3, C, N)
        hit = np.zeros(local.shape[1:], dtype=bool)
        for low, high in self.boxes():
            hit |= _in_box(local, low, high)
        return hit.any(axis=1)

    def points_between(self, points: np.ndarray, poses: np.ndarray) -> np.ndarray:
        """How many of ``points (N, 3)`` lie in each pose's closing region: ``(C,)`` int (the
        paper's "point density between the grippers")."""
        local = _axes_first(to_hand_frame(check_poses(poses), points))
        return _in_box(local, *self.closing_region()).sum(axis=1)


def _axes_first(local: np.ndarray) -> np.ndarray:
    """``(C, N, 3)`` -> contiguous ``(3, C, N)`` float32: one coordinate's comparisons at a time
    run over contiguous memory."""
    return np.ascontiguousarray(np.moveaxis(local, -1, 0), dtype=np.float32)


def _in_box(local: np.ndarray, low: np.ndarray, high: np.ndarray) -> np.ndarray:
    """``(C, N)`` whether each point of ``local (3, C, N)`` lies in the box ``[low, high]``."""
    inside = (local[0] >= low[0]) & (local[0] <= high[0])
    for k in (1, 2):
        inside &= (local[k] >= low[k]) & (local[k] <= high[k])
    return inside


def check_poses(poses: np.ndarray) -> np.ndarray:
    """``poses`` as float64 ``(C, 4, 4)``; one pose ``(4, 4)`` becomes ``(1, 4, 4)``."""
    arr = np.asarray(poses, dtype=np.float64)
    if arr.shape == (4, 4):
        arr = arr[None]
    if arr.ndim != 3 or arr.shape[1:] != (4, 4):
        raise ValueError(f"grasp poses must have shape (C, 4, 4), got {arr.shape}")
    return arr


def to_object_frame(poses: np.ndarray, local: np.ndarray) -> np.ndarray:
    """Hand-frame points ``(P, 3)`` at every pose ``(C, 4, 4)`` -> ``(C, P, 3)``."""
    return np.einsum("cij,pj->cpi", poses[:, :3, :3], local) + poses[:, None, :3, 3]


def to_hand_frame(poses: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Object-frame points ``(N, 3)`` in every pose's hand frame -> ``(C, N, 3)``."""
    pts = np.asarray(points, dtype=np.float64)
    offset = pts[None] - poses[:, None, :3, 3]
    return offset @ poses[:, :3, :3]  # row vectors times R: R^T (p - t) for every point


def pose_from_axes(centre: np.ndarray, closing: np.ndarray, approach: np.ndarray, depth: float):
    """Poses ``(C, 4, 4)`` whose pad centre (hand ``(0, 0, depth)``) is at ``centre (C, 3)``, with
    closing axis ``x = closing (C, 3)`` and approach ``z = approach (C, 3)`` (unit, orthogonal)."""
    x = np.asarray(closing, dtype=np.float64)
    z = np.asarray(approach, dtype=np.float64)
    y = np.cross(z, x)
    poses = np.zeros((len(x), 4, 4))
    poses[:, :3, 0], poses[:, :3, 1], poses[:, :3, 2] = x, y, z
    poses[:, :3, 3] = np.asarray(centre, dtype=np.float64) - depth * z
    poses[:, 3, 3] = 1.0
    return poses

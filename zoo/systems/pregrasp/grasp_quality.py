"""Judging parallel-jaw grasps on the true mesh: closing the jaws and the Ferrari-Canny metric.

**Closing** (:func:`close_jaws`). The gripper opens fully at the candidate's pose; if one of its
sample points lies inside the mesh it *collides* and fails. Otherwise each pad casts a grid of
rays towards the other (:meth:`~zoo.systems.pregrasp.gripper.ParallelJawGripper.pad_rays`), all
candidates in one open3d query; a pad stops at its first hit within the opening, and its
contact is the mean of the hits within ``patch`` of that first one (a flat pad on a flat face
touches a patch; its centre carries the force) with the mean of their outward normals. A pad
whose rays reach the other pad's side without a hit *closes on nothing* and the grasp fails.

**Force closure** (:func:`ferrari_canny`). Each of the two contacts is a soft finger: a
friction cone (``mu = 0.5``) linearised by 8 edges, plus a torsional moment about the contact
normal of at most ``gamma`` times the normal force. With unit normal forces, the primitive
wrenches of contact ``c`` with inward normal ``n`` are

- ``[f_k, (c - o) x f_k / r]`` for the 8 edges ``f_k = n + mu (cos a_k t1 + sin a_k t2)``,
  ``a_k = 2 pi k / 8``,
- ``[n, ((c - o) x n +- gamma n) / r]``, the torsional extremes,

with ``o`` the object's centre of mass and ``r`` its radius (the largest distance of a vertex
from ``o``), so that torques and forces share a unit. The Ferrari-Canny ``epsilon`` (their
"L1" quality) is the radius of the largest ball about the origin inside the convex hull of all
20 wrenches (scipy's Qhull): 0 when the origin is not inside (no force closure). For two soft
fingers force closure holds exactly when the line between the contacts lies inside both
friction cones, which is checked first (a hull is built only then).

``gamma`` is 0.01 m of torsional friction, scaled into the cube with the object like the
gripper (0.067 cube units for the built-in shapes); a grasp *succeeds* when its jaws close on
the object without colliding and ``epsilon >= epsilon_min`` (0.01 by default: a fifth of the
best two-finger grasp of a thin object here, so that grasps at the rim of a friction cone do
not count).

Beside it, the paper's own measures (Appendix D.1) of a candidate: the points of the seen cloud
between its jaws, the angle between its closing axis and the surface normals at the true
contacts, and the distance from its pads' centre to the true surface.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from zoo.geometry.occupancy import OccupancyOracle
from zoo.systems.pregrasp.gripper import ParallelJawGripper, check_poses, to_object_frame

#: friction cone edges of the linearised soft-finger contact
CONE_EDGES = 8
#: torsional friction, metres of moment a unit of normal force
TORSIONAL_FRICTION_M = 0.01
#: the default success threshold on the Ferrari-Canny epsilon
EPSILON_MIN = 0.01


@dataclass(frozen=True)
class JawClosure:
    """Where closing the jaws of ``C`` candidates on a mesh ends.

    Attributes:
        collides: ``(C,)`` the open gripper's sample points meet the mesh.
        closed: ``(C,)`` both pads touched the object (and the gripper does not collide).
        contacts: ``(C, 2, 3)`` the left and right pads' contact points (NaN where not closed).
        normals: ``(C, 2, 3)`` the mesh's outward unit normals there (NaN where not closed).
    """

    collides: np.ndarray
    closed: np.ndarray
    contacts: np.ndarray
    normals: np.ndarray


@dataclass(frozen=True)
class GraspJudgement:
    """The true-shape verdict on ``C`` candidates (:func:`judge_grasps`).

    Attributes:
        success: ``(C,)`` closed, no collision, ``epsilon >= epsilon_min``.
        epsilon: ``(C,)`` the Ferrari-Canny metric (0 where not closed or not force closure).
        collides, closed: as :class:`JawClosure`'s.
        normal_angle: ``(C,)`` degrees between the closing axis and the contacts' normals,
            the mean of the two (NaN where not closed).
        surface_distance: ``(C,)`` from the pads' centre to the nearest surface point.
    """

    success: np.ndarray
    epsilon: np.ndarray
    collides: np.ndarray
    closed: np.ndarray
    normal_angle: np.ndarray
    surface_distance: np.ndarray


def close_jaws(
    oracle: OccupancyOracle,
    gripper: ParallelJawGripper,
    poses: np.ndarray,
    patch: float | None = None,
) -> JawClosure:
    """Close the jaws of every pose ``(C, 4, 4)`` on the mesh (module docstring).

    ``patch``: hits within this distance of a pad's first one make its contact patch
    (``None``: 2 % of the opening)."""
    poses = check_poses(poses)
    C = len(poses)
    patch = 0.02 * gripper.opening if patch is None else patch
    collides = gripper.mesh_collisions(oracle, poses)
    origins, directions = gripper.pad_rays()  # (2, R, 3), (2, 3)
    R = origins.shape[1]
    world_o = to_object_frame(poses, origins.reshape(-1, 3)).reshape(C, 2, R, 3)
    world_d = np.einsum("cij,fj->cfi", poses[:, :3, :3], directions)  # (C, 2, 3)
    world_d = np.broadcast_to(world_d[:, :, None], (C, 2, R, 3))
    t, n = oracle.cast_rays(world_o.reshape(-1, 3), world_d.reshape(-1, 3))
    t, n = t.reshape(C, 2, R), n.reshape(C, 2, R, 3)
    t = np.where(t <= gripper.opening, t, np.inf)
    first = t.min(axis=2)  # (C, 2)
    closed = np.isfinite(first).all(axis=1) & ~collides
    in_patch = t <= first[..., None] + patch  # (C, 2, R); where first is inf: not closed
    weight = in_patch / np.maximum(in_patch.sum(axis=2, keepdims=True), 1)
    hits = world_o + np.where(np.isfinite(t), t, 0.0)[..., None] * world_d
    contacts = np.einsum("cfr,cfrk->cfk", weight, hits)
    normals = np.einsum("cfr,cfrk->cfk", weight, n)
    normals /= np.maximum(np.linalg.norm(normals, axis=-1, keepdims=True), 1e-12)
    contacts[~closed], normals[~closed] = np.nan, np.nan
    return JawClosure(collides, closed, contacts, normals)


def contact_wrenches(
    contacts: np.ndarray,
    inward_normals: np.ndarray,
    centre: np.ndarray,
    radius: float,
    mu: float = 0.5,
    gamma: float = TORSIONAL_FRICTION_M,
    edges: int = CONE_EDGES,
) -> np.ndarray:
    """The primitive wrenches ``(K * (edges + 2), 6)`` of ``K`` soft-finger contacts
    ``(K, 3)`` with inward unit normals ``(K, 3)`` (module docstring), torques over ``radius``."""
    c = np.asarray(contacts, dtype=np.float64) - np.asarray(centre, dtype=np.float64)
    nrm = np.asarray(inward_normals, dtype=np.float64)
    t1 = np.cross(nrm, np.eye(3)[np.argmin(np.abs(nrm), axis=1)])
    t1 /= np.linalg.norm(t1, axis=1, keepdims=True)
    t2 = np.cross(nrm, t1)
    a = 2 * np.pi * np.arange(edges) / edges
    forces = nrm[:, None] + mu * (
        np.cos(a)[None, :, None] * t1[:, None] + np.sin(a)[None, :, None] * t2[:, None]
    )  # (K, E, 3)
    torques = np.cross(c[:, None], forces) / radius
    spin = np.stack([gamma * nrm, -gamma * nrm], axis=1)  # (K, 2, 3)
    twist = (np.cross(c, nrm)[:, None] + spin) / radius
    w_edges = np.concatenate([forces, torques], axis=-1)
    w_twist = np.concatenate([np.repeat(nrm[:, None], 2, 1), twist], axis=-1)
    return np.concatenate([w_edges, w_twist], axis=1).reshape(-1, 6)


def ferrari_canny(
    contacts: np.ndarray,
    inward_normals: np.ndarray,
    centre: np.ndarray,
    radius: float,
    mu: float = 0.5,
    gamma: float = TORSIONAL_FRICTION_M,
    edges: int = CONE_EDGES,
) -> np.ndarray:
    """The Ferrari-Canny epsilon ``(C,)`` of ``C`` two-finger grasps, ``contacts (C, 2, 3)`` with
    ``inward_normals (C, 2, 3)`` (module docstring); 0 where the grasp has no force closure,
    NaN contacts included.

    Example (two soft fingers pinching a unit cube across two faces):
        >>> c = np.array([[[-0.5, 0, 0], [0.5, 0, 0]]]); n = np.array([[[1.0, 0, 0], [-1, 0, 0]]])
        >>> float(ferrari_canny(c, n, np.zeros(3), 3**0.5 / 2, gamma=0.2)[0]) > 0
        True
    """
    from scipy.spatial import ConvexHull, QhullError

    c = np.asarray(contacts, dtype=np.float64)
    n = np.asarray(inward_normals, dtype=np.float64)
    if c.ndim != 3 or c.shape[1:] != (2, 3) or n.shape != c.shape:
        raise ValueError(f"contacts and normals must be (C, 2, 3), got {c.shape} and {n.shape}")
    if not radius > 0:
        raise ValueError(f"the object's radius must be > 0, got {radius}")
    eps = np.zeros(len(c))
    line = c[:, 1] - c[:, 0]
    line /= np.maximum(np.linalg.norm(line, axis=1, keepdims=True), 1e-12)
    cos_cone = np.cos(np.arctan(mu))
    inside = (np.einsum("ck,ck->c", n[:, 0], line) > cos_cone) & (
        np.einsum("ck,ck->c", n[:, 1], -line) > cos_cone
    )  # NaN compares False
    for i in np.flatnonzero(inside):
        wrenches = contact_wrenches(c[i], n[i], centre, radius, mu, gamma, edges)
        try:
            hull = ConvexHull(wrenches)
        except QhullError:  # a flat hull holds no ball
            continue
        offsets = hull.equations[:, -1]  # unit normals: n . w + offset <= 0 inside
        eps[i] = max(0.0, float(-offsets.max()))
    return eps


def judge_grasps(
    oracle: OccupancyOracle,
    centre: np.ndarray,
    radius: float,
    gripper: ParallelJawGripper,
    poses: np.ndarray,
    scale: float,
    mu: float = 0.5,
    epsilon_min: float = EPSILON_MIN,
    torsional_friction_m: float = TORSIONAL_FRICTION_M,
) -> GraspJudgement:
    """Close every pose's jaws on the mesh and judge the grasps (module docstring).

    Args:
        oracle: the true mesh's oracle.
        centre: the mesh's centre of mass ``(3,)``.
        radius: the largest distance of a vertex from ``centre``.
        gripper: the gripper in the mesh's units.
        poses: ``(C, 4, 4)``.
        scale: cube units a metre (``torsional_friction_m`` is scaled by it).
        mu: friction coefficient.
        epsilon_min: the success threshold on epsilon.
        torsional_friction_m: the soft contact's torsional friction, in metres.
    """
    closure = close_jaws(oracle, gripper, poses)
    inward = -closure.normals
    eps = ferrari_canny(closure.contacts, inward, centre, radius, mu, torsional_friction_m * scale)
    poses = check_poses(poses)
    axis = poses[:, :3, 0]
    cos = np.abs(np.einsum("cfk,ck->cf", closure.normals, axis))
    angle = np.degrees(np.arccos(np.clip(cos, 0.0, 1.0))).mean(axis=1)
    pad_centre = to_object_frame(poses, np.array([[0.0, 0.0, gripper.pad_depth]]))[:, 0]
    distance = oracle.distance(pad_centre) if len(poses) else np.zeros(0)
    return GraspJudgement(
        success=closure.closed & (eps >= epsilon_min),
        epsilon=eps,
        collides=closure.collides,
        closed=closure.closed,
        normal_angle=angle,
        surface_distance=distance,
    )


def mass_properties(mesh) -> tuple[np.ndarray, float]:
    """A watertight mesh's centre of mass ``(3,)`` and radius (largest vertex distance)."""
    centre = np.asarray(mesh.center_mass, dtype=np.float64)
    radius = float(np.linalg.norm(np.asarray(mesh.vertices) - centre, axis=1).max())
    return centre, radius

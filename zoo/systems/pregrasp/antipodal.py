"""Antipodal parallel-jaw grasp candidates from a partial point cloud (what the camera saw).

A *seen pair* is two cloud points ``p_i, p_j`` with estimated outward normals ``n_i, n_j`` that
the two pads could squeeze: with ``d = (p_j - p_i) / |p_j - p_i|`` the line between them, the
force the pad at ``p_i`` applies along ``d`` lies in the friction cone around the inward normal
``-n_i``, and the force at ``p_j`` along ``-d`` in the cone around ``-n_j``:

    ``-n_i . d >= cos(atan(mu))``   and   ``n_j . d >= cos(atan(mu))``

(``mu = 0.5``: a cone of 26.6 degrees), and ``|p_j - p_i|`` is under the gripper's opening less
a ``clearance``; the pads' centre goes to the pair's midpoint.

One view rarely holds such pairs: a camera sees the faces turned towards it, and two contacts of
an antipodal grasp face away from each other, so both are seen only at the silhouette (on the
built-in shapes, a 128 x 128 view held no seen pair on 11 of 16 shapes). So each seen point
``p_i`` also makes *one-contact* candidates, as Contact-GraspNet's do (a seen contact, the other
one hidden): the closing axis ``d`` is drawn uniformly in the friction cone of ``-n_i`` (the
condition at ``p_i`` holds), and the open gripper is slid along ``d`` until ``p_i`` lies a
``clearance`` inside the near pad, the far pad at the full opening. Whether the hidden side
offers a second contact, and where, only the true mesh says
(:mod:`zoo.systems.pregrasp.grasp_quality`); the grasp model has to guess it from the cloud.

Each axis gets ``approaches`` approach directions ``z`` about it (evenly spaced, a random phase).
A candidate whose open gripper would hold a cloud point inside a finger or the palm is dropped
(:meth:`~zoo.systems.pregrasp.gripper.ParallelJawGripper.cloud_collisions`); the true mesh may still
collide with a kept one.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from zoo.systems.pregrasp.gripper import ParallelJawGripper, pose_from_axes


@dataclass(frozen=True)
class Candidates:
    """Grasp candidates of one view.

    Attributes:
        poses: ``(C, 4, 4)`` hand-to-object transforms.
        widths: ``(C,)`` the distance between a seen pair's points (NaN: one-contact).
        pairs: ``(C, 2)`` the indices of the pair's points in the cloud (the second -1:
            one-contact).
        checked: how many candidates were proposed and collision-checked to keep these.
    """

    poses: np.ndarray
    widths: np.ndarray
    pairs: np.ndarray
    checked: int = 0

    def __len__(self) -> int:
        return len(self.widths)

    def take(self, keep: np.ndarray) -> Candidates:
        return Candidates(self.poses[keep], self.widths[keep], self.pairs[keep], self.checked)


def antipodal_pairs(
    points: np.ndarray,
    normals: np.ndarray,
    max_width: float,
    mu: float = 0.5,
    min_width: float = 1e-3,
    anchors: np.ndarray | None = None,
) -> np.ndarray:
    """Index pairs ``(K, 2)`` of ``points (N, 3)`` with ``normals (N, 3)`` that satisfy the
    friction-cone condition of the module docstring at distances in ``[min_width, max_width]``;
    the first index is one of ``anchors`` (all points when ``None``)."""
    if mu <= 0:
        raise ValueError(f"the friction coefficient mu must be > 0, got {mu}")
    p = np.asarray(points, dtype=np.float64)
    n = np.asarray(normals, dtype=np.float64)
    first = np.arange(len(p)) if anchors is None else np.asarray(anchors, dtype=np.int64)
    diff = p[None, :, :] - p[first, None, :]  # (A, N, 3): from p_i to p_j
    dist = np.linalg.norm(diff, axis=-1)
    d = diff / np.maximum(dist, 1e-12)[..., None]
    cos_cone = np.cos(np.arctan(mu))
    ok = (dist >= min_width) & (dist <= max_width)
    ok &= np.einsum("ak,ank->an", -n[first], d) >= cos_cone
    ok &= np.einsum("nk,ank->an", n, d) >= cos_cone
    a, j = np.nonzero(ok)
    return np.stack([first[a], j], axis=1)


def sample_candidates(
    points: np.ndarray,
    normals: np.ndarray,
    gripper: ParallelJawGripper,
    rng: np.random.Generator,
    max_candidates: int = 64,
    approaches: int = 4,
    mu: float = 0.5,
    clearance: float = 0.1,
    anchors: int = 256,
) -> Candidates:
    """Up to ``max_candidates`` collision-free candidates of a cloud, seen pairs and one-contact
    ones (module docstring), drawn at random among the collision-free.

    Args:
        points: ``(N, 3)`` the partial cloud.
        normals: ``(N, 3)`` its outward unit normals.
        gripper: the gripper, in the cloud's units.
        rng: draws the anchors, the axes and the approach phases.
        max_candidates: candidates kept at most.
        approaches: approach directions tried about each axis.
        mu: the friction coefficient of the cone.
        clearance: a seen pair's width is at most ``(1 - clearance) * opening``; a one-contact
            candidate's contact lies ``clearance * opening / 2`` inside its near pad.
        anchors: points of the cloud that start pairs and one-contact candidates.
    """
    if max_candidates < 1 or approaches < 1:
        raise ValueError("max_candidates and approaches must be >= 1")
    p = np.asarray(points, dtype=np.float64)
    n = np.asarray(normals, dtype=np.float64)
    first = rng.choice(len(p), min(anchors, len(p)), replace=False)
    pairs = antipodal_pairs(p, n, (1 - clearance) * gripper.opening, mu, anchors=first)
    pairs = pairs[rng.permutation(len(pairs))[: 4 * max_candidates]]
    seen_axis = p[pairs[:, 1]] - p[pairs[:, 0]]
    seen_width = np.linalg.norm(seen_axis, axis=1)
    one = first[rng.permutation(len(first))[: 4 * max_candidates]]
    one_axis = _in_cone(-n[one], mu, rng)
    reach = (1 - clearance) * gripper.opening / 2  # from the contact to the pads' centre
    axis = np.concatenate([seen_axis / np.maximum(seen_width, 1e-12)[:, None], one_axis])
    centre = np.concatenate([(p[pairs[:, 0]] + p[pairs[:, 1]]) / 2, p[one] + reach * one_axis])
    width = np.concatenate([seen_width, np.full(len(one), np.nan)])
    index = np.concatenate([pairs, np.stack([one, np.full(len(one), -1)], axis=1)])
    if len(axis) == 0:
        return Candidates(np.zeros((0, 4, 4)), np.zeros(0), np.zeros((0, 2), dtype=np.int64))
    u = np.cross(axis, _least_aligned(axis))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    v = np.cross(axis, u)
    phase = rng.uniform(0, 2 * np.pi, len(axis))[:, None]
    angles = phase + 2 * np.pi * np.arange(approaches)[None] / approaches  # (K, A)
    z = np.cos(angles)[..., None] * u[:, None] + np.sin(angles)[..., None] * v[:, None]
    poses = pose_from_axes(
        np.repeat(centre, approaches, 0), np.repeat(axis, approaches, 0), z.reshape(-1, 3),
        gripper.pad_depth,
    )  # fmt: skip
    every = Candidates(
        poses, np.repeat(width, approaches), np.repeat(index, approaches, 0), len(poses)
    )
    free = every.take(~gripper.cloud_collisions(p, every.poses))
    # a random order: seen pairs come first above, and a slot's place must say nothing
    return free.take(rng.permutation(len(free))[:max_candidates])


def _in_cone(axis: np.ndarray, mu: float, rng: np.random.Generator) -> np.ndarray:
    """Unit vectors ``(K, 3)`` drawn uniformly (by solid angle) in the cones of half-angle
    ``atan(mu)`` about the unit vectors ``axis (K, 3)``."""
    cos_max = np.cos(np.arctan(mu))
    cos_b = rng.uniform(cos_max, 1.0, len(axis))
    sin_b = np.sqrt(1 - cos_b**2)
    phi = rng.uniform(0, 2 * np.pi, len(axis))
    t1 = np.cross(axis, _least_aligned(axis))
    t1 /= np.maximum(np.linalg.norm(t1, axis=1, keepdims=True), 1e-12)
    t2 = np.cross(axis, t1)
    side = np.cos(phi)[:, None] * t1 + np.sin(phi)[:, None] * t2
    return cos_b[:, None] * axis + sin_b[:, None] * side


def _least_aligned(x: np.ndarray) -> np.ndarray:
    """For each unit vector of ``x (K, 3)``, the coordinate axis least aligned with it."""
    return np.eye(3)[np.argmin(np.abs(x), axis=1)]

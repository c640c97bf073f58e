"""Sharp edge sampling (Dora, Chen et al. 2025; the pre-grasp paper, Sec. 4.2.5): points on a mesh's
salient edges, where a uniform surface sample puts too few of them for a decoder to learn corners.

Salient edges are the edges between two faces whose normals differ by more than ``angle``
degrees (trimesh's face adjacency angles). Points are drawn uniformly along them, by length,
and thinned by farthest point sampling (open3d) to ``n``, so that a long edge does not take all
of them and short ones keep theirs.
"""

from __future__ import annotations

import numpy as np
import open3d as o3d
import trimesh


def salient_edges(mesh: trimesh.Trimesh, angle: float = 30.0) -> np.ndarray:
    """The segments ``(E, 2, 3)`` of the edges whose two faces meet at a dihedral angle (between
    their normals) above ``angle`` degrees; ``(0, 2, 3)`` on a smooth mesh."""
    if not 0 <= angle < 180:
        raise ValueError(f"angle must be in [0, 180) degrees, got {angle}")
    sharp = mesh.face_adjacency_angles > np.radians(angle)
    return mesh.vertices[mesh.face_adjacency_edges[sharp]]


def sample_sharp_edges(
    mesh: trimesh.Trimesh, rng: np.random.Generator, n: int, angle: float = 30.0
) -> np.ndarray:
    """Up to ``n`` points ``(m, 3)`` on ``mesh``'s salient edges (:func:`salient_edges`).

    ``4 n`` candidates are drawn uniformly along the edges (by length), then farthest point
    sampling keeps ``n`` of them, spread over every edge. A mesh without a salient edge gives
    ``(0, 3)``: the caller fills up with uniform surface samples.
    """
    if n < 0:
        raise ValueError(f"n must be >= 0, got {n}")
    segments = salient_edges(mesh, angle)
    if n == 0 or len(segments) == 0:
        return np.zeros((0, 3))
    lengths = np.linalg.norm(segments[:, 1] - segments[:, 0], axis=1)
    if lengths.sum() <= 0:
        return np.zeros((0, 3))
    which = rng.choice(len(segments), size=4 * n, p=lengths / lengths.sum())
    t = rng.uniform(size=(4 * n, 1))
    candidates = segments[which, 0] + t * (segments[which, 1] - segments[which, 0])
    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(candidates))
    return np.asarray(cloud.farthest_point_down_sample(n).points)

"""Kinematic grasp simulation: a stand-in for the paper's DLR-Hand-II grasps in simulation.

One try (no physics, links are line segments, the palm a rectangle):

1. Approach. Pick an aim point near the object's centre and a direction from the upper
   hemisphere (from the side to straight from the top, as for an object on a table), a random
   roll about it and a random opening of the fingers (joint 0 spread outwards). Move the open
   hand along the direction, palm facing the object, until a palm or finger sample point would
   touch the surface (ray casts); back off by a small random gap.
2. Close. For each joint in turn, proximal first, every finger at once: turn the joint towards
   its upper limit in steps of at most ``step`` radians until a link distal to it would cut
   the surface (a ray cast along each link segment, its length as the largest t); refine the
   stopping angle by bisection and stop the joint there, touching.
3. Contacts. The surface points where closing links touched, plus tactile pad samples: from
   points along every link a ray along the link's pad direction that meets the surface within
   ``pad_reach``. All are exact ray hits on the mesh, with the hit triangle's outward normal.
   At most ``max_contacts`` are kept, one per touching finger first, then by farthest-point
   sampling for a spread.
4. Quality (higher is better), a force-balance proxy:

   ``quality = n_fingers + 10 * (1 - d)`` where ``n_fingers`` is the number of fingers in
   contact and ``d`` in [0, 1] is the distance from the origin to the convex hull of the
   fingers' mean contact normals (unit vectors); ``d = 0`` when positive finger forces can
   balance (the normals oppose), ``d = 1`` with fewer than two touching fingers. So a
   two-finger antipodal pinch scores 12, a four-finger wrap 14, a single finger 1, and two
   fingers at right angles 4.9. Like the paper (score >= 10) tries below ``min_quality``
   are dropped; the default 10 asks two touching fingers to oppose within about 23 degrees
   of antipodal, three within about 35 and four within about 47 (for normals in two
   groups), so it keeps the wraps and pinches and drops fingers resting on one face. Tries
   whose final links or palm would lie inside the object are dropped too.

The object is not held by a table: only the approach directions say it stands on one.
Finger-finger and finger-palm collisions are not modelled.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import trimesh
from scipy.optimize import nnls

from zoo.geometry.occupancy import OccupancyOracle
from zoo.systems.shape_from_grasp.hand import N_FINGERS, N_JOINTS, HandModel, config_from_pose

DEFAULT_MIN_QUALITY = 10.0
#: free-space points keep this distance from the surface (cube units): the links that stopped
#: on it touch it, and a point on a touching link is a contact, not free space
FREE_CLEARANCE = 0.01
#: joint positions sampled along each joint's closing path for the swept points
SWEEP_STEPS = 4
#: where along each link its sample points lie (0: the joint, 1: the next joint or the tip)
LINK_FRACS = np.linspace(0.0, 1.0, 6)


@dataclass
class Grasp:
    """One simulated grasp; all coordinates in the object's (world) frame.

    Attributes
    ----------
    contacts : numpy.ndarray
        Shape (K, 3), float32 surface points touched by finger links, 1 <= K <= max_contacts.
    normals : numpy.ndarray
        Shape (K, 3), float32 outward unit surface normals at the contacts.
    contact_finger : numpy.ndarray
        Shape (K,), int8 finger (0..3) of each contact.
    fingertip_pos : numpy.ndarray
        Shape (4, 3), float32.
    fingertip_rot : numpy.ndarray
        Shape (4, 3, 3), float32 distal link frames (columns; z along the distal link).
    base_pose : numpy.ndarray
        Shape (4, 4), float32 world <- hand.
    hand_config : numpy.ndarray
        Shape (18,), float32; ``HandModel().forward_kinematics(hand_config)`` reproduces
        ``fingertip_pos``, ``fingertip_rot`` and ``base_pose``.
    quality : float
        Score of the module docstring, higher is better.
    free_points : numpy.ndarray
        Shape (F, 3), float32 points the finger links swept through while closing without
        touching, in the cube, outside the object and at least ``FREE_CLEARANCE`` from its
        surface; (0, 3) unless asked for.
    """

    contacts: np.ndarray
    normals: np.ndarray
    contact_finger: np.ndarray
    fingertip_pos: np.ndarray
    fingertip_rot: np.ndarray
    base_pose: np.ndarray
    hand_config: np.ndarray
    quality: float
    free_points: np.ndarray = field(default_factory=lambda: np.zeros((0, 3), np.float32))


def grasp_quality(normals: np.ndarray, contact_finger: np.ndarray) -> float:
    """Force-balance score ``n_fingers + 10 * (1 - d)`` of the module docstring.

    Parameters
    ----------
    normals : numpy.ndarray
        Shape (K, 3), outward unit normals at the contacts.
    contact_finger : numpy.ndarray
        Shape (K,), finger index of each contact.

    Returns
    -------
    float
        In [0, 14] for four fingers; 0 without contacts.
    """
    normals = np.asarray(normals, dtype=np.float64).reshape(-1, 3)
    fingers = np.unique(contact_finger)
    if len(fingers) == 0:
        return 0.0
    if len(fingers) < 2:
        return float(len(fingers))
    means = np.stack([normals[contact_finger == f].mean(axis=0) for f in fingers])
    means /= np.maximum(np.linalg.norm(means, axis=1, keepdims=True), 1e-12)
    return float(len(fingers) + 10.0 * (1.0 - _hull_distance(means)))


def _hull_distance(vectors: np.ndarray) -> float:
    """Distance from the origin to the convex hull of the rows of ``vectors`` (m, 3)."""
    weight = 1e3  # enforces sum(w) = 1 in the least-squares problem
    a = np.vstack([vectors.T, weight * np.ones(len(vectors))])
    b = np.array([0.0, 0.0, 0.0, weight])
    w, _ = nnls(a, b)
    w /= max(w.sum(), 1e-12)
    return float(min(np.linalg.norm(vectors.T @ w), 1.0))


def approach_axes(z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit axes ``x0, y0`` (n, 3) across approach directions ``z`` (n, 3), the hand's x and y
    at roll 0 (``x0`` horizontal unless the approach is near vertical)."""
    helper = np.where(np.abs(z[:, 2:3]) < 0.9, [[0.0, 0.0, 1.0]], [[1.0, 0.0, 0.0]])
    x0 = np.cross(helper, z)
    x0 /= np.linalg.norm(x0, axis=1, keepdims=True)
    return x0, np.cross(z, x0)


def hand_rotations(z: np.ndarray, roll: np.ndarray) -> np.ndarray:
    """Base rotations (n, 3, 3), world <- hand, of hands approaching along ``z`` (n, 3) (their z
    column) turned by ``roll`` (n,) radians about it from :func:`approach_axes`."""
    x0, y0 = approach_axes(z)
    roll = np.asarray(roll, dtype=np.float64).reshape(-1, 1)
    x = np.cos(roll) * x0 + np.sin(roll) * y0
    return np.stack([x, np.cross(z, x), z], axis=2)


def finger_chains(
    hand: HandModel, rot: np.ndarray, pos: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """World frames (B, 4, 3, 3) and origins (B, 4, 3) of every finger of hands with base
    rotations (B, 3, 3) and palm centres (B, 3)."""
    frames = np.einsum("bij,fjk->bfik", rot, hand.finger_rotations)
    origins = np.einsum("bij,fj->bfi", rot, hand.finger_origins) + pos[:, None]
    return frames, origins


def chain_points(
    hand: HandModel, frames: np.ndarray, origins: np.ndarray, q: np.ndarray
) -> np.ndarray:
    """Chain points (C, ..., 4, 3) for chain frames (C, 3, 3), origins (C, 3), q (C, ..., 3)."""
    local, _ = hand.finger_chain(q)
    flat = local.reshape(len(frames), -1, 3)
    world = np.einsum("cij,cpj->cpi", frames, flat) + origins[:, None]
    return world.reshape(local.shape)


def link_samples(pts: np.ndarray, fracs: np.ndarray = LINK_FRACS) -> np.ndarray:
    """Points at ``fracs`` along each link of chain points (..., 4, 3): (..., 3 * len(fracs), 3)."""
    a, b = pts[..., :3, None, :], pts[..., 1:, None, :]
    samples = a + (b - a) * np.asarray(fracs)[:, None]
    return samples.reshape(pts.shape[:-2] + (-1, 3))


def closing_sweep(
    hand: HandModel,
    frames: np.ndarray,
    origins: np.ndarray,
    q_open: np.ndarray,
    q_closed: np.ndarray,
    fracs: np.ndarray = LINK_FRACS,
) -> np.ndarray:
    """Points (C, n, 3) along every link of chains (frames (C, 3, 3), origins (C, 3)) while
    they close from ``q_open`` to ``q_closed`` (C, 3) as the simulator closes them: joint 0
    first with the others open, then joint 1, then joint 2, each at ``SWEEP_STEPS + 1``
    positions of its path."""
    t = np.linspace(0.0, 1.0, SWEEP_STEPS + 1)
    configs = []
    for j in range(N_JOINTS):
        q = np.repeat(q_open[:, None], len(t), axis=1)
        q[..., :j] = q_closed[:, None, :j]
        q[..., j] = q_open[:, None, j] + t * (q_closed[:, None, j] - q_open[:, None, j])
        configs.append(q)
    q = np.concatenate(configs, axis=1)  # (C, 3 * (steps + 1), 3)
    pts = chain_points(hand, frames, origins, q)  # (C, m, 4, 3)
    return link_samples(pts, fracs).reshape(len(frames), -1, 3)


class _Simulator:
    """Batched approach-and-close for one mesh; see the module docstring."""

    def __init__(
        self,
        mesh: trimesh.Trimesh,
        oracle: OccupancyOracle,
        hand: HandModel,
        step: float,
        n_bisect: int,
        pad_reach: float,
    ) -> None:
        self.oracle = oracle
        self.hand = hand
        self.step = step
        self.n_bisect = n_bisect
        self.pad_reach = pad_reach
        self.centre = mesh.bounds.mean(axis=0)
        self.extents = mesh.extents
        self.lengths = np.asarray(hand.link_lengths)
        self.lower = np.asarray(hand.joint_lower)
        self.upper = np.asarray(hand.joint_upper)
        # palm probes: a grid, and its rim densely (an object edge may cross the rim anywhere)
        rim = hand.palm_points(65)
        half = np.asarray(hand.palm_size) / 2
        rim = rim[np.any(np.isclose(np.abs(rim[:, :2]), half), axis=1)]
        self.palm = np.concatenate([hand.palm_points(9), rim])
        self.link_fracs = LINK_FRACS
        self.roll_slack = 0.1
        verts = np.asarray(mesh.vertices)
        self.all_vertices = verts
        self.low, self.high = verts.min(axis=0), verts.max(axis=0)
        self.vertices = verts[:: max(1, len(verts) // 400)]

    # ---------------------------------------------------------------- geometry helpers

    def chains(self, rot: np.ndarray, pos: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World frames (B, 4, 3, 3) and origins (B, 4, 3) of every finger."""
        return finger_chains(self.hand, rot, pos)

    def points(self, frames: np.ndarray, origins: np.ndarray, q: np.ndarray) -> np.ndarray:
        """Chain points (C, ..., 4, 3) for chain frames (C, 3, 3), origins (C, 3), q (C, ..., 3)."""
        return chain_points(self.hand, frames, origins, q)

    def cast_links(self, pts: np.ndarray, first: int):
        """Ray casts along links ``first..2`` of chain points (..., 4, 3).

        Returns t (..., n), normals (..., n, 3), starts (..., n, 3), dirs (..., n, 3).
        """
        starts = pts[..., first:3, :]
        dirs = (pts[..., first + 1 : 4, :] - starts) / self.lengths[first:, None]
        t, normals = self.oracle.cast_rays(starts.reshape(-1, 3), dirs.reshape(-1, 3))
        shape = starts.shape[:-1]
        return t.reshape(shape), normals.reshape(shape + (3,)), starts, dirs

    def collides(self, pts: np.ndarray, first: int) -> np.ndarray:
        t = self.cast_links(pts, first)[0]
        return np.any(t < self.lengths[first:], axis=-1)

    def link_samples(self, pts: np.ndarray) -> np.ndarray:
        """Points along each link, shape (..., 3 * len(link_fracs), 3)."""
        return link_samples(pts, self.link_fracs)

    def sweep(
        self, frames: np.ndarray, origins: np.ndarray, q_open: np.ndarray, q_closed: np.ndarray
    ) -> np.ndarray:
        """Points (C, n, 3) along every link of chains (C) closing from ``q_open`` to
        ``q_closed`` (:func:`closing_sweep`)."""
        return closing_sweep(self.hand, frames, origins, q_open, q_closed, self.link_fracs)

    def free_space(self, swept: np.ndarray, n_free: int) -> list[np.ndarray]:
        """Of each hand's swept points (B, n, 3), at most ``n_free`` (farthest point sampling,
        no random numbers) of those in the cube [-0.5, 0.5]^3 (outside it all is empty anyway),
        outside the object and ``FREE_CLEARANCE`` from it."""
        flat = swept.reshape(-1, 3)
        free = np.all(np.abs(flat) <= 0.5, axis=1)
        # a point beyond the mesh's bounds by twice the clearance is farther than the clearance
        # from it: the distance query, the costly one, runs on the points near the bounds only
        near = free & np.all((flat >= self.low - 2 * FREE_CLEARANCE)
                             & (flat <= self.high + 2 * FREE_CLEARANCE), axis=1)  # fmt: skip
        near_idx = np.flatnonzero(near)
        free[near_idx] = self.oracle.distance(flat[near_idx]) > FREE_CLEARANCE
        free_idx = np.flatnonzero(free)
        free[free_idx] = ~self.oracle.contains(flat[free_idx])
        free = free.reshape(swept.shape[:2])
        return [farthest_points(swept[b][free[b]], n_free) for b in range(len(swept))]

    # ---------------------------------------------------------------- the simulation

    def approach(self, rng: np.random.Generator, n: int):
        """Sample n approaches; return base rotations, positions, open joint angles, valid."""
        aim = self.centre + rng.uniform(-0.3, 0.3, size=(n, 3)) * self.extents
        up = rng.uniform(0.0, 1.0, size=n)
        azimuth = rng.uniform(0.0, 2 * np.pi, size=n)
        side = np.sqrt(1 - up**2)
        z = -np.stack([side * np.cos(azimuth), side * np.sin(azimuth), up], axis=1)
        x0, y0 = approach_axes(z)
        rot = hand_rotations(z, self.pick_roll(rng, x0, y0))

        q = np.empty((n, N_FINGERS, N_JOINTS))
        q[..., 0] = -rng.uniform(0.2, 1.3, size=(n, 1)) + rng.uniform(-0.1, 0.1, (n, N_FINGERS))
        q[..., 1:] = rng.uniform(0.0, 0.4, size=(n, N_FINGERS, 2))
        q = np.clip(q, self.lower, self.upper)

        start = aim - 1.5 * z
        travel = self.free_travel(rot, start, q) - rng.uniform(0.002, 0.03, size=n)
        valid = np.isfinite(travel) & (travel > 0)
        pos = start + np.where(valid, travel, 0.0)[:, None] * rot[:, :, 2]
        return rot, pos, q, valid

    def free_travel(self, rot: np.ndarray, start: np.ndarray, q: np.ndarray) -> np.ndarray:
        """How far (n,) each open hand (rotations (n, 3, 3), palm centres (n, 3), joint angles
        (n, 4, 3)) may move along its approach (z) before a palm or finger point touches."""
        n = len(rot)
        z = rot[:, :, 2]
        frames, origins = self.chains(rot, start)
        pts = self.points(frames.reshape(-1, 3, 3), origins.reshape(-1, 3), q.reshape(-1, 3))
        fingers = self.link_samples(pts).reshape(n, -1, 3)
        palm = np.einsum("bij,pj->bpi", rot, self.palm) + start[:, None]
        probe = np.concatenate([palm, fingers], axis=1)
        dirs = np.broadcast_to(z[:, None], probe.shape)
        t, _ = self.oracle.cast_rays(probe.reshape(-1, 3), dirs.reshape(-1, 3))
        return np.minimum(t.reshape(n, -1).min(axis=1), self.palm_travel(rot, start))

    def palm_travel(self, rot: np.ndarray, start: np.ndarray) -> np.ndarray:
        """How far (n,) each palm may move along its z before a mesh vertex reaches it.

        Rays from palm points miss object corners that fall between them. A moving rectangle
        first meets a polyhedron either at an object vertex over the rectangle (found here,
        exactly) or with its rim (probed densely by rays).
        """
        local = (
            np.einsum("bji,vj->bvi", rot, self.all_vertices)
            - np.einsum("bji,bj->bi", rot, start)[:, None]
        )
        half = np.asarray(self.hand.palm_size) / 2
        over = np.all(np.abs(local[..., :2]) <= half, axis=-1) & (local[..., 2] >= 0)
        return np.where(over, local[..., 2], np.inf).min(axis=1)

    def pick_roll(self, rng: np.random.Generator, x0: np.ndarray, y0: np.ndarray) -> np.ndarray:
        """Random rolls (n,) about the approach, favouring a narrow object across the grip.

        The thumb closes against the other fingers along the hand's y axis; among 12 rolls
        (plus jitter) one is drawn whose object width along that axis is within
        ``roll_slack`` of the narrowest.
        """
        n = len(x0)
        rolls = rng.uniform(0, np.pi / 12, size=(n, 1)) + np.arange(12) * np.pi / 12
        ys = -np.sin(rolls)[..., None] * x0[:, None] + np.cos(rolls)[..., None] * y0[:, None]
        proj = np.einsum("nri,vi->nrv", ys, self.vertices)
        width = proj.max(axis=-1) - proj.min(axis=-1)  # (n, 12)
        ok = width <= width.min(axis=1, keepdims=True) + self.roll_slack
        choice = np.argmax(ok * rng.random(ok.shape), axis=1)
        return rolls[np.arange(n), choice] + np.pi * rng.integers(0, 2, size=n)

    def close(self, frames: np.ndarray, origins: np.ndarray, q: np.ndarray) -> list:
        """Close chains (C) joint by joint in place; return touch contacts (chain, point, normal)."""
        contacts = []
        for j in range(N_JOINTS):
            start = q[:, j].copy()
            span = self.upper[j] - start
            k = max(1, int(np.ceil(span.max() / self.step)))
            cand = start[:, None] + span[:, None] * (np.arange(1, k + 1) / k)
            qk = np.repeat(q[:, None], k, axis=1)
            qk[..., j] = cand
            hit = self.collides(self.points(frames, origins, qk), j)  # (C, k)
            touched = hit.any(axis=1)
            q[~touched, j] = self.upper[j]
            idx = np.flatnonzero(touched)
            if len(idx) == 0:
                continue
            first = hit[idx].argmax(axis=1)
            lo = np.where(first > 0, cand[idx, np.maximum(first - 1, 0)], start[idx])
            hi = cand[idx, first]
            f_i, o_i = frames[idx], origins[idx]
            for _ in range(self.n_bisect):
                mid = (lo + hi) / 2
                qm = q[idx].copy()
                qm[:, j] = mid
                c = self.collides(self.points(f_i, o_i, qm), j)
                hi, lo = np.where(c, mid, hi), np.where(c, lo, mid)
            q[idx, j] = lo
            qh = q[idx].copy()
            qh[:, j] = hi
            t, normals, starts, dirs = self.cast_links(self.points(f_i, o_i, qh), j)
            entering = (t < self.lengths[j:]) & (np.einsum("cli,cli->cl", normals, dirs) < 0)
            for c, link in zip(*np.nonzero(entering), strict=True):
                point = starts[c, link] + t[c, link] * dirs[c, link]
                contacts.append((idx[c], point, normals[c, link]))
        return contacts

    def pad_contacts(self, frames: np.ndarray, pts: np.ndarray, q: np.ndarray) -> list:
        """Tactile pad hits (chain, point, normal) near every link of final chains (C)."""
        phi = np.cumsum(q, axis=-1)  # (C, 3)
        local_pad = np.stack([np.cos(phi), np.zeros_like(phi), -np.sin(phi)], axis=-1)
        pad = np.einsum("cij,clj->cli", frames, local_pad)  # (C, 3, 3)
        fracs = np.array([0.25, 0.5, 0.75, 1.0])
        a, b = pts[:, :3, None, :], pts[:, 1:, None, :]
        origins = a + (b - a) * fracs[:, None]  # (C, 3, S, 3)
        dirs = np.broadcast_to(pad[:, :, None], origins.shape)
        t, normals = self.oracle.cast_rays(origins.reshape(-1, 3), dirs.reshape(-1, 3))
        flat_dirs = dirs.reshape(-1, 3)
        ok = (t <= self.pad_reach) & (np.einsum("ni,ni->n", normals, flat_dirs) < 0)
        chain = np.repeat(np.arange(len(q)), 3 * len(fracs))
        hits = origins.reshape(-1, 3) + np.where(ok, t, 0.0)[:, None] * flat_dirs
        return [(chain[i], hits[i], normals[i]) for i in np.flatnonzero(ok)]

    def run(
        self, rng: np.random.Generator, n: int, max_contacts: int, n_free: int = 0
    ) -> list[Grasp]:
        """Simulate n tries; return every grasp with its quality (not yet thresholded)."""
        rot, pos, q, valid = self.approach(rng, n)
        return [g for g in self.grasp_from(rot[valid], pos[valid], q[valid], max_contacts, n_free)
                if g is not None and len(g.contacts)]  # fmt: skip

    def grasp_from(
        self, rot: np.ndarray, pos: np.ndarray, q: np.ndarray, max_contacts: int, n_free: int
    ) -> list[Grasp | None]:
        """Close hands placed at rotations (B, 3, 3), palm centres (B, 3), open joint angles
        (B, 4, 3): one entry per hand, ``None`` where its open fingers already cut the object
        or its closed hand reaches into it; a grasp may hold no contact (nothing touched)."""
        out: list[Grasp | None] = [None] * len(rot)
        if len(rot) == 0:
            return out
        frames, origins = self.chains(rot, pos)
        frames, origins, qc = frames.reshape(-1, 3, 3), origins.reshape(-1, 3), q.reshape(-1, 3)
        free = ~self.collides(self.points(frames, origins, qc), 0).reshape(len(rot), N_FINGERS)
        keep = np.flatnonzero(free.all(axis=1))
        if len(keep) == 0:
            return out
        rot, pos = rot[keep], pos[keep]
        frames = frames.reshape(-1, N_FINGERS, 3, 3)[keep].reshape(-1, 3, 3)
        origins = origins.reshape(-1, N_FINGERS, 3)[keep].reshape(-1, 3)
        qc = qc.reshape(-1, N_FINGERS, 3)[keep].reshape(-1, 3)
        q_open = qc.copy()

        found = self.close(frames, origins, qc)
        pts = self.points(frames, origins, qc)
        found += self.pad_contacts(frames, pts, qc)

        # the final hand must not reach into the object
        samples = self.link_samples(pts).reshape(len(rot), -1, 3)
        palm = np.einsum("bij,pj->bpi", rot, self.palm) + pos[:, None]
        probe = np.concatenate([palm, samples], axis=1)
        inside = self.oracle.contains(probe.reshape(-1, 3)).reshape(len(rot), -1).any(axis=1)

        chain = np.array([f[0] for f in found], dtype=np.int64)
        all_points = np.array([f[1] for f in found]).reshape(-1, 3)
        all_normals = np.array([f[2] for f in found]).reshape(-1, 3)
        free_points = [np.zeros((0, 3))] * len(rot)
        if n_free > 0:  # of the hands kept (those that do not reach into the object)
            swept = self.sweep(frames, origins, q_open, qc).reshape(len(rot), -1, 3)
            outside = np.flatnonzero(~inside)
            for b, points in zip(outside, self.free_space(swept[outside], n_free), strict=True):
                free_points[b] = points
        for b in range(len(rot)):
            if inside[b]:
                continue
            mine = np.flatnonzero(chain // N_FINGERS == b)
            finger = (chain[mine] % N_FINGERS).astype(np.int8)
            points, normals = all_points[mine], all_normals[mine]
            keep_idx = _spread(points, finger, max_contacts)
            base = np.eye(4)
            base[:3, :3], base[:3, 3] = rot[b], pos[b]
            out[keep[b]] = _make_grasp(
                self.hand,
                points[keep_idx],
                normals[keep_idx],
                finger[keep_idx],
                config_from_pose(base, qc.reshape(-1, N_FINGERS, 3)[b]),
                free_points[b],
            )
        return out


def farthest_points(points: np.ndarray, n: int) -> np.ndarray:
    """At most ``n`` of ``points`` (m, 3) spread by farthest point sampling (open3d's, from the
    first point: no random numbers), float32 (min(n, m), 3)."""
    import open3d as o3d

    points = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    if len(points) <= n:
        return points.astype(np.float32)
    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points))
    return np.asarray(cloud.farthest_point_down_sample(n).points, dtype=np.float32)


def _spread(points: np.ndarray, finger: np.ndarray, k: int, min_gap: float = 2e-3) -> np.ndarray:
    """Indices of at most k points: the first of each finger, then farthest-point sampling.

    Points closer than ``min_gap`` to a chosen one are dropped as duplicates.
    """
    if len(points) == 0:
        return np.zeros(0, dtype=np.int64)
    _, firsts = np.unique(finger, return_index=True)
    chosen = list(np.sort(firsts)[:k])
    dist = np.min(np.linalg.norm(points[:, None] - points[chosen][None], axis=-1), axis=1)
    while len(chosen) < k:
        i = int(np.argmax(dist))
        if dist[i] < min_gap:
            break
        chosen.append(i)
        dist = np.minimum(dist, np.linalg.norm(points - points[i], axis=1))
    return np.asarray(chosen)


def _make_grasp(
    hand: HandModel,
    contacts: np.ndarray,
    normals: np.ndarray,
    finger: np.ndarray,
    config: np.ndarray,
    free_points: np.ndarray | None = None,
) -> Grasp:
    config32 = config.astype(np.float32)
    pose = hand.forward_kinematics(config32)
    return Grasp(
        contacts=contacts.astype(np.float32),
        normals=normals.astype(np.float32),
        contact_finger=finger.astype(np.int8),
        fingertip_pos=pose.fingertip_pos.astype(np.float32),
        fingertip_rot=pose.fingertip_rot.astype(np.float32),
        base_pose=pose.base_pose.astype(np.float32),
        hand_config=config32,
        quality=grasp_quality(normals, finger),
        free_points=np.zeros((0, 3), np.float32)
        if free_points is None
        else np.asarray(free_points, np.float32).reshape(-1, 3),
    )


def simulate_grasps(
    mesh: trimesh.Trimesh,
    oracle: OccupancyOracle,
    rng: np.random.Generator,
    n_grasps: int,
    hand: HandModel | None = None,
    max_contacts: int = 16,
    min_quality: float = DEFAULT_MIN_QUALITY,
    max_tries: int = 96,
    batch_size: int = 16,
    step: float = 0.03,
    pad_reach: float = 0.01,
    n_free: int = 0,
) -> list[Grasp]:
    """Simulate grasps of one object and keep those of quality >= ``min_quality``.

    Parameters
    ----------
    mesh : trimesh.Trimesh
        Watertight object, inside [-0.5, 0.5]^3, standing on its lowest z.
    oracle : OccupancyOracle
        Oracle of ``mesh``.
    rng : numpy.random.Generator
        Source of all randomness: the same generator state gives the same grasps.
    n_grasps : int
        Grasps wanted; the result may hold fewer when ``max_tries`` run out.
    hand : HandModel, optional
        Defaults to ``HandModel()``.
    max_contacts : int
        Cap on contacts per grasp (K).
    min_quality : float
        Threshold on :func:`grasp_quality` (module docstring).
    max_tries : int
        Approaches simulated at most, in batches of ``batch_size``.
    batch_size : int
        Approaches simulated together (vectorised ray casts).
    step : float
        Largest joint step while closing, radians (a finger tip moves ~0.25 * step).
    pad_reach : float
        How far from a link a pad ray may meet the surface and count as a contact.
    n_free : int
        Free-space points kept per grasp (``Grasp.free_points``; 0: none). They draw no random
        numbers, so the grasps are the same with and without them.

    Returns
    -------
    list of Grasp
        At most ``n_grasps``, in the order they were found.
    """
    if n_grasps < 0 or max_contacts < 1 or max_tries < 0 or batch_size < 1:
        raise ValueError("need n_grasps >= 0, max_contacts >= 1, max_tries >= 0, batch_size >= 1")
    sim = _Simulator(mesh, oracle, hand or HandModel(), step, n_bisect=6, pad_reach=pad_reach)
    out: list[Grasp] = []
    tries = 0
    while len(out) < n_grasps and tries < max_tries:
        n = min(batch_size, max_tries - tries)
        tries += n
        for grasp in sim.run(rng, n, max_contacts, n_free):
            if grasp.quality >= min_quality and len(out) < n_grasps:
                out.append(grasp)
    return out


def execute_touch(
    mesh: trimesh.Trimesh,
    oracle: OccupancyOracle,
    rotation: np.ndarray,
    position: np.ndarray,
    joints: np.ndarray,
    hand: HandModel | None = None,
    max_contacts: int = 16,
    n_free: int = 0,
    gap: float = 0.01,
) -> Grasp | None:
    """One planned touch on the true shape: a guarded move, then closing.

    The open hand (``joints`` (4, 3)) comes from 1 cube unit behind the planned pose
    (``rotation`` (3, 3), palm centre ``position`` (3,)) along its approach (z), and stops at
    the planned pose or ``gap`` before its palm or a finger would touch, whichever is first;
    there the fingers close as in :func:`simulate_grasps`. Nothing of the shape goes into the
    plan: only the execution meets it.

    Returns:
        The grasp, its contacts possibly empty (the fingers closed on nothing: all of the swept
        region is free space), or ``None`` when the fingers cannot close from where the hand
        stopped (they already cut the object, or the closed hand reaches into it).
    """
    sim = _Simulator(mesh, oracle, hand or HandModel(), 0.03, n_bisect=6, pad_reach=0.01)
    rot = np.asarray(rotation, dtype=np.float64)[None]
    q = np.asarray(joints, dtype=np.float64).reshape(1, N_FINGERS, N_JOINTS)
    z = rot[:, :, 2]
    start = np.asarray(position, dtype=np.float64)[None] - z
    travel = np.minimum(sim.free_travel(rot, start, q) - gap, 1.0)
    if not travel[0] > 0:
        return None
    return sim.grasp_from(rot, start + travel[:, None] * z, q, max_contacts, n_free)[0]

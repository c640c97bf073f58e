"""A simple four-finger kinematic hand, DLR-Hand-II-like, at the scale of the unit cube.

Default size: palm 0.3 x 0.3, links 0.15, 0.12, 0.10 (a finger of 0.37), thumb and fingers
0.3 apart at their bases. Against shapes normalised to a longest side of 0.9 that is about a
DLR-Hand-II against a 20-30 cm ShapeNet bottle or mug; a hand with a 0.25 palm and 0.08-0.1
links grasped too few normalised shapes (most cans, jars and boxes were wider than its grip).

Conventions
-----------
Hand frame (the base transform maps it to the world):

- origin at the palm centre; the palm is a ``palm_size[0]`` x ``palm_size[1]`` rectangle in
  the hand's x-y plane;
- +z is the palm normal and the approach direction: the palm faces +z, and straight fingers
  (all joint angles 0) point along +z;
- fingers 0, 1, 2 stand in a row along x on the +y edge of the palm, finger 3 (the thumb) on
  the -y edge, opposite finger 1.

Each finger is a planar chain of three links and three flexion joints, all about the same axis:
joint 0 at the palm (proximal), joint 1 between link 0 and link 1 (middle), joint 2 between
link 1 and link 2 (distal). A positive angle bends the finger towards the palm's centre line
(fingers 0-2 towards -y, the thumb towards +y); a negative joint-0 angle spreads it outwards.

Finger f's frame is the hand frame moved to its base and turned about z by
``finger_yaws[f]``, so that its +x points inwards and its +y is the joint axis. Link k's frame
is the finger frame turned about its y axis by ``q0 + ... + qk``: its z axis runs along the link
(towards the tip), its x axis is the pad direction (where the link moves when it closes) and
its y axis is the joint axis.

The 18-number configuration is ``[0:3]`` base position (world), ``[3:6]`` base orientation as a
rotation vector (axis * angle, ``scipy.spatial.transform.Rotation.from_rotvec``), ``[6:18]``
joint angles in radians, finger-major: finger f, joint j at index ``6 + 3 * f + j``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

HAND_CONFIG_DIM = 18
N_FINGERS = 4
N_JOINTS = 3


@dataclass
class HandPose:
    """Forward kinematics of a (batch of) hand configuration(s), all in world coordinates.

    Attributes
    ----------
    base_pose : numpy.ndarray
        Shape (..., 4, 4), the hand base transform, world <- hand.
    joints : numpy.ndarray
        Shape (..., 4, 4, 3): per finger its four points, link 0 start (on the palm), link 0
        end = link 1 start, link 1 end = link 2 start, fingertip.
    fingertip_pos : numpy.ndarray
        Shape (..., 4, 3), equal to ``joints[..., 3, :]``.
    fingertip_rot : numpy.ndarray
        Shape (..., 4, 3, 3), orientation of the distal link frame (columns = x pad direction,
        y joint axis, z along the distal link).
    """

    base_pose: np.ndarray
    joints: np.ndarray
    fingertip_pos: np.ndarray
    fingertip_rot: np.ndarray


def _rot_z(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _rot_y(angle: np.ndarray) -> np.ndarray:
    """Rotations about y, shape (..., 3, 3) for angles of shape (...)."""
    c, s = np.cos(angle), np.sin(angle)
    zero, one = np.zeros_like(c), np.ones_like(c)
    rows = [[c, zero, s], [zero, one, zero], [-s, zero, c]]
    return np.stack([np.stack(r, axis=-1) for r in rows], axis=-2)


@dataclass(frozen=True)
class HandModel:
    """Geometry of the hand; see the module docstring for the frames and joint conventions.

    Parameters
    ----------
    link_lengths : tuple of float
        Lengths of links 0 (proximal), 1 (middle), 2 (distal).
    finger_bases : tuple of (x, y, z)
        Base point of each finger in the hand frame.
    finger_yaws : tuple of float
        Turn about the hand's z axis of each finger frame (radians), chosen so that its +x
        points inwards.
    palm_size : tuple of float
        Palm extent along the hand's x and y axes.
    joint_lower, joint_upper : tuple of float
        Joint limits (radians) of joints 0, 1, 2, shared by all fingers.
    """

    link_lengths: tuple[float, float, float] = (0.15, 0.12, 0.1)
    finger_bases: tuple[tuple[float, float, float], ...] = (
        (-0.1, 0.15, 0.0),
        (0.0, 0.15, 0.0),
        (0.1, 0.15, 0.0),
        (0.0, -0.15, 0.0),
    )
    finger_yaws: tuple[float, ...] = (-np.pi / 2, -np.pi / 2, -np.pi / 2, np.pi / 2)
    palm_size: tuple[float, float] = (0.3, 0.3)
    joint_lower: tuple[float, float, float] = (-1.4, 0.0, 0.0)
    joint_upper: tuple[float, float, float] = (1.4, 1.6, 1.4)

    def __post_init__(self) -> None:
        if len(self.finger_bases) != N_FINGERS or len(self.finger_yaws) != N_FINGERS:
            raise ValueError(f"the hand has {N_FINGERS} fingers: give 4 finger_bases and yaws")
        if len(self.link_lengths) != N_JOINTS or min(self.link_lengths) <= 0:
            raise ValueError(f"give {N_JOINTS} positive link_lengths, got {self.link_lengths}")

    @property
    def finger_rotations(self) -> np.ndarray:
        """Finger frames in the hand frame, shape (4, 3, 3)."""
        return np.stack([_rot_z(y) for y in self.finger_yaws])

    @property
    def finger_origins(self) -> np.ndarray:
        """Finger base points in the hand frame, shape (4, 3)."""
        return np.asarray(self.finger_bases, dtype=np.float64)

    def finger_chain(self, angles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Planar chain of one finger in its own frame.

        Parameters
        ----------
        angles : numpy.ndarray
            Shape (..., 3), joint angles q0, q1, q2.

        Returns
        -------
        points : numpy.ndarray
            Shape (..., 4, 3), the chain's points in the finger frame (first at the origin).
        distal_rot : numpy.ndarray
            Shape (..., 3, 3), the distal link frame in the finger frame.
        """
        angles = np.asarray(angles, dtype=np.float64)
        phi = np.cumsum(angles, axis=-1)
        dirs = np.stack([np.sin(phi), np.zeros_like(phi), np.cos(phi)], axis=-1)
        steps = dirs * np.asarray(self.link_lengths)[:, None]
        zero = np.zeros(angles.shape[:-1] + (1, 3))
        points = np.concatenate([zero, np.cumsum(steps, axis=-2)], axis=-2)
        return points, _rot_y(phi[..., 2])

    def palm_points(self, n: int = 9) -> np.ndarray:
        """A regular n x n grid over the palm rectangle in the hand frame, shape (n*n, 3)."""
        xs = np.linspace(-self.palm_size[0] / 2, self.palm_size[0] / 2, n)
        ys = np.linspace(-self.palm_size[1] / 2, self.palm_size[1] / 2, n)
        gx, gy = np.meshgrid(xs, ys, indexing="ij")
        return np.stack([gx.ravel(), gy.ravel(), np.zeros(n * n)], axis=1)

    def forward_kinematics(self, config: np.ndarray) -> HandPose:
        """World poses of the base, finger joints and fingertips.

        Parameters
        ----------
        config : numpy.ndarray
            Shape (..., 18): position, rotation vector, 12 joint angles (see the module).

        Returns
        -------
        HandPose
            Arrays with the batch shape ``...`` of ``config`` in front.
        """
        config = np.asarray(config, dtype=np.float64)
        if config.shape[-1:] != (HAND_CONFIG_DIM,):
            raise ValueError(
                f"a hand configuration has {HAND_CONFIG_DIM} numbers (position 3, rotation "
                f"vector 3, joint angles 12), got an array of shape {config.shape}"
            )
        batch = config.shape[:-1]
        flat = config.reshape(-1, HAND_CONFIG_DIM)
        rot = Rotation.from_rotvec(flat[:, 3:6]).as_matrix()  # (B, 3, 3)
        pos = flat[:, 0:3]
        base = np.zeros((len(flat), 4, 4))
        base[:, :3, :3] = rot
        base[:, :3, 3] = pos
        base[:, 3, 3] = 1.0
        local, distal = self.finger_chain(flat[:, 6:].reshape(-1, N_FINGERS, N_JOINTS))
        frot = self.finger_rotations  # (4, 3, 3)
        in_hand = np.einsum("fij,bfpj->bfpi", frot, local) + self.finger_origins[None, :, None]
        joints = np.einsum("bij,bfpj->bfpi", rot, in_hand) + pos[:, None, None]
        tip_rot = np.einsum("bij,fjk,bfkl->bfil", rot, frot, distal)
        return HandPose(
            base_pose=base.reshape(batch + (4, 4)),
            joints=joints.reshape(batch + (N_FINGERS, 4, 3)),
            fingertip_pos=joints[:, :, 3].reshape(batch + (N_FINGERS, 3)),
            fingertip_rot=tip_rot.reshape(batch + (N_FINGERS, 3, 3)),
        )


def config_from_pose(base_pose: np.ndarray, joint_angles: np.ndarray) -> np.ndarray:
    """Pack a base transform and joint angles into the 18-number configuration.

    Parameters
    ----------
    base_pose : numpy.ndarray
        Shape (4, 4), world <- hand, with a proper rotation block.
    joint_angles : numpy.ndarray
        Shape (4, 3) or (12,), radians, finger-major.

    Returns
    -------
    numpy.ndarray
        Shape (18,), float64.
    """
    base_pose = np.asarray(base_pose, dtype=np.float64)
    angles = np.asarray(joint_angles, dtype=np.float64).reshape(-1)
    if base_pose.shape != (4, 4):
        raise ValueError(f"base_pose must be a (4, 4) transform, got shape {base_pose.shape}")
    if angles.shape != (N_FINGERS * N_JOINTS,):
        raise ValueError(f"joint_angles must hold 12 angles (4 fingers x 3), got {angles.size}")
    rotvec = Rotation.from_matrix(base_pose[:3, :3]).as_rotvec()
    return np.concatenate([base_pose[:3, 3], rotvec, angles])

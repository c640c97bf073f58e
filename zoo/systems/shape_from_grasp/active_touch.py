"""Choosing the next touch: candidate hand poses, their swept regions, and the policies.

A candidate is an approach direction (from the side to straight from the top, as the grasp
simulator's) and a roll of the hand about it, with the palm centred ``STANDOFF`` from the
cube's centre, facing it, the fingers in the fixed open pose ``OPEN_JOINTS``. Nothing of the
shape enters a candidate: not its centre, not its width. Its *swept region* is where the
fingers would pass closing from there to their joint limits with nothing in the way
(:func:`zoo.systems.shape_from_grasp.grasp_simulation.closing_sweep`), the points inside the cube.

Policies (:func:`choose_touch`):

- ``random``: a candidate not yet taken, uniformly;
- ``active``: the candidate not yet taken whose swept region has the largest mean of
  ``p (1 - p)``, with ``p`` the mean decoded occupancy of the model's samples given the
  touches so far (the paper's Fig. 5 probability map, put to work): the touch that would settle
  most of the model's doubt about where the surface is;
- ``contact``: the candidate not yet taken whose swept region has the largest mean ``p``: the
  touch whose closing fingers the samples expect to meet the most of the object, so that it
  returns the most contacts (a touch that settles doubt in empty space measures little; on
  val it beat ``active`` with a model trained on stored grasps alone, and ties with it on
  one trained on candidate touches too: docs/results/touches.md);
- ``oracle``: the candidate not yet taken of the highest score, the scores computed with the
  true shape (``zoo touches`` scores each by its estimate's IoU): a bound, not a policy a robot
  could run.

The chosen candidate is executed on the true shape by :func:`zoo.geometry.execute_touch`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import torch

from zoo.systems.shape_from_grasp.grasp_simulation import (
    closing_sweep,
    farthest_points,
    finger_chains,
    hand_rotations,
)
from zoo.systems.shape_from_grasp.hand import N_FINGERS, N_JOINTS, HandModel
from zoo.systems.shape_from_grasp.touch_policies import SAMPLED_POLICIES, Policy

#: distance of a candidate's palm centre from the cube's centre (cube units); the fingers (0.37
#: long) then reach past the centre, so a closing hand meets any shape the cube holds
STANDOFF = 0.55
#: every candidate's open joint angles (spread, middle, distal), the same for every finger
OPEN_JOINTS = (-0.6, 0.2, 0.2)
#: swept points kept per candidate (farthest point sampling)
SWEEP_POINTS = 64


@dataclass(frozen=True)
class TouchCandidates:
    """Candidate touches: ``rotations (C, 3, 3)`` (world <- hand; column z the approach),
    palm centres ``positions (C, 3)``, open ``joints (4, 3)`` and the swept regions ``sweeps
    (C, N, 3)`` with ``sweep_mask (C, N)``."""

    rotations: np.ndarray
    positions: np.ndarray
    joints: np.ndarray
    sweeps: np.ndarray
    sweep_mask: np.ndarray

    def __len__(self) -> int:
        return len(self.rotations)

    def pose(self, c: int) -> np.ndarray:
        """Candidate ``c``'s base transform ``(4, 4)``, world <- hand."""
        pose = np.eye(4)
        pose[:3, :3], pose[:3, 3] = self.rotations[c], self.positions[c]
        return pose


def approach_directions(n: int) -> np.ndarray:
    """``n`` unit approach directions ``(n, 3)`` spread over the upper hemisphere's view of the
    object (a Fibonacci spiral: from straight down, -z, to horizontal), pointing at the centre."""
    if n < 1:
        raise ValueError(f"need at least one approach direction, got {n}")
    i = np.arange(n) + 0.5
    up = 1.0 - i / n  # cos of the angle from the vertical: 1 (top) .. ~0 (side)
    azimuth = np.pi * (1 + 5**0.5) * i
    side = np.sqrt(1 - up**2)
    return -np.stack([side * np.cos(azimuth), side * np.sin(azimuth), up], axis=1)


def touch_candidates(
    n_directions: int = 16,
    n_rolls: int = 4,
    hand: HandModel | None = None,
    standoff: float = STANDOFF,
    sweep_points: int = SWEEP_POINTS,
) -> TouchCandidates:
    """``n_directions x n_rolls`` candidates (module docstring), rolls evenly over half a turn."""
    hand = hand or HandModel()
    z = np.repeat(approach_directions(n_directions), n_rolls, axis=0)
    rotations = hand_rotations(z, np.tile(np.arange(n_rolls) * np.pi / n_rolls, n_directions))
    positions = -standoff * z
    joints = np.tile(np.asarray(OPEN_JOINTS, dtype=np.float64), (N_FINGERS, 1))
    frames, origins = finger_chains(hand, rotations, positions)
    C = len(rotations)
    q_open = np.broadcast_to(joints, (C, N_FINGERS, N_JOINTS)).reshape(-1, N_JOINTS)
    q_closed = np.broadcast_to(np.asarray(hand.joint_upper), q_open.shape)
    swept = closing_sweep(hand, frames.reshape(-1, 3, 3), origins.reshape(-1, 3), q_open, q_closed)
    swept = swept.reshape(C, -1, 3)
    sweeps = np.zeros((C, sweep_points, 3), np.float32)
    mask = np.zeros((C, sweep_points), bool)
    for c in range(C):
        inside = swept[c][np.all(np.abs(swept[c]) <= 0.5, axis=1)]
        kept = farthest_points(inside, sweep_points)
        sweeps[c, : len(kept)], mask[c, : len(kept)] = kept, True
    return TouchCandidates(rotations, positions, joints, sweeps, mask)


def doubt_scores(probability: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    """Each candidate's mean ``p (1 - p)`` over its swept points: ``probability (C, N)`` (mean
    occupancy over samples) with ``mask (C, N)`` -> ``(C,)`` (0 for a candidate without points)."""
    return swept_mean(probability * (1 - probability), mask)


def contact_scores(probability: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    """Each candidate's mean ``p`` over its swept points (``probability (C, N)``, ``mask (C,
    N)`` -> ``(C,)``): the fraction of its closing path the samples expect the object to fill."""
    return swept_mean(probability, mask)


def swept_mean(values: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    """The mean of ``values (C, N)`` over each candidate's swept points (``mask (C, N)``)."""
    return (values * mask).sum(dim=1) / mask.sum(dim=1).clamp(min=1)


#: each sampled policy's score of a candidate from the swept points' mean occupancy
SWEPT_SCORES: dict[str, Callable[[torch.Tensor, torch.Tensor], torch.Tensor]] = {
    "active": doubt_scores,
    "contact": contact_scores,
}


def swept_probability(
    decode: Callable[[torch.Tensor, torch.Tensor], torch.Tensor],
    latents: torch.Tensor,
    candidates: TouchCandidates,
) -> torch.Tensor:
    """``p (C, N)``: the mean occupancy of the sampled ``latents (S, D)`` decoded (``decode(points
    (M, 3), z (S, D)) -> logits (S, M)``, e.g. ``OccupancyVAE.decode``) at the candidates' swept
    points."""
    sweeps = torch.from_numpy(candidates.sweeps).to(latents)
    C, N, _ = sweeps.shape
    return torch.sigmoid(decode(sweeps.reshape(-1, 3), latents)).mean(0).view(C, N)


def swept_scores(
    policy: str,
    decode: Callable[[torch.Tensor, torch.Tensor], torch.Tensor],
    latents: torch.Tensor,
    candidates: TouchCandidates,
) -> torch.Tensor:
    """``(C,)``: the sampled ``policy``'s (:data:`SWEPT_SCORES`) score of every candidate, from
    :func:`swept_probability`.

    Raises:
        ValueError: ``policy`` does not score by samples.
    """
    if policy not in SWEPT_SCORES:
        raise ValueError(f"policy must be one of {sorted(SWEPT_SCORES)}, got {policy!r}")
    p = swept_probability(decode, latents, candidates)
    mask = torch.from_numpy(candidates.sweep_mask).to(p.device)
    return SWEPT_SCORES[policy](p, mask)


def choose_touch(
    policy: Policy,
    taken: set[int],
    n_candidates: int,
    rng: np.random.Generator,
    scores: torch.Tensor | None = None,
) -> int:
    """The next candidate under ``policy`` among those not in ``taken``: the highest of
    ``scores (C,)`` (``active`` and ``contact``: :func:`swept_scores`; ``oracle``: scores
    against the true shape; ties to the lower index) or a uniform draw from ``rng``
    (``random``).

    Raises:
        ValueError: every candidate is taken, an unknown policy, or a scored policy without
            scores.
    """
    free = [c for c in range(n_candidates) if c not in taken]
    if not free:
        raise ValueError(f"all {n_candidates} candidates are taken")
    if policy == "random":
        return int(free[rng.integers(len(free))])
    if policy not in (*SAMPLED_POLICIES, "oracle"):
        raise ValueError(f"policy must be active, contact, random or oracle, got {policy!r}")
    if scores is None:
        raise ValueError(f"the {policy} policy needs the candidates' scores")
    s = scores.detach().cpu().double().clone()
    s[list(taken)] = -np.inf
    return int(torch.argmax(s))

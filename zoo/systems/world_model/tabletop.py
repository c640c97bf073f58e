"""A top-down table scene with a planar 3-joint arm, a gripper and coloured blocks: the world
model's robot video, procedurally (its DROID episodes cannot be downloaded here).

The table is the square ``[-1, 1]^2`` (table units, about half a metre each), seen from above;
the arm's base sits at the middle of its near edge, ``(0, -1)``. Three revolute joints ``q``
(radians; joint 1 measured from the table's ``+x`` axis, the others relative to the link
before) carry links of :data:`LINKS`; the gripper at the end points along the last link, its
*grasp point* :data:`GRASP_OFFSET` ahead of the wrist.

Physics, kept to what makes the video depend on the actions:

- **Joints.** Each step adds the commanded joint velocities (radians a step) to ``q``, within
  :data:`JOINT_LIMITS`.
- **Gripper.** Command 1 closes it, 0 opens it; the opening moves towards the command by
  :data:`GRIP_SPEED` a step. An open gripper is raised and passes over the blocks; a closed one
  is lowered onto the table and pushes the blocks it touches (a disk of :data:`PUSH_RADIUS`
  around the grasp point against each block's circumscribed disk), except the one it holds.
- **Grasp.** Closing with the grasp point within :data:`GRASP_RADIUS` of a block's centre picks
  the block up; it then moves and turns with the gripper until the gripper opens.

Scripted policies (:data:`POLICIES`) with noise give the actions: ``reach`` (random waypoints,
gripper open), ``push`` (approach a block from one side with the gripper closed and push it
through) and ``grasp`` (grasp a block, drag it to a random place, release it). The action of a
step is ``(dq1, dq2, dq3, grip)``: three joint velocities and the gripper command.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

LINKS = (0.8, 0.6, 0.22)
BASE = np.array([0.0, -1.0])
GRASP_OFFSET = 0.08
JOINT_LIMITS = ((0.15, np.pi - 0.15), (-2.6, 2.6), (-2.4, 2.4))
OPEN, CLOSED = 0.18, 0.06
GRIP_SPEED = 0.04
PUSH_RADIUS = 0.06
GRASP_RADIUS = 0.07
BLOCK_SIZE = 0.16
MAX_JOINT_SPEED = 0.06
POLICIES = ("reach", "push", "grasp")

#: block colours of the training and val episodes (RGB in [0, 1])
TRAIN_COLOURS = {
    "red": (0.85, 0.15, 0.15),
    "green": (0.15, 0.65, 0.2),
    "blue": (0.15, 0.3, 0.85),
    "yellow": (0.95, 0.82, 0.1),
}
#: block colours of the held-out episodes only: never seen in training
HELDOUT_COLOURS = {"purple": (0.6, 0.2, 0.8), "cyan": (0.1, 0.8, 0.85)}
COLOURS = {**TRAIN_COLOURS, **HELDOUT_COLOURS}
COLOUR_NAMES = tuple(COLOURS)


@dataclass
class SceneState:
    """The scene at one frame.

    Attributes:
        q: joint angles ``(3,)``.
        opening: the gripper's opening (table units, :data:`CLOSED` to :data:`OPEN`).
        blocks: ``(n, 3)`` block centres ``x, y`` and angles.
        colours: ``(n,)`` indices into :data:`COLOUR_NAMES`.
        held: the block the gripper holds, or -1.
    """

    q: np.ndarray
    opening: float
    blocks: np.ndarray
    colours: np.ndarray
    held: int = -1
    grip_command: float = 0.0

    def copy(self) -> SceneState:
        return SceneState(
            self.q.copy(),
            self.opening,
            self.blocks.copy(),
            self.colours.copy(),
            self.held,
            self.grip_command,
        )

    @property
    def lowered(self) -> bool:
        """Whether the gripper is down on the table (closed or closing)."""
        return self.grip_command > 0.5


def joint_positions(q: np.ndarray) -> np.ndarray:
    """The base, the two elbows and the wrist ``(4, 2)`` of joint angles ``q (3,)``."""
    points = [BASE]
    angle = 0.0
    for qi, length in zip(q, LINKS, strict=True):
        angle += qi
        points.append(points[-1] + length * np.array([np.cos(angle), np.sin(angle)]))
    return np.stack(points)


def gripper_pose(q: np.ndarray) -> tuple[np.ndarray, float]:
    """The grasp point ``(2,)`` and the gripper's heading (radians) of joint angles ``q``."""
    yaw = float(np.sum(q))
    wrist = joint_positions(q)[-1]
    return wrist + GRASP_OFFSET * np.array([np.cos(yaw), np.sin(yaw)]), yaw


def jacobian(q: np.ndarray) -> np.ndarray:
    """``d(grasp x, grasp y, yaw) / dq``, ``(3, 3)``."""
    angles = np.cumsum(q)
    lengths = np.array([*LINKS[:-1], LINKS[-1] + GRASP_OFFSET])
    jac = np.zeros((3, 3))
    for j in range(3):
        jac[0, j] = -np.sum(lengths[j:] * np.sin(angles[j:]))
        jac[1, j] = np.sum(lengths[j:] * np.cos(angles[j:]))
        jac[2, j] = 1.0
    return jac


def wrap(angle: float) -> float:
    """``angle`` in ``[-pi, pi)``."""
    return (angle + np.pi) % (2 * np.pi) - np.pi


def step(state: SceneState, action: np.ndarray) -> SceneState:
    """The scene after one action ``(dq1, dq2, dq3, grip)`` (module docstring)."""
    new = state.copy()
    before, yaw_before = gripper_pose(state.q)
    dq = np.clip(action[:3], -MAX_JOINT_SPEED, MAX_JOINT_SPEED)
    limits = np.asarray(JOINT_LIMITS)
    new.q = np.clip(state.q + dq, limits[:, 0], limits[:, 1])
    new.grip_command = float(action[3] > 0.5)
    target = CLOSED if new.lowered else OPEN
    new.opening = float(np.clip(target, state.opening - GRIP_SPEED, state.opening + GRIP_SPEED))
    after, yaw_after = gripper_pose(new.q)
    if not new.lowered:
        new.held = -1
    if new.held >= 0:
        block = new.blocks[new.held]
        turn = wrap(yaw_after - yaw_before)
        c, s = np.cos(turn), np.sin(turn)
        offset = block[:2] - before
        block[:2] = after + np.array([c * offset[0] - s * offset[1], s * offset[0] + c * offset[1]])
        block[2] = wrap(block[2] + turn)
    elif new.lowered and state.opening > CLOSED + 1e-6:  # closing: grasp the nearest block
        distances = np.linalg.norm(new.blocks[:, :2] - after, axis=1)
        nearest = int(np.argmin(distances))
        if distances[nearest] < GRASP_RADIUS:
            new.held = nearest
    if new.lowered:
        _push(new, after)
    _separate(new)
    new.blocks[:, :2] = np.clip(new.blocks[:, :2], -0.95, 0.95)
    return new


def _push(state: SceneState, pusher: np.ndarray) -> None:
    """Move every block the lowered gripper overlaps out of it (its centre away from the
    grasp point), but the one held."""
    reach = PUSH_RADIUS + BLOCK_SIZE / 2
    for i, block in enumerate(state.blocks):
        if i == state.held:
            continue
        away = block[:2] - pusher
        distance = float(np.linalg.norm(away))
        if distance < reach:
            direction = away / distance if distance > 1e-9 else np.array([0.0, 1.0])
            block[:2] = pusher + direction * reach
            block[2] = wrap(block[2] + 0.5 * (reach - distance) * np.sign(direction[0] + 1e-9))


def _separate(state: SceneState) -> None:
    """Push overlapping blocks apart (their circumscribed disks), twice over."""
    for _ in range(2):
        for i in range(len(state.blocks)):
            for j in range(i + 1, len(state.blocks)):
                a, b = state.blocks[i], state.blocks[j]
                gap = b[:2] - a[:2]
                distance = float(np.linalg.norm(gap))
                if distance >= BLOCK_SIZE or distance < 1e-9:
                    continue
                push = (BLOCK_SIZE - distance) / 2 * gap / distance
                if i != state.held:
                    a[:2] -= push if j != state.held else 2 * push
                if j != state.held:
                    b[:2] += push if i != state.held else 2 * push


# -- scripted policies -----------------------------------------------------------------------------


@dataclass
class Waypoint:
    """A target of the gripper: grasp point, heading (``None``: any), gripper command."""

    position: np.ndarray
    yaw: float | None
    grip: float
    hold: int = 0  #: steps to stay once reached (closing, opening)


@dataclass
class ScriptedPolicy:
    """Follows waypoints with a damped least-squares controller, with noise.

    Args:
        waypoints: the targets, in order; when they run out, random reaches follow.
        rng: the episode's generator.
        noise: standard deviation of the joint velocity noise (radians a step).
    """

    waypoints: list[Waypoint]
    rng: np.random.Generator
    noise: float = 0.006
    gain: float = 0.3
    _held_for: int = 0
    _steps_on: int = 0

    def __call__(self, state: SceneState) -> np.ndarray:
        if not self.waypoints:
            self.waypoints.append(Waypoint(random_position(self.rng), None, 0.0))
        target = self.waypoints[0]
        position, yaw = gripper_pose(state.q)
        error = np.zeros(3)
        error[:2] = target.position - position
        if target.yaw is not None:
            error[2] = wrap(target.yaw - yaw) * 0.3
        jac = jacobian(state.q)
        if target.yaw is None:  # position only: a 2x3 system, the arm's null space free
            jac, error = jac[:2], error[:2]
        damped = jac @ jac.T + 0.01 * np.eye(len(jac))
        dq = jac.T @ np.linalg.solve(damped, self.gain * error)
        dq = dq + self.rng.normal(0.0, self.noise, 3)
        dq = np.clip(
            dq, -MAX_JOINT_SPEED, MAX_JOINT_SPEED
        )  # the action recorded is the one applied
        self._steps_on += 1
        reached = np.linalg.norm(error[:2]) < 0.03 and abs(error[-1] if target.yaw else 0) < 0.05
        if reached or self._steps_on > 30:
            self._held_for += 1
            if self._held_for > target.hold:
                self.waypoints.pop(0)
                self._held_for = self._steps_on = 0
        return np.array([*dq, target.grip], dtype=np.float64)


def random_position(rng: np.random.Generator) -> np.ndarray:
    """A reachable grasp point on the table, away from the base."""
    return np.array([rng.uniform(-0.6, 0.6), rng.uniform(-0.45, 0.45)])


def make_policy(kind: str, state: SceneState, rng: np.random.Generator) -> ScriptedPolicy:
    """The waypoints of a ``reach``, ``push`` or ``grasp`` episode in ``state``."""
    if kind not in POLICIES:
        raise ValueError(f"policy must be one of {POLICIES}, got {kind!r}")
    if kind == "reach":
        points = [Waypoint(random_position(rng), None, 0.0) for _ in range(3)]
        return ScriptedPolicy(points, rng)
    block = state.blocks[rng.integers(len(state.blocks))]
    centre = block[:2].copy()
    if kind == "push":
        angle = rng.uniform(0, 2 * np.pi)
        direction = np.array([np.cos(angle), np.sin(angle)])
        start = centre - direction * 0.3
        end = np.clip(centre + direction * 0.3, -0.7, 0.7)
        points = [
            Waypoint(start, None, 0.0),
            Waypoint(start, None, 1.0, hold=2),
            Waypoint(end, None, 1.0),
            Waypoint(end, None, 0.0, hold=1),
        ]
        return ScriptedPolicy(points, rng)
    _, yaw = gripper_pose(state.q)
    # the block's face nearest the gripper's heading, so the fingers close across it
    grasp_yaw = block[2] + np.round(wrap(yaw - block[2]) / (np.pi / 2)) * (np.pi / 2)
    place = random_position(rng)
    points = [
        Waypoint(centre, wrap(grasp_yaw), 0.0),
        Waypoint(centre, None, 1.0, hold=3),
        Waypoint(place, None, 1.0),
        Waypoint(place, None, 0.0, hold=3),
    ]
    return ScriptedPolicy(points, rng)


def initial_state(rng: np.random.Generator, n_blocks: int, colours: np.ndarray) -> SceneState:
    """A random start: the arm folded over the table, ``n_blocks`` non-overlapping blocks."""
    q = np.array([rng.uniform(1.2, 1.9), rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0)])
    blocks: list[np.ndarray] = []
    while len(blocks) < n_blocks:
        candidate = np.array([rng.uniform(-0.55, 0.55), rng.uniform(-0.4, 0.4)])
        if all(np.linalg.norm(candidate - b[:2]) > 1.6 * BLOCK_SIZE for b in blocks):
            blocks.append(np.array([*candidate, rng.uniform(-np.pi / 4, np.pi / 4)]))
    return SceneState(q, OPEN, np.stack(blocks), np.asarray(colours, dtype=np.int64))


@dataclass
class Episode:
    """A simulated episode: ``states[t]`` at frame ``t = 0..T`` and ``actions[t]`` taken from
    frame ``t`` to ``t + 1`` ``(T, 4)``; ``policy`` names the script."""

    states: list[SceneState]
    actions: np.ndarray
    policy: str


def simulate_episode(
    seed: int | tuple[int, ...], steps: int, colour_names: tuple[str, ...], n_blocks: int
) -> Episode:
    """One episode of ``steps`` actions, its random numbers from ``seed``: a random policy of
    :data:`POLICIES`, ``n_blocks`` blocks of colours drawn from ``colour_names``."""
    rng = np.random.default_rng(seed)
    colours = rng.choice([COLOUR_NAMES.index(c) for c in colour_names], n_blocks, replace=False)
    state = initial_state(rng, n_blocks, colours)
    kind = POLICIES[int(rng.integers(len(POLICIES)))]
    policy = make_policy(kind, state, rng)
    states, actions = [state], []
    for _ in range(steps):
        action = policy(state)
        state = step(state, action)
        states.append(state)
        actions.append(action)
    return Episode(states, np.asarray(actions, dtype=np.float32), kind)

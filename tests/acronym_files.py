"""Small ACRONYM grasp files written by the tests, in ACRONYM's layout (zoo.systems.pregrasp.acronym)."""

from __future__ import annotations

from pathlib import Path

import h5py
import numpy as np
import trimesh

from zoo.systems.pregrasp.gripper import ParallelJawGripper, pose_from_axes


def write_acronym(root: Path, name: str, ident: str = "ab" * 8, drop: str | None = None) -> Path:
    """An ACRONYM file (the keys of zoo.systems.pregrasp.acronym) for a box mesh
    ``meshes/<name>.obj`` in millimetres (``scale`` to metres), with 6 grasps: 3 across its narrow x
    faces (flex
    successes) and 3 far away (failures)."""
    scale = 0.002
    (root / "meshes").mkdir(parents=True, exist_ok=True)
    box = trimesh.creation.box(extents=(30.0, 50.0, 60.0))  # 0.06 x 0.1 x 0.12 m at 0.002
    box.apply_translation([100.0, 0.0, 0.0])
    box.export(root / "meshes" / f"{name}.obj")
    metres = np.array([0.2, 0.0, 0.0])  # the box's centre in metres
    unit = ParallelJawGripper.franka()
    good = pose_from_axes(
        np.repeat(metres[None] + [0, 0, 0.06 - 0.02], 3, 0), np.tile([1.0, 0, 0], (3, 1)),
        np.tile([0.0, 0, -1], (3, 1)), unit.pad_depth,
    )  # fmt: skip
    bad = good.copy()
    bad[:, :3, 3] += [1.0, 1.0, 0.0]
    path = root / "grasps" / f"{name}_{ident}_{scale}.h5"
    path.parent.mkdir(parents=True, exist_ok=True)
    with h5py.File(path, "w") as f:
        data = {
            "grasps/transforms": np.concatenate([good, bad]),
            "grasps/qualities/flex/object_in_gripper": np.array([1, 1, 1, 0, 0, 0]),
            "object/file": f"meshes/{name}.obj",
            "object/scale": scale,
        }
        for key, value in data.items():
            if key != drop:
                f[key] = value
    return path


def write_acronym_set(root: Path) -> Path:
    """Four objects (two Mugs, a Bowl, a Can) under ``root``; returns the files' folder."""
    for i, name in enumerate(["Mug", "Mug", "Bowl", "Can"]):
        write_acronym(root, name, ident=f"{i:032x}")
    return root / "grasps"

"""Grasp files: one measured grasp as JSON (or ``.npz`` with the same keys), in the object cube.

Format (all coordinates in the cube [-0.5, 0.5]^3 of docs/DATA.md, z up)::

    {
      "contacts": [[x, y, z], ...],          # K >= 1 contact points on the object's surface
      "normals": [[nx, ny, nz], ...],        # K outward surface normals (normalised on read)
      "fingertips": [[x, y, z], ...],        # optional, 4 fingertip positions
      "hand_config": [18 numbers],           # optional: base position, rotation vector, joints
      "free_points": [[x, y, z], ...]        # optional: where the fingers swept without touching
    }
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

from zoo.errors import UsageError
from zoo.systems.shape_from_grasp.grasp_simulation import Grasp

_TOLERANCE = 1e-4


class GraspFileError(UsageError, ValueError):
    """A grasp file that cannot be used; the message names the file and the problem (a
    ``UsageError``: the command line prints it in one line and exits with status 2)."""


def write_grasp_file(path: str | os.PathLike, grasp: Grasp) -> Path:
    """Write ``grasp`` as JSON; returns the path."""
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    data = {
        "contacts": np.asarray(grasp.contacts, dtype=float).round(6).tolist(),
        "normals": np.asarray(grasp.normals, dtype=float).round(6).tolist(),
        "fingertips": np.asarray(grasp.fingertip_pos, dtype=float).round(6).tolist(),
        "hand_config": np.asarray(grasp.hand_config, dtype=float).round(6).tolist(),
    }
    if len(grasp.free_points):
        data["free_points"] = np.asarray(grasp.free_points, dtype=float).round(6).tolist()
    out.write_text(json.dumps(data, indent=1))
    return out


def read_grasp_file(path: str | os.PathLike) -> dict[str, np.ndarray]:
    """Read and check a grasp file: ``contacts (K, 3)`` and unit ``normals (K, 3)`` float32, and
    ``fingertips (4, 3)`` / ``hand_config (18,)`` / ``free_points (F, 3)`` when present.

    Raises:
        GraspFileError: missing file, unreadable content, no contacts, wrong shapes, NaN or
            infinite values, points outside the cube or zero normals (a ``UsageError``).
    """
    path = Path(path)
    if not path.is_file():
        raise GraspFileError(f"{path}: no such grasp file; check the path")
    try:
        if path.suffix == ".npz":
            with np.load(path, allow_pickle=False) as npz:
                raw = {k: npz[k] for k in npz.files}
        else:
            raw = json.loads(path.read_text())
            if not isinstance(raw, dict):
                raise ValueError("the top level must be an object with 'contacts' and 'normals'")
    except (OSError, ValueError) as exc:
        raise GraspFileError(f"{path}: cannot read the grasp ({exc})") from exc
    out: dict[str, np.ndarray] = {}
    for key, shape in (
        ("contacts", (-1, 3)),
        ("normals", (-1, 3)),
        ("fingertips", (4, 3)),
        ("hand_config", (18,)),
        ("free_points", (-1, 3)),
    ):
        if key not in raw:
            if key in ("contacts", "normals"):
                raise GraspFileError(f"{path}: missing {key!r} (a list of [x, y, z])")
            continue
        try:
            value = np.asarray(raw[key], dtype=np.float32)
        except (TypeError, ValueError) as exc:
            raise GraspFileError(f"{path}: {key!r} is not numeric ({exc})") from exc
        if key == "contacts" and value.size == 0:
            raise GraspFileError(f"{path}: 'contacts' is empty; give at least one contact")
        expected = "x".join("K" if s == -1 else str(s) for s in shape)
        if value.ndim != len(shape) or any(
            s not in (-1, v) for s, v in zip(shape, value.shape, strict=True)
        ):
            raise GraspFileError(f"{path}: {key!r} has shape {value.shape}, expected ({expected})")
        if not np.isfinite(value).all():
            raise GraspFileError(
                f"{path}: {key!r} contains NaN or infinite values; fix or remove those entries"
            )
        out[key] = value
    if len(out["normals"]) != len(out["contacts"]):
        raise GraspFileError(
            f"{path}: {len(out['contacts'])} contacts but {len(out['normals'])} normals"
        )
    # the hand may reach beyond the cube (its fingertips may), the measured points may not
    for key in ("contacts", "free_points"):
        if key in out and np.abs(out[key]).max() > 0.5 + _TOLERANCE:
            raise GraspFileError(
                f"{path}: {key!r} has points outside the cube [-0.5, 0.5]^3; map your measurements "
                "into the object cube first (docs/DATA.md, Frames)"
            )
    norms = np.linalg.norm(out["normals"], axis=1, keepdims=True)
    if (norms < 1e-6).any():
        raise GraspFileError(f"{path}: 'normals' has a zero vector; give outward surface normals")
    out["normals"] = out["normals"] / norms
    return out


def write_val_grasps(datamodule, folder: Path, count: int = 8) -> Path:
    """Grasp 0 of the first ``count`` val shapes as grasp files (docs/DATA.md), for
    ``zoo sample --grasp``."""
    val = datamodule.splits["val"]
    for i in range(min(count, len(val))):
        grasp = val.grasp(i, 0)
        if grasp is not None:
            write_grasp_file(folder / f"val_{i:04d}.json", grasp)
    return folder

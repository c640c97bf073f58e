"""Procedural watertight shapes: a stand-in for the paper's Manifold-repaired ShapeNet meshes.

Four families, all upright (z up, the base at the lowest z), yawed at random about z only and
normalised into the cube [-0.5, 0.5]^3 by :func:`normalize_mesh`:

- ``"revolution"``: bottles with necks, cans, jars, vases (solid) and bowls, mugs (thick-walled
  hollow solids), from random profiles revolved about z.
- ``"box"``: boxes with random aspect ratios, optionally tapered, rounded or chamfered.
- ``"superquadric"``: superellipsoids with random exponents and semi-axes, optionally tapered.
- ``"composite"``: unions of 2-3 parts by manifold booleans: a mug with a handle, a bottle body
  with a neck (and cap), or random stacks of superquadric and box parts.

Every parameter is drawn from a continuous range, so a few thousand random shapes hold no
near-copies of a new one.

Each mesh carries the generator's discrete choices in ``mesh.metadata["parameters"]``
(:data:`PARAMETER_KEYS`): its ``kind`` (``"bottle"``, ``"box"``, ``"mug_with_handle"``, ...) and
the parts and styles that were drawn. Recording them draws no random number, so the shapes are
those of a generator without it; the pre-grasp paper's prompts are made from them
(:mod:`zoo.geometry.prompts`).

Examples
--------
>>> import numpy as np
>>> mesh = make_shape("revolution", np.random.default_rng(0))
>>> bool(mesh.is_watertight and mesh.is_volume)
True
"""

from __future__ import annotations

from collections.abc import Callable
from functools import lru_cache

import numpy as np
import trimesh
from scipy.interpolate import PchipInterpolator
from scipy.spatial.transform import Rotation

FAMILIES: tuple[str, ...] = ("revolution", "box", "superquadric", "composite")

_MAX_ATTEMPTS = 8

#: the keys of ``mesh.metadata["parameters"]``, and what each records
PARAMETER_KEYS: dict[str, str] = {
    "family": "the family (one of FAMILIES)",
    "kind": "the generator's sub-kind: bottle, can, jar, vase, bowl, mug (revolution); box; "
    "superquadric; mug_with_handle, bottle_with_neck, stack (composite)",
    "elliptic": "a body of revolution squashed to an elliptic cross-section",
    "style": "a box's edges: plain, rounded or chamfered",
    "tapered": "narrower towards the top (boxes; superquadrics whose taper shrinks the top by "
    "more than 10%)",
    "roundness": "a superquadric's exponents: boxy (both < 0.6), round (both in 0.6-1.4), "
    "pointed (any > 1.4), else soft",
    "cap": "a bottle_with_neck has a cap",
    "parts": "the number of parts of a stack (2 or 3)",
}


def _record(mesh: trimesh.Trimesh, **parameters: object) -> trimesh.Trimesh:
    """``mesh`` with ``parameters`` merged into ``mesh.metadata["parameters"]``."""
    mesh.metadata.setdefault("parameters", {}).update(parameters)
    return mesh


def normalize_mesh(mesh: trimesh.Trimesh, margin: float = 0.05) -> trimesh.Trimesh:
    """Centre the bounding box at the origin and scale so the longest side is ``1 - 2 * margin``.

    Parameters
    ----------
    mesh : trimesh.Trimesh
        Any mesh with a non-degenerate bounding box; it is not modified.
    margin : float
        Free space left between the mesh and each face of the cube [-0.5, 0.5]^3, in [0, 0.5).

    Returns
    -------
    trimesh.Trimesh
        A new mesh inside [-0.5 + margin, 0.5 - margin]^3 (uniform scale, no rotation).
    """
    centre, factor = normalization(mesh, margin)
    out = mesh.copy()
    out.apply_translation(-centre)
    out.apply_scale(factor)
    return out


def normalization(mesh: trimesh.Trimesh, margin: float = 0.05) -> tuple[np.ndarray, float]:
    """What :func:`normalize_mesh` does to ``mesh``: subtract ``centre (3,)`` (the bounding
    box's), then multiply by ``factor``; so that points given in the mesh's frame (grasps) can
    be moved with it."""
    if not 0.0 <= margin < 0.5:
        raise ValueError(f"margin must lie in [0, 0.5), got {margin}; the shape must fit the cube")
    lo, hi = mesh.bounds
    size = float(np.max(hi - lo))
    if not np.isfinite(size) or size <= 0.0:
        raise ValueError("cannot normalise a mesh with an empty or degenerate bounding box")
    return (lo + hi) / 2.0, (1.0 - 2.0 * margin) / size


def make_shape(family: str, rng: np.random.Generator, margin: float = 0.05) -> trimesh.Trimesh:
    """Draw one random watertight shape of a family.

    Parameters
    ----------
    family : str
        One of :data:`FAMILIES`.
    rng : numpy.random.Generator
        Source of all randomness: the same generator state gives the same shape.
    margin : float
        Passed to :func:`normalize_mesh`.

    Returns
    -------
    trimesh.Trimesh
        Watertight volume, upright (z up), random yaw about z, normalised to the cube.
    """
    if family not in _BUILDERS:
        raise ValueError(f"unknown shape family {family!r}; choose one of {', '.join(FAMILIES)}")
    builder = _BUILDERS[family]
    for _ in range(_MAX_ATTEMPTS):
        mesh = builder(rng)
        if mesh.is_watertight and mesh.is_volume:
            _record(mesh, family=family)
            yaw = trimesh.transformations.rotation_matrix(rng.uniform(0.0, 2.0 * np.pi), [0, 0, 1])
            mesh.apply_transform(yaw)
            return normalize_mesh(mesh, margin)
    raise RuntimeError(
        f"could not build a watertight {family!r} shape in {_MAX_ATTEMPTS} attempts; "
        "this is a bug in zoo.geometry.shapes, please report the generator seed"
    )


# --------------------------------------------------------------------------- revolution


def _revolve(outline: np.ndarray, sections: int) -> trimesh.Trimesh:
    """Revolve a closed (radius, z) outline that starts and ends on the axis; fix orientation."""
    mesh = trimesh.creation.revolve(outline, sections=sections)
    if mesh.volume < 0:
        mesh.invert()
    return mesh


def _smooth_radius(rng: np.random.Generator, z_knots, r_knots, z: np.ndarray) -> np.ndarray:
    """Monotone-cubic radius through knots, times a gentle random ripple; shape (len(z),)."""
    r = PchipInterpolator(np.asarray(z_knots), np.asarray(r_knots))(z)
    amp = rng.uniform(0.0, 0.06)
    freq = rng.uniform(0.5, 3.0)
    phase = rng.uniform(0.0, 2.0 * np.pi)
    span = z[-1] - z[0]
    return r * (1.0 + amp * np.sin(2.0 * np.pi * freq * (z - z[0]) / span + phase))


def _solid_profile(rng: np.random.Generator, z_knots, r_knots, n: int = 40) -> np.ndarray:
    """Outline (n + 2, 2) of a closed solid of revolution: axis, outer wall bottom to top, axis."""
    z = np.linspace(z_knots[0], z_knots[-1], n)
    r = _smooth_radius(rng, z_knots, r_knots, z)
    wall = np.stack([r, z], axis=1)
    return np.concatenate([[[0.0, z[0]]], wall, [[0.0, z[-1]]]])


def _bottle_knots(rng: np.random.Generator) -> tuple[list[float], list[float]]:
    height = 1.0
    body_r = rng.uniform(0.12, 0.38)
    body_h = rng.uniform(0.4, 0.7) * height
    shoulder = rng.uniform(0.06, 0.22) * height
    neck_r = body_r * rng.uniform(0.22, 0.55)
    lip = rng.uniform(0.02, 0.05) * height
    bevel = rng.uniform(0.005, 0.04)
    taper = rng.uniform(-0.15, 0.15)
    z = [0.0, bevel, body_h, body_h + shoulder, height - lip, height - lip / 2, height]
    r = [
        body_r - bevel,
        body_r,
        body_r * (1 + taper),
        neck_r,
        neck_r,
        neck_r * rng.uniform(1.05, 1.25),
        neck_r * rng.uniform(1.0, 1.15),
    ]
    return z, r


def _can_knots(rng: np.random.Generator) -> tuple[list[float], list[float]]:
    # slender (soda) cans or squat (tuna) cans; a can as wide as tall is too big for the hand
    radius = rng.uniform(0.15, 0.42) if rng.random() < 0.75 else rng.uniform(0.8, 1.2)
    scale = min(1.0, radius / 0.3)
    top = radius * rng.uniform(0.8, 1.2)  # tapered like a tumbler, or flared
    bulge = rng.uniform(-0.15, 0.15)
    z_mid = rng.uniform(0.3, 0.7)
    neck = rng.uniform(0.02, 0.15)  # a soda can's necked-in top
    neck_r = rng.uniform(0.8, 1.0)
    b0, b1 = rng.uniform(0.005, 0.05, size=2) * scale
    z = [0.0, b0, z_mid, 1.0 - neck - b1, 1.0 - b1, 1.0]
    r = [
        radius - b0,
        radius,
        (radius + top) / 2 * (1 + bulge),
        top,
        top * neck_r,
        top * neck_r - b1,
    ]
    return z, r


def _jar_knots(rng: np.random.Generator) -> tuple[list[float], list[float]]:
    body_r = rng.uniform(0.2, 0.34)
    base = rng.uniform(0.75, 1.0)
    bulge = rng.uniform(0.95, 1.3)
    body_h = rng.uniform(0.5, 0.75)
    z_bulge = rng.uniform(0.3, 0.6) * body_h
    shoulder = rng.uniform(0.03, 0.12)
    neck_r = body_r * rng.uniform(0.55, 0.9)
    neck_h = rng.uniform(0.03, 0.1)
    lid_r = neck_r * rng.uniform(1.0, 1.2)
    bevel = rng.uniform(0.01, 0.04)
    lid_bevel = rng.uniform(0.005, 0.015)
    z = [0.0, bevel, z_bulge, body_h, body_h + shoulder, body_h + shoulder + neck_h]
    z += [1.0 - lid_bevel, 1.0]
    r = [body_r * base - bevel, body_r * base, body_r * bulge, body_r, neck_r, lid_r, lid_r]
    r += [lid_r - lid_bevel]
    return z, r


def _vase_knots(rng: np.random.Generator) -> tuple[list[float], list[float]]:
    n = int(rng.integers(4, 7))
    z = np.linspace(0.0, 1.0, n)
    r = rng.uniform(0.08, 0.36, size=n)
    return list(z), list(r)


def _hollow_profile(rng: np.random.Generator, kind: str, n: int = 32) -> np.ndarray:
    """Outline of a thick-walled open container (bowl or mug): outer wall up, inner wall down."""
    if kind == "bowl":
        height = rng.uniform(0.25, 0.6)
        r_top = rng.uniform(0.45, 0.7)
        r_bot = r_top * rng.uniform(0.35, 0.7)
        power = rng.uniform(0.4, 1.2)
    else:  # mug
        height = rng.uniform(0.7, 1.3)
        r_top = rng.uniform(0.3, 0.55)
        r_bot = r_top * rng.uniform(0.8, 1.05)
        power = 1.0
    wall = rng.uniform(0.035, 0.08)
    floor = rng.uniform(0.04, 0.1)
    z = np.linspace(0.0, height, n)
    outer = r_bot + (r_top - r_bot) * (z / height) ** power
    z_in = np.linspace(height, floor, n)
    inner = r_bot + (r_top - r_bot) * (z_in / height) ** power - wall
    return np.concatenate(
        [
            [[0.0, 0.0]],
            np.stack([outer, z], axis=1),
            np.stack([inner, z_in], axis=1),
            [[0.0, floor]],
        ]
    )


REVOLUTION_KINDS: tuple[str, ...] = ("bottle", "can", "jar", "vase", "bowl", "mug")


def _revolution(rng: np.random.Generator, kind: str | None = None) -> trimesh.Trimesh:
    """A solid or hollow body of revolution; half of them squashed to an elliptic section."""
    if kind is None:
        kind = REVOLUTION_KINDS[int(rng.integers(len(REVOLUTION_KINDS)))]
    sections = int(rng.integers(40, 64))
    if kind in ("bowl", "mug"):
        mesh = _revolve(_hollow_profile(rng, kind), sections)
    else:
        knots = {"bottle": _bottle_knots, "can": _can_knots, "jar": _jar_knots}
        z, r = knots.get(kind, _vase_knots)(rng)
        mesh = _revolve(_solid_profile(rng, z, r), sections)
    elliptic = bool(rng.random() < 0.5)
    if elliptic:  # flattened bottles and tubs: an elliptic cross-section
        mesh.apply_scale([rng.uniform(0.65, 1.0), 1.0, 1.0])
    return _record(mesh, kind=kind, elliptic=elliptic)


# --------------------------------------------------------------------------- box


@lru_cache(maxsize=4)
def _unit_sphere(subdivisions: int) -> tuple[np.ndarray, np.ndarray]:
    sphere = trimesh.creation.icosphere(subdivisions=subdivisions)
    return np.asarray(sphere.vertices), np.asarray(sphere.faces)


def _box_mesh(
    rng: np.random.Generator, extents: np.ndarray, allow_taper: bool = True
) -> trimesh.Trimesh:
    """Convex box (possibly tapered towards the top, rounded or chamfered), base on z = 0."""
    ex, ey, ez = extents
    style = ("plain", "rounded", "chamfered")[int(rng.integers(3))]
    tapered = bool(allow_taper and rng.random() < 0.35)
    top_scale = rng.uniform(0.6, 1.0) if tapered else 1.0
    sx = np.array([-1.0, 1.0]) * ex / 2
    sy = np.array([-1.0, 1.0]) * ey / 2
    corners = []
    for z, s in ((0.0, 1.0), (ez, top_scale)):
        for x in sx:
            for y in sy:
                corners.append([x * s, y * s, z])
    corners = np.array(corners)
    inward = np.sign(np.array([[0.0, 0.0, ez / 2]]) - corners)
    radius = rng.uniform(0.04, 0.3) * float(np.min(extents)) / 2
    if style == "plain":
        points = corners
    elif style == "rounded":
        sphere, _ = _unit_sphere(1)
        centres = corners + inward * radius
        points = (centres[:, None, :] + radius * sphere[None]).reshape(-1, 3)
    else:
        offsets = np.eye(3)[None] * (inward[:, None, :] * radius)
        points = (corners[:, None, :] + offsets).reshape(-1, 3)
    return _record(trimesh.convex.convex_hull(points), style=style, tapered=tapered)


def _graspable_extents(rng: np.random.Generator, narrow: float = 0.65) -> np.ndarray:
    """Random side lengths (3,), the longest 1, at least one at most ``narrow``.

    A shape as wide as it is long in every direction is too big for the hand to grasp once
    normalised, so one side is always drawn from the narrow range; axes are shuffled.
    """
    sides = np.array(
        [
            1.0,
            np.exp(rng.uniform(np.log(0.15), 0.0)),
            np.exp(rng.uniform(np.log(0.15), np.log(narrow))),
        ]
    )
    return rng.permutation(sides)


def _box(rng: np.random.Generator) -> trimesh.Trimesh:
    extents = _graspable_extents(rng)
    return _record(_box_mesh(rng, extents), kind="box")


# --------------------------------------------------------------------------- superquadric


def _superquadric_mesh(
    axes: np.ndarray, e1: float, e2: float, taper: float = 0.0, subdivisions: int = 4
) -> trimesh.Trimesh:
    """Superellipsoid |x/a|^(2/e2) + |y/b|^(2/e2))^(e2/e1) + |z/c|^(2/e1) = 1, centred.

    The unit icosphere is mapped radially onto the surface (a superellipsoid is star-shaped
    about its centre), so the result keeps the sphere's watertight topology. ``taper`` scales
    x and y linearly with z, by ``1 + taper * z / c``.
    """
    sphere, faces = _unit_sphere(subdivisions)
    a, b, c = axes
    ax, ay, az = np.abs(sphere[:, 0] / a), np.abs(sphere[:, 1] / b), np.abs(sphere[:, 2] / c)
    f = (ax ** (2 / e2) + ay ** (2 / e2)) ** (e2 / e1) + az ** (2 / e1)
    verts = sphere * f[:, None] ** (-e1 / 2)
    if taper:
        verts[:, :2] *= 1.0 + taper * verts[:, 2:3] / c
    return trimesh.Trimesh(verts, faces.copy(), process=False)


def _random_superquadric(rng: np.random.Generator, axes: np.ndarray) -> trimesh.Trimesh:
    e1 = rng.uniform(0.2, 1.8)
    e2 = rng.uniform(0.2, 1.8)
    taper = rng.uniform(-0.5, 0.5) if rng.random() < 0.4 else 0.0
    return _record(
        _superquadric_mesh(axes, e1, e2, taper), roundness=_roundness(e1, e2), tapered=taper < -0.1
    )


def _roundness(e1: float, e2: float) -> str:
    """A superquadric's look from its exponents (``PARAMETER_KEYS["roundness"]``)."""
    if max(e1, e2) < 0.6:
        return "boxy"
    if max(e1, e2) > 1.4:
        return "pointed"
    if min(e1, e2) >= 0.6:
        return "round"
    return "soft"


def _superquadric(rng: np.random.Generator) -> trimesh.Trimesh:
    return _record(_random_superquadric(rng, _graspable_extents(rng) / 2), kind="superquadric")


# --------------------------------------------------------------------------- composite


def _union(parts: list[trimesh.Trimesh]) -> trimesh.Trimesh:
    return trimesh.boolean.union(parts, engine="manifold")


def _mug_with_handle(rng: np.random.Generator) -> trimesh.Trimesh:
    height = rng.uniform(0.7, 1.2)
    r_top = rng.uniform(0.3, 0.5)
    r_bot = r_top * rng.uniform(0.8, 1.05)
    wall = rng.uniform(0.04, 0.08)
    floor = rng.uniform(0.04, 0.1)
    sections = int(rng.integers(40, 64))
    outer = _revolve(np.array([[0, 0], [r_bot, 0], [r_top, height], [0, height]]), sections)
    cavity_top = height + 0.1
    r_in_bot = r_bot + (r_top - r_bot) * floor / height - wall
    r_in_top = r_top + (r_top - r_bot) * 0.1 / height - wall
    cavity = _revolve(
        np.array([[0, floor], [r_in_bot, floor], [r_in_top, cavity_top], [0, cavity_top]]),
        sections,
    )
    tube = rng.uniform(0.025, 0.06)
    major = rng.uniform(0.15, 0.35) * height
    z_mid = rng.uniform(0.45, 0.6) * height
    major = min(major, z_mid - floor - tube, height - z_mid - tube)
    r_mid = (r_bot + r_top) / 2
    handle = trimesh.creation.torus(major, tube, major_sections=32, minor_sections=12)
    handle.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [1, 0, 0]))
    handle.apply_translation([r_mid + major * rng.uniform(0.3, 0.6), 0.0, z_mid])
    body = _union([outer, handle])
    return _record(
        trimesh.boolean.difference([body, cavity], engine="manifold"), kind="mug_with_handle"
    )


def _bottle_with_neck(rng: np.random.Generator) -> trimesh.Trimesh:
    width = rng.uniform(0.25, 0.6, size=2)
    body_h = rng.uniform(0.4, 0.9)
    axes = np.array([width[0] / 2, width[1] / 2, body_h / 2])
    if rng.random() < 0.5:
        body = _superquadric_mesh(axes, rng.uniform(0.2, 1.0), rng.uniform(0.2, 1.2))
        body.apply_translation([0, 0, body_h / 2])
    else:
        body = _box_mesh(rng, 2 * axes, allow_taper=False)
    neck_r = rng.uniform(0.15, 0.45) * float(np.min(width)) / 2
    neck_h = rng.uniform(0.1, 0.35)
    neck = trimesh.creation.cylinder(neck_r, neck_h + 0.1, sections=32)
    neck.apply_translation([0, 0, body_h + neck_h / 2 - 0.05])
    parts = [body, neck]
    has_cap = bool(rng.random() < 0.6)
    if has_cap:
        cap_h = rng.uniform(0.02, 0.06)
        cap = trimesh.creation.cylinder(neck_r * rng.uniform(1.1, 1.4), cap_h, sections=32)
        cap.apply_translation([0, 0, body_h + neck_h - cap_h / 2])
        parts.append(cap)
    return _record(_union(parts), kind="bottle_with_neck", cap=has_cap)


def _random_part(rng: np.random.Generator, size: float) -> trimesh.Trimesh:
    """A centred box or superquadric with semi-axes about ``size``, randomly rotated."""
    axes = size * np.exp(rng.uniform(np.log(0.35), 0.0, size=3))
    if rng.random() < 0.4:
        part = _box_mesh(rng, 2 * axes, allow_taper=False)
        part.apply_translation([0, 0, -axes[2]])
    else:
        part = _random_superquadric(rng, axes)
    rot = np.eye(4)
    rot[:3, :3] = Rotation.random(random_state=rng).as_matrix()
    part.apply_transform(rot)
    return part


def _random_stack(rng: np.random.Generator) -> trimesh.Trimesh:
    base_axes = _graspable_extents(rng) * rng.uniform(0.25, 0.5)
    base = _random_superquadric(rng, base_axes) if rng.random() < 0.6 else None
    if base is None:
        base = _box_mesh(rng, 2 * base_axes)
        base.apply_translation([0, 0, -base_axes[2]])
    parts = [base]
    n_extra = int(rng.integers(1, 3))
    for _ in range(n_extra):
        anchor = parts[-1] if rng.random() < 0.7 else parts[0]
        lo, hi = anchor.bounds
        centre = (lo + hi) / 2
        half = (hi - lo) / 2
        # attach on the top or a side of the anchor, centre kept inside the anchor's box
        where = rng.uniform(-0.6, 0.6, size=3)
        where[2] = rng.uniform(0.2, 0.8) if rng.random() < 0.6 else where[2]
        part = _random_part(rng, float(np.max(half)) * rng.uniform(0.4, 0.9))
        part.apply_translation(centre + where * half)
        parts.append(part)
    return _record(_union(parts), kind="stack", parts=len(parts))


def _composite(rng: np.random.Generator) -> trimesh.Trimesh:
    kind = rng.choice(3, p=[0.3, 0.3, 0.4])
    return (_mug_with_handle, _bottle_with_neck, _random_stack)[int(kind)](rng)


_BUILDERS: dict[str, Callable[[np.random.Generator], trimesh.Trimesh]] = {
    "revolution": _revolution,
    "box": _box,
    "superquadric": _superquadric,
    "composite": _composite,
}

"""Real surface data laid out as one folder of images per material and a CSV of the properties
per location (docs/DATA.md, "Surface images with tactile properties")::

    root/
      properties.csv          material,location,[type,]fRS,cDF,...,fST   (one row a location)
      images/<material>/<angle>.png   (or .jpg): the material seen at <angle> degrees of roll

Every material has one row per location (``1..L``, the same ``L`` for all) with the 15
properties in 0-100, and an image for each of the recipe's ``view_angles``. The optional
``type`` column (constant over a material's rows) lets a recipe hold material types out of
training (``data.heldout_types``). Images are cropped to a centred square and resized.

Everything wrong is a one-line :class:`~zoo.errors.UsageError` naming the file: a missing
column, a value that is not a number or lies outside 0-100, a material without all its
locations, a missing image.
"""

from __future__ import annotations

import csv
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from zoo.errors import UsageError
from zoo.systems.vision_to_touch.materials import PROPERTY_NAMES

CSV_NAME = "properties.csv"
IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg")


def read_property_csv(path: Path) -> tuple[dict[str, np.ndarray], dict[str, str]]:
    """The properties of every material, ``{material: (L, 15) float32}`` with locations in
    order, and each material's type (``""`` without a ``type`` column).

    Raises:
        UsageError: unreadable, a missing column, a bad or out-of-range value, or materials
            with missing, repeated or differing locations (naming the file and line).
    """
    try:
        with open(path, newline="") as f:
            rows = list(csv.DictReader(f))
            columns = rows[0].keys() if rows else []
    except OSError as exc:
        raise UsageError(f"{path}: cannot be read ({exc.strerror})") from exc
    if not rows:
        raise UsageError(f"{path}: no rows; expected a header and one row a location")
    required = ("material", "location", *PROPERTY_NAMES)
    missing = [c for c in required if c not in columns]
    if missing:
        raise UsageError(
            f"{path}: no column {', '.join(missing)} (the columns must be material, location, "
            f"[type,] {', '.join(PROPERTY_NAMES)})"
        )
    by_material: dict[str, dict[int, np.ndarray]] = {}
    types: dict[str, str] = {}
    for line, row in enumerate(rows, start=2):
        material = row["material"].strip()
        try:
            location = int(row["location"])
            values = np.asarray([float(row[p]) for p in PROPERTY_NAMES], dtype=np.float32)
        except (TypeError, ValueError):
            raise UsageError(
                f"{path} line {line}: a location or property is not a number"
            ) from None
        bad = [(p, v) for p, v in zip(PROPERTY_NAMES, values, strict=True) if not 0 <= v <= 100]
        if bad:
            p, v = bad[0]
            raise UsageError(f"{path} line {line}: {p} = {v:g} is outside 0-100")
        if location in by_material.setdefault(material, {}):
            raise UsageError(f"{path} line {line}: location {location} of {material!r} again")
        by_material[material][location] = values
        kind = (row.get("type") or "").strip()
        if types.setdefault(material, kind) != kind:
            raise UsageError(f"{path} line {line}: {material!r} has two types")
    count = max(len(v) for v in by_material.values())
    for material, locations in by_material.items():
        if sorted(locations) != list(range(1, count + 1)):
            raise UsageError(
                f"{path}: material {material!r} has locations {sorted(locations)}; every "
                f"material needs locations 1..{count}"
            )
    return {m: np.stack([v[k] for k in sorted(v)]) for m, v in by_material.items()}, types


def read_image(path: Path, size: int) -> np.ndarray:
    """An image file as ``(3, size, size)`` uint8: centred square crop, bilinear resize."""
    from PIL import Image

    try:
        with Image.open(path) as image:
            rgb = image.convert("RGB")
    except OSError as exc:
        raise UsageError(f"{path}: not a readable image ({exc})") from exc
    w, h = rgb.size
    side = min(w, h)
    box = ((w - side) // 2, (h - side) // 2, (w - side) // 2 + side, (h - side) // 2 + side)
    square = rgb.crop(box).resize((size, size), Image.Resampling.BILINEAR)
    return np.asarray(square, dtype=np.uint8).transpose(2, 0, 1).copy()


def find_view(folder: Path, angle: float) -> Path:
    """The image of ``folder`` taken at ``angle`` degrees (its file name, e.g. ``-45.png``).

    Raises:
        UsageError: none, naming the folder and the angles it has.
    """
    found = {}
    for path in sorted(folder.glob("*")) if folder.is_dir() else []:
        if path.suffix.lower() in IMAGE_SUFFIXES:
            try:
                found[float(path.stem)] = path
            except ValueError:
                continue
    if angle not in found:
        have = ", ".join(f"{a:g}" for a in sorted(found)) or "none"
        raise UsageError(
            f"{folder}: no image at {angle:g} degrees (angles found: {have}); name the files "
            "by their angle (-45.png) or set data.view_angles"
        )
    return found[angle]


def read_surface_folder(
    root: str | Path,
    materials: Sequence[str],
    view_angles: Sequence[float],
    size: int,
    progress: bool = True,
) -> np.ndarray:
    """The images ``(M, V, 3, size, size)`` uint8 of ``materials`` at ``view_angles``."""
    from tqdm.auto import tqdm

    base = Path(root) / "images"
    chosen = tqdm(materials, desc="reading surface images", unit="material", disable=not progress)
    return np.stack(
        [np.stack([read_image(find_view(base / m, a), size) for a in view_angles]) for m in chosen]
    )

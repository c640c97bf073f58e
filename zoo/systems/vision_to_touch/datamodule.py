"""Surface images with tactile properties, ``datamodule/surfaces``: vision to touch's data.

Built in (:mod:`zoo.systems.vision_to_touch.materials`): ``n_materials`` materials of the training
types, split by material into train and val (``val_fraction``), ``n_test`` fresh ones of the same
types as test (as many as val by default), and ``n_heldout`` materials of the ``heldout_types``
(never seen in training) halved into ood_val (materials the held-out split had before test
splits) and ood_test (fresh ones). A material is drawn from its seed ``(seed, pool, index)``, one
pool a split, so none is in two splits. ``best.ckpt`` is chosen on val; ``zoo fit`` reports test
and ood_test. Each is photographed at every
angle of ``view_angles`` (degrees of roll) and measured at 5 locations. Or a user's own data
(``root``: :mod:`zoo.systems.vision_to_touch.surface_folder`, docs/DATA.md).

Stored in zoo's cache (:mod:`zoo.data.cache`) under ``$ZOO_CACHE/data/<data-hash>/``, one
``<split>.npz`` a split:

==========  ======================  ==================================================
key         shape, dtype            meaning
==========  ======================  ==================================================
images      (M, V, 3, S, S) uint8   each material at each of ``view_angles``
properties  (M, L, 15) float32      the 15 properties (0-100) at each location
type        (M,) int16              index into ``meta.json``'s ``types``
==========  ======================  ==================================================

An item is ``image (3, S, S)`` float32 in [0, 1] (the ``view`` angle: -45°, the paper's lowest
viewing point), ``properties (L, 15)``, ``target (15,)`` (the properties averaged over the
locations: what a model estimates), ``type ()`` and ``index ()`` (the material in its split).
The other views serve the angle test (:meth:`SurfaceDataModule.view_images`).
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch.utils.data import Dataset

from zoo.data.cache import (
    CacheWriter,
    folder_fingerprint,
)
from zoo.data.split_data import (
    PreparedDataModule,
    check_test_size,
    check_val_split,
    data_config,
    ood_half_size,
    ood_halves,
)
from zoo.errors import RecipeError, UsageError
from zoo.registry import DATAMODULES
from zoo.systems.vision_to_touch.materials import (
    HELDOUT_TYPES,
    MATERIAL_TYPES,
    PROPERTY_NAMES,
    TRAINING_TYPES,
    ColourMode,
    material_job,
)
from zoo.systems.vision_to_touch.surface_folder import (
    CSV_NAME,
    read_property_csv,
    read_surface_folder,
)

log = logging.getLogger("zoo")

FORMAT_VERSION = 1
KEYS = ("images", "properties", "type")
#: the views, -45° to 45° of roll: the paper's -45° and deviations from it of 1° to 45° for the
#: angle test, and the other side
VIEW_ANGLES = (-45.0, -44.0, -40.0, -35.0, -30.0, -25.0, -20.0, -10.0, 0.0, 15.0, 30.0, 45.0)


class SurfaceSplit:
    """One split's materials in memory (module docstring's arrays)."""

    def __init__(self, arrays: dict[str, np.ndarray]) -> None:
        self.arrays = arrays

    def __len__(self) -> int:
        return len(self.arrays["type"])


class SurfaceDataset(Dataset):
    """The items of one split (module docstring), seen at view ``view`` (an index into the
    stored views)."""

    def __init__(self, split: SurfaceSplit, view: int) -> None:
        self.split = split
        self.view = view

    def __len__(self) -> int:
        return len(self.split)

    def __getitem__(self, key: int | tuple[int, int]) -> dict[str, torch.Tensor]:
        i = key[1] if isinstance(key, tuple) else key  # training keys are (epoch, index)
        a = self.split.arrays
        properties = torch.from_numpy(a["properties"][i])
        return {
            "image": torch.from_numpy(a["images"][i, self.view]).float() / 255,
            "properties": properties,
            "target": properties.mean(0),
            "type": torch.tensor(int(a["type"][i])),
            "index": torch.tensor(i),
        }


@DATAMODULES.register("surfaces")
class SurfaceDataModule(PreparedDataModule):
    """Surface images and their tactile properties (module docstring).

    Args:
        n_materials: built-in materials of the training types (train + val).
        val_fraction: share of them in val.
        n_test: built-in materials of the training types in test (``null``: as many as val;
            never fewer).
        types: material types of train and val
            (``zoo.systems.vision_to_touch.materials.MATERIAL_TYPES``).
        heldout_types: types of the held-out split, never seen in training (``[]``: none).
        n_heldout: built-in materials of the held-out types, half in ood_val, half in ood_test.
        view_angles: angles (degrees of roll) each material is photographed at.
        view: the angle models train and are compared at (one of ``view_angles``).
        image_size: image side in pixels.
        noise: standard deviation of the built-in properties' measurement noise (0-100 units).
        colour: ``by_type`` (each type its own colour, the type readable off it),
            ``independent`` (any type's colour on any material: the type shows only through
            texture, relief and specularity) or ``grey`` (one neutral colour on every
            material: nothing in colour to read or to memorise; ``materials.COLOUR_MODES``).
        root: a folder of real data instead (``images/<material>/<angle>.png`` and
            ``properties.csv``); its ``type`` column names the types.
        seed: seed of the materials and splits.
        batch_size: items per batch.
        num_workers: DataLoader worker processes.
        prepare_workers: processes that render (``null``: one per core).
    """

    #: recipe settings of this datamodule at a tiny size (tests, a first try): runs in seconds
    tiny: tuple[str, ...] = (
        "n_materials=10",
        "n_heldout=4",
        "val_fraction=0.3",
        "image_size=16",
        "view_angles=[-45,-40,-10]",
        "batch_size=4",
    )

    item_word = "material"
    #: 2: the test, ood_val and ood_test splits (before: val and the held-out types whole)
    generator_version = 2
    cache_name = "surfaces"
    format_version = FORMAT_VERSION
    prepared_what = "surfaces"
    meta_lists = ("types",)
    stored_items = "materials"
    size_settings = "data.n_materials, data.val_fraction, data.n_heldout"

    def __init__(
        self,
        n_materials: int = 1000,
        val_fraction: float = 0.1,
        n_test: int | None = None,
        types: Sequence[str] = TRAINING_TYPES,
        heldout_types: Sequence[str] = HELDOUT_TYPES,
        n_heldout: int = 100,
        view_angles: Sequence[float] = VIEW_ANGLES,
        view: float = -45.0,
        image_size: int = 64,
        noise: float = 2.0,
        colour: ColourMode = "by_type",
        root: str | None = None,
        seed: int = 0,
        batch_size: int = 32,
        num_workers: int = 0,
        prepare_workers: int | None = None,
    ) -> None:
        super().__init__(batch_size, num_workers, seed)
        view_angles = [float(a) for a in view_angles]
        if float(view) not in view_angles:
            raise RecipeError(f"data.view={view} is not among data.view_angles {view_angles}")
        if root is not None and not 0 < val_fraction < 1:  # the built-in split checks its own
            raise RecipeError(f"data.val_fraction must lie in (0, 1), got {val_fraction}")
        if root is not None and colour != "by_type":
            raise RecipeError(
                "data.colour applies to the built-in materials only; a folder's photographs "
                "(data.root) have their own colours: remove data.colour"
            )
        if image_size < 8:
            raise RecipeError(f"data.image_size must be at least 8, got {image_size}")
        if root is None:
            unknown = [t for t in (*types, *heldout_types) if t not in MATERIAL_TYPES]
            if unknown:
                raise RecipeError(
                    f"data.types / data.heldout_types: unknown {unknown}; the built-in types are "
                    f"{list(MATERIAL_TYPES)}"
                )
            both = sorted(set(types) & set(heldout_types))
            if both:
                raise RecipeError(f"data.heldout_types {both} are also training data.types")
            n_val = check_val_split(n_materials, val_fraction, "data.n_materials", "material")
            check_test_size(n_test, n_val)
        loader_only = ("batch_size", "num_workers", "prepare_workers", "view")
        self.config = data_config(SurfaceDataModule, locals(), loader_only)
        self.config.update(types=list(types), heldout_types=list(heldout_types))
        if colour == "by_type":  # the data as before the setting existed: the same cache entry
            del self.config["colour"]
        self.config["view_angles"] = view_angles
        if root is not None:
            self.config["root"] = str(Path(root).expanduser().resolve())
        self.view_angles = view_angles
        self.view = view_angles.index(float(view))
        self.image_size = image_size
        self.prepare_workers = prepare_workers
        self.splits: dict[str, SurfaceSplit] = {}
        self.meta: dict[str, Any] = {}

    # -- preparation: rendered or read once into the cache ---------------------------------------

    def cache_extra(self) -> dict[str, Any]:
        """A real folder's files (paths, sizes, times) key its entry too: an edited CSV or image
        is read again."""
        root = self.config["root"]
        return {} if root is None else {"files": folder_fingerprint(Path(root))}

    def _write(self, writer: CacheWriter, progress: bool = True) -> None:
        if self.config["root"] is not None:
            splits, types = self._read_folder(progress)
        else:
            splits, types = self._render(progress)
        for split, arrays in splits.items():
            writer.write_arrays(f"{split}.npz", arrays)
        counts = {s: len(a["type"]) for s, a in splits.items()}
        writer.meta = {"config": self.config, "types": types, "counts": counts}

    def _split_order(self, n: int, n_test: int = 0) -> tuple[np.ndarray, ...]:
        """``(train, val, test)`` positions of ``n`` materials: a seeded permutation, val first,
        then ``n_test`` test ones."""
        order = np.random.default_rng((self.config["seed"], 1)).permutation(n)
        n_val = max(1, round(n * self.config["val_fraction"]))
        val, test = order[:n_val], order[n_val : n_val + n_test]
        return np.sort(order[n_val + n_test :]), np.sort(val), np.sort(test)

    def _render(self, progress: bool) -> tuple[dict[str, dict[str, np.ndarray]], list[str]]:
        c = self.config
        types = [*c["types"], *c["heldout_types"]]
        angles = tuple(c["view_angles"])
        train, val, _ = self._split_order(c["n_materials"])
        half = ood_half_size(c["n_heldout"])
        pools = {
            0: (c["n_materials"], c["types"]),
            5: (check_test_size(c["n_test"], len(val)), c["types"]),
        }
        if c["heldout_types"] and c["n_heldout"]:
            pools[2] = (half, c["heldout_types"])  # the first materials the held-out split had
            pools[6] = (half, c["heldout_types"])
        jobs = [
            (
                c["seed"],
                pool,
                i,
                kinds[i % len(kinds)],
                angles,
                c["image_size"],
                c["noise"],
                c.get("colour", "by_type"),
            )
            for pool, (n, kinds) in pools.items()
            for i in range(n)
        ]
        log.info("data: rendering %d surface materials into %s", len(jobs), self.cache.folder)
        results = self.prepare_map(
            material_job, jobs, "rendering surface materials", "material", progress
        )
        pooled = {}
        for pool, (n, kinds) in pools.items():
            records = [next(results) for _ in range(n)]
            pooled[pool] = {
                "images": np.stack([r["images"] for r in records]),
                "properties": np.stack([r["properties"] for r in records]),
                "type": np.asarray([types.index(kinds[i % len(kinds)]) for i in range(n)],
                                   dtype=np.int16),
            }  # fmt: skip
        splits = {
            "train": {k: v[train] for k, v in pooled[0].items()},
            "val": {k: v[val] for k, v in pooled[0].items()},
            "test": pooled[5],
        }
        if 2 in pooled:
            splits["ood_val"], splits["ood_test"] = pooled[2], pooled[6]
        return splits, types

    def _read_folder(self, progress: bool) -> tuple[dict[str, dict[str, np.ndarray]], list[str]]:
        c = self.config
        csv_path = Path(c["root"]) / CSV_NAME
        properties, material_types = read_property_csv(csv_path)
        heldout = set(c["heldout_types"])
        known = set(material_types.values())
        if heldout - known:
            raise UsageError(
                f"{csv_path}: no material of the held-out type(s) {sorted(heldout - known)} "
                f"(its types: {sorted(t for t in known if t) or 'no type column'}); set "
                "data.heldout_types to some of them, or [] for no held-out split"
            )
        types = sorted(known)
        names = sorted(properties)
        pool = [m for m in names if material_types[m] not in heldout]
        where = f"{csv_path}: the materials"
        n_test = check_test_size(
            c["n_test"], check_val_split(len(pool), c["val_fraction"], where, "material")
        )
        train, val, test = self._split_order(len(pool), n_test)
        if not len(train):
            raise UsageError(
                f"{where} outside the held-out types leave none for training after val and "
                f"{n_test} test ones; add materials or lower data.val_fraction / data.n_test"
            )
        held = [m for m in names if material_types[m] in heldout]
        ood_val, ood_test = ood_halves(len(held), c["seed"])
        chosen = {
            "train": [pool[i] for i in train],
            "val": [pool[i] for i in val],
            "test": [pool[i] for i in test],
            "ood_val": [held[i] for i in ood_val],
            "ood_test": [held[i] for i in ood_test],
        }
        splits = {}
        for split, materials in chosen.items():
            if not materials:
                continue
            splits[split] = {
                "images": read_surface_folder(
                    c["root"], materials, c["view_angles"], c["image_size"], progress
                ),
                "properties": np.stack([properties[m] for m in materials]),
                "type": np.asarray([types.index(material_types[m]) for m in materials],
                                   dtype=np.int16),
            }  # fmt: skip
        return splits, types

    def _split_of(
        self, split: str, arrays: dict[str, np.ndarray], count: int
    ) -> SurfaceSplit | None:
        if set(arrays) != set(KEYS) or len(arrays["type"]) != count:
            return None
        return SurfaceSplit(arrays)

    # -- what the tactile tasks read --------------------------------------------------------------

    @property
    def property_names(self) -> tuple[str, ...]:
        """The 15 properties, in the order of an item's last axis."""
        return PROPERTY_NAMES

    @property
    def locations(self) -> int:
        """Measured locations per material (``L``)."""
        return int(self._split("train").arrays["properties"].shape[1])

    @property
    def types(self) -> list[str]:
        """The material type names; an item's ``type`` indexes them."""
        self.setup()
        return list(self.meta["types"])

    def targets(self, split: str) -> np.ndarray:
        """Every material's properties averaged over its locations, ``(M, 15)`` float32."""
        return self._split(split).arrays["properties"].mean(1)

    def view_images(self, split: str, indices: np.ndarray, views: np.ndarray) -> np.ndarray:
        """Images ``(n, 3, S, S)`` uint8 of materials ``indices`` of ``split``, each at its
        view ``views[i]`` (an index into :attr:`view_angles`)."""
        images = self._split(split).arrays["images"]
        return images[np.asarray(indices), np.asarray(views)]

    def dataset(self, split: str) -> SurfaceDataset:
        return SurfaceDataset(self._split(split), self.view)

    def describe(self) -> dict[str, str]:
        """Materials a split, for ``zoo prepare``."""
        self.setup()
        return {s: f"{len(v)} materials" for s, v in self.splits.items()}

    def write_preview(self, path: Path, per_type: int = 4) -> Path:
        """A picture of the first ``per_type`` training materials of every type at the ``view``
        angle, with their type."""
        from zoo.systems.vision_to_touch.pictures import plot_surface_rows

        split = self._split("train")
        rows = {}
        for t, name in enumerate(self.types):
            chosen = np.flatnonzero(split.arrays["type"] == t)[:per_type]
            if len(chosen):
                rows[name] = split.arrays["images"][chosen, self.view]
        angle = self.view_angles[self.view]
        return plot_surface_rows(rows, path, title=f"training surfaces by type, {angle:g}° view")

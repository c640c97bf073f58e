"""The Vision2Touch paper's surfaces: the built-in materials (properties as documented, splits by
material and
by type, views), and the folder + CSV loader of real data with its errors."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from zoo.errors import RecipeError, UsageError
from zoo.systems.vision_to_touch import materials as sf
from zoo.systems.vision_to_touch.datamodule import SurfaceDataModule

TINY = {
    "n_materials": 10, "n_heldout": 4, "val_fraction": 0.3, "image_size": 16,
    "view_angles": [-45, -40, -10], "batch_size": 4,
}  # fmt: skip


@pytest.fixture(scope="module")
def built(tmp_path_factory) -> SurfaceDataModule:
    import os

    os.environ["ZOO_CACHE"] = str(tmp_path_factory.mktemp("surface-cache"))
    try:
        data = SurfaceDataModule(**TINY)
        data.setup()
    finally:
        os.environ.pop("ZOO_CACHE")
    return data


def test_properties_are_the_documented_functions_of_the_latents_at_each_location():
    material = sf.draw_material("rubber", np.random.default_rng(0))
    exact = sf.measure_properties(material, np.random.default_rng(1), noise=0.0)
    assert exact.shape == (5, 15) and exact.min() >= 0 and exact.max() <= 100
    p = {name: getattr(material, name) for name in sf.LATENT_NAMES}
    # compliance (cCM) is 100 × compliance up to the location jitter, std 0.03 (2 - regularity)
    jitter = 100 * 0.03 * (2 - material.regularity)
    assert abs(exact[:, sf.PROPERTY_NAMES.index("cCM")].mean() - 100 * p["compliance"]) < 2 * jitter
    # without jitter or noise each property is its formula of the material's own parameters
    flat = sf.Material(**{**p, "regularity": 1.0})
    for name, formula in sf.PROPERTY_FORMULAS.items():
        expected = 100 * formula({k: np.float64(getattr(flat, k)) for k in sf.LATENT_NAMES})
        col = sf.measure_properties(flat, np.random.default_rng(2), noise=0.0)[
            :, sf.PROPERTY_NAMES.index(name)
        ]
        assert abs(col.mean() - expected) < 6, name  # std 3 a location, 5 locations
    noisy = sf.measure_properties(material, np.random.default_rng(1), noise=2.0)
    assert 0.5 < np.abs(noisy - exact).mean() < 3  # measurement noise of std 2


def test_the_roll_changes_the_view_and_the_same_seed_the_same_material():
    a = sf.material_sample("metal", np.random.default_rng(3), (-45, 0), 24)
    b = sf.material_sample("metal", np.random.default_rng(3), (-45, 0), 24)
    assert a["images"].shape == (2, 3, 24, 24) and a["images"].dtype == np.uint8
    assert np.array_equal(a["images"], b["images"])
    assert np.abs(a["images"][0].astype(int) - a["images"][1]).mean() > 2  # another view
    with pytest.raises(ValueError, match="unknown material type 'glass'"):
        sf.draw_material("glass", np.random.default_rng(0))


def test_splits_by_material_with_held_out_types(built):
    sizes = {s: len(built.dataset(s)) for s in built.splits}
    assert sizes == {"train": 7, "val": 3, "test": 3, "ood_val": 2, "ood_test": 2}
    assert built.eval_splits == ["test", "ood_test"]
    types = built.types
    kinds = {s: {types[t] for t in v.arrays["type"]} for s, v in built.splits.items()}
    held = kinds["ood_val"] | kinds["ood_test"]
    assert held <= set(sf.HELDOUT_TYPES) and not (kinds["train"] | kinds["test"]) & held
    # no material is in two splits: each is drawn from a seed of its own split's pool
    images = {s: v.arrays["images"] for s, v in built.splits.items()}
    for a, b in [("train", "val"), ("train", "test"), ("val", "test"), ("ood_val", "ood_test")]:
        assert not any((x == y).all() for x in images[a] for y in images[b]), (a, b)
    item = built.dataset("val")[0]
    assert (
        item["image"].shape == (3, 16, 16) and 0 <= item["image"].min() <= item["image"].max() <= 1
    )
    assert item["properties"].shape == (5, 15)
    np.testing.assert_allclose(
        item["target"].numpy(), item["properties"].numpy().mean(0), rtol=1e-6
    )
    # the item is the -45° view; view_images gives the others
    views = built.view_images("val", np.array([0]), np.array([0]))
    np.testing.assert_allclose(item["image"].numpy(), views[0] / 255)
    assert built.view_angles == [-45.0, -40.0, -10.0] and built.view == 0


def test_bad_settings_are_refused_in_one_line():
    with pytest.raises(RecipeError, match="data.view=-30 is not among"):
        SurfaceDataModule(**{**TINY, "view": -30})
    with pytest.raises(RecipeError, match="heldout_types \\['cork'\\] are also training"):
        SurfaceDataModule(**{**TINY, "types": ["cork", "wood"]})
    with pytest.raises(RecipeError, match="unknown \\['velvet'\\]"):
        SurfaceDataModule(**{**TINY, "heldout_types": ["velvet"]})


# -- real data: a folder of images per material and a CSV -----------------------------------------


def write_folder(root: Path, materials: dict[str, str], angles=(-45, 0), locations=5) -> Path:
    """The documented layout: images/<material>/<angle>.png and properties.csv."""
    rng = np.random.default_rng(0)
    rows = []
    for m, kind in materials.items():
        for a in angles:
            folder = root / "images" / m
            folder.mkdir(parents=True, exist_ok=True)
            pixels = rng.integers(0, 256, (30, 40, 3), dtype=np.uint8)  # not square: cropped
            Image.fromarray(pixels).save(folder / f"{a}.png")
        for loc in range(1, locations + 1):
            values = {p: f"{rng.uniform(0, 100):.2f}" for p in sf.PROPERTY_NAMES}
            rows.append({"material": m, "location": loc, "type": kind, **values})
    with open(root / "properties.csv", "w", newline="") as f:
        writer = csv.DictWriter(f, ["material", "location", "type", *sf.PROPERTY_NAMES])
        writer.writeheader()
        writer.writerows(rows)
    return root


def real(root: Path, **settings) -> SurfaceDataModule:
    options = {"root": str(root), "view_angles": [-45, 0], "image_size": 8, "val_fraction": 0.25}
    return SurfaceDataModule(**{**options, **settings})


def test_the_folder_loader_reads_images_and_properties(tmp_path, monkeypatch):
    monkeypatch.setenv("ZOO_CACHE", str(tmp_path / "cache"))
    kinds = {"m0": "wood", "m1": "wood", "m2": "felt", "m3": "wood", "m4": "felt", "m5": "cork"}
    root = write_folder(tmp_path / "data", kinds)
    data = real(root, heldout_types=["cork"])
    data.setup()
    # one material of the held-out type: ood_val has it, ood_test is empty (not written)
    sizes = {s: len(v) for s, v in data.splits.items()}
    assert sizes == {"train": 3, "val": 1, "test": 1, "ood_val": 1}
    assert data.types == ["cork", "felt", "wood"]
    with open(root / "properties.csv") as f:
        m5 = [r for r in csv.DictReader(f) if r["material"] == "m5"]
    held = data.splits["ood_val"].arrays
    np.testing.assert_allclose(
        held["properties"][0, :, 0], [float(r["fRS"]) for r in m5], atol=1e-4
    )
    image = (
        Image.open(root / "images" / "m5" / "0.png")
        .crop((5, 0, 35, 30))
        .resize((8, 8), Image.Resampling.BILINEAR)
    )
    np.testing.assert_array_equal(held["images"][0, 1], np.asarray(image).transpose(2, 0, 1))
    # an edited file is read again: the folder's files key the cache entry
    before = data.cache.folder
    edit_csv(root, lambda rows: ([{**r, "fRS": "1.0"} for r in rows], list(rows[0])))
    again = real(root, heldout_types=["cork"])
    assert again.cache.folder != before
    again.setup()
    assert (again.splits["ood_val"].arrays["properties"][0, :, 0] == 1.0).all()


def edit_csv(root: Path, change) -> None:
    path = root / "properties.csv"
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    rows, fields = change(rows)
    with open(path, "w", newline="") as f:
        writer = csv.DictWriter(f, fields)
        writer.writeheader()
        writer.writerows(rows)


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda r: ([{k: v for k, v in x.items() if k != "cDF"} for x in r],
                    [k for k in r[0] if k != "cDF"]), "no column cDF"),
        (lambda r: ([{**x, "tCO": "104.5"} if i == 3 else x for i, x in enumerate(r)], list(r[0])),
         "line 5: tCO = 104.5 is outside 0-100"),
        (lambda r: (r[:-1], list(r[0])), "material 'm2' has locations \\[1, 2, 3, 4\\]"),
    ],
)  # fmt: skip
def test_a_bad_csv_is_a_one_line_error_naming_the_file(tmp_path, monkeypatch, change, message):
    monkeypatch.setenv("ZOO_CACHE", str(tmp_path / "cache"))
    root = write_folder(tmp_path / "data", {"m0": "a", "m1": "a", "m2": "a"})
    edit_csv(root, change)
    with pytest.raises(UsageError, match=message) as error:
        real(root, heldout_types=[]).setup()
    assert str(root / "properties.csv") in str(error.value) and "\n" not in str(error.value)


def test_too_few_materials_for_train_and_val_is_refused_in_one_line(tmp_path, monkeypatch):
    monkeypatch.setenv("ZOO_CACHE", str(tmp_path / "cache"))
    root = write_folder(tmp_path / "data", {"m0": "a", "m1": "a"})
    with pytest.raises(RecipeError, match="materials=2 with val_fraction=0.75 leaves no training"):
        real(root, heldout_types=[], val_fraction=0.75).setup()


def test_a_missing_view_or_held_out_type_names_what_to_set(tmp_path, monkeypatch):
    monkeypatch.setenv("ZOO_CACHE", str(tmp_path / "cache"))
    root = write_folder(tmp_path / "data", {"m0": "a", "m1": "a", "m2": "b"}, angles=(-45,))
    with pytest.raises(UsageError, match="no image at 0 degrees .*angles found: -45.*view_angles"):
        real(root, heldout_types=[]).setup()
    with pytest.raises(
        UsageError, match="held-out type\\(s\\) \\['cork', 'leather'\\].*set data.heldout_types"
    ):
        real(root, view_angles=[-45]).setup()  # the default held-out types are the built-in ones


def _colour_spread(images: np.ndarray, types: np.ndarray) -> tuple[float, float]:
    """``(within, between)``: the mean colour of each image ``(M, 3, S, S)``, its pooled
    standard deviation within a type and the standard deviation of the types' mean colours."""
    colour = images.reshape(len(images), 3, -1).mean(-1) / 255
    groups = [colour[types == t] for t in np.unique(types)]
    within = np.sqrt(np.mean(np.concatenate([g - g.mean(0) for g in groups]) ** 2))
    between = np.sqrt(np.mean((np.stack([g.mean(0) for g in groups]) - colour.mean(0)) ** 2))
    return float(within), float(between)


def test_independent_colour_varies_within_a_type_as_widely_as_between_types(tmp_path, monkeypatch):
    monkeypatch.setenv("ZOO_CACHE", str(tmp_path))
    sizes = {"n_materials": 96, "n_heldout": 0, "heldout_types": [], "val_fraction": 0.1}
    sizes.update(image_size=16, view_angles=[-45], batch_size=4)
    built = {}
    for mode in ("by_type", "independent", "grey"):
        data = SurfaceDataModule(**sizes, colour=mode)
        data.setup()
        built[mode] = data.splits["train"].arrays
    by_type, independent, grey = (
        _colour_spread(built[m]["images"][:, 0], built[m]["type"]) for m in built
    )
    # by type, the types' colours lie far apart against the jitter within a type ...
    assert by_type[1] > 2 * by_type[0]
    # ... independent of the type, a type's colours spread at least as widely as the types'
    # means, which sit together (each type's colours are drawn from the same palette)
    assert independent[0] > independent[1] and independent[0] > 2 * by_type[0]
    # grey: the types' mean colours sit together, and no type spreads wider than by type's
    # jitter (what is left of colour is the shading of each type's relief and specularity)
    assert grey[1] < by_type[1] / 4 and grey[0] <= 1.5 * by_type[0]
    # the default is the data as it was: the cache key of before the setting existed
    assert SurfaceDataModule(**TINY).cache.folder.name == "c44bc5da001f"
    # only the colour changed: the same materials, the same properties
    for mode in ("independent", "grey"):
        assert np.array_equal(built["by_type"]["properties"], built[mode]["properties"])
        assert np.array_equal(built["by_type"]["type"], built[mode]["type"])


def test_colour_mode_errors_name_the_setting(tmp_path):
    from zoo.errors import RegistryError
    from zoo.recipe import load_recipe
    from zoo.runs import compose

    recipe = "recipes/tactile_regression.yaml"
    with pytest.raises(RegistryError, match="colour: 'pastel' is not allowed .* 'independent'"):
        compose(load_recipe(recipe, ["data.colour=pastel"]))
    with pytest.raises(RecipeError, match="built-in materials only"):
        SurfaceDataModule(root=str(tmp_path), colour="independent")

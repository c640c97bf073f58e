"""The pre-grasp paper's prompt grammar: deterministic per shape, every family covered, a fixed vocabulary."""

from __future__ import annotations

import numpy as np
import pytest

from zoo.data.shape_specs import ShapeSpec
from zoo.geometry.prompts import (
    HEIGHT_CLASSES,
    MAX_TOKENS,
    N_PHRASINGS,
    NOUNS,
    PART_WORDS,
    UNK_ID,
    VOCABULARY,
    detokenize,
    grid_extents,
    height_word,
    proportion_words,
    shape_prompts,
    tokenize,
)
from zoo.geometry.shapes import FAMILIES, make_shape
from zoo.systems.voxel_ldm.datamodule import voxelize

#: the nouns each family's prompts may use
FAMILY_NOUNS = {
    "revolution": {"bottle", "can", "jar", "vase", "bowl", "mug"},
    "box": {"box"},
    "superquadric": {"blob"},
    "composite": {"mug", "bottle", "stack"},
}


def prompts_of(family: str, i: int) -> list[str]:
    record = voxelize((ShapeSpec(family, (0, 0, i)), 16, 0.05, False, False))
    return [detokenize(ids) for ids in record["prompt"]]


@pytest.fixture(scope="module")
def family_prompts() -> dict[str, list[list[str]]]:
    return {family: [prompts_of(family, i) for i in range(12)] for family in FAMILIES}


def test_prompts_are_deterministic_per_shape():
    first = voxelize((ShapeSpec("composite", (0, 0, 3)), 16, 0.05, False, False))
    again = voxelize((ShapeSpec("composite", (0, 0, 3)), 16, 0.05, False, False))
    assert np.array_equal(first["prompt"], again["prompt"])
    assert first["prompt"].shape == (N_PHRASINGS, MAX_TOKENS)
    # a shape made again from its seed (another mesh object) gets the same parameters
    one, two = (make_shape("box", np.random.default_rng((0, 0, 5))) for _ in range(2))
    assert one is not two and one.metadata["parameters"] == two.metadata["parameters"]


@pytest.mark.parametrize("family", ["box", "superquadric"])
def test_tapered_means_narrower_at_the_top(family):
    """The recorded word agrees with the mesh: the top tenth of a tapered shape has a smaller
    footprint than the bottom tenth, relative to an untapered one of the family."""
    tapered, plain = [], []
    for i in range(40):
        mesh = make_shape(family, np.random.default_rng((0, 0, i)))
        v = mesh.vertices
        lo, hi = v[:, 2].min(), v[:, 2].max()
        top = v[v[:, 2] > hi - 0.1 * (hi - lo), :2]
        bottom = v[v[:, 2] < lo + 0.1 * (hi - lo), :2]
        ratio = np.ptp(top, axis=0).prod() / np.ptp(bottom, axis=0).prod()
        (tapered if mesh.metadata["parameters"]["tapered"] else plain).append(ratio)
    assert tapered and plain
    assert np.median(tapered) < 0.85 * np.median(plain)


def test_every_family_gets_its_nouns_and_known_words(family_prompts):
    for family, shapes in family_prompts.items():
        for phrasings in shapes:
            assert len(set(phrasings)) >= 2  # several phrasings of one shape
            for prompt in phrasings:
                words = prompt.split()
                assert "<unk>" not in words, (family, prompt)
                assert set(words) & FAMILY_NOUNS[family], (family, prompt)
                assert not set(words) & (set(NOUNS) - FAMILY_NOUNS[family]), (family, prompt)


def test_held_out_part_words_never_occur_in_training_families(family_prompts):
    parts = set(PART_WORDS)
    for family in ("revolution", "box", "superquadric"):
        for phrasings in family_prompts[family]:
            for prompt in phrasings:
                assert not set(prompt.split()) & parts, prompt
    composite_words = {w for ph in family_prompts["composite"] for p in ph for w in p.split()}
    assert {"handle", "neck", "stack", "parts"} & composite_words


def test_height_words_read_off_the_grid():
    grid = np.zeros((16, 16, 16), bool)
    grid[6:10, 5:9, 1:15] = True  # 4 x 4 x 14: tall
    assert tuple(grid_extents(grid)) == (4, 4, 14)
    assert height_word(grid_extents(grid)) == "tall"
    assert height_word([10, 8, 5]) == "flat"  # 5 <= 0.6 * 10
    assert height_word([10, 8, 9]) == ""
    assert proportion_words([10, 4, 12]) == {"size": "", "height": "", "footprint": "narrow"}
    assert proportion_words([10, 2, 4])["size"] == "thin"
    assert HEIGHT_CLASSES.index("tall") > 0 and HEIGHT_CLASSES[0] == ""
    assert tuple(grid_extents(np.zeros((4, 4, 4)))) == (0, 0, 0)


def test_tokenize_reports_unknown_words_and_round_trips():
    ids, unknown = tokenize("A tall, narrow TEAPOT")
    assert unknown == ["teapot"]
    assert ids.shape == (MAX_TOKENS,) and ids[3] == UNK_ID
    assert detokenize(ids) == "a tall narrow <unk>"
    assert detokenize(tokenize("a flat rounded box")[0]) == "a flat rounded box"
    with pytest.raises(ValueError, match="at most 16"):
        tokenize(" ".join(["box"] * 17))
    with pytest.raises(ValueError, match="no words"):
        tokenize("...")
    assert len(set(VOCABULARY)) == len(VOCABULARY)


def test_a_user_mesh_prompt_names_its_folder_or_the_unknown_token():
    extents = np.array([10.0, 10.0, 20.0])
    assert shape_prompts({"family": "mug"}, extents)[0] == "a tall mug"
    assert shape_prompts({"family": "teapots"}, extents)[0] == "a tall <unk>"

"""Several touches as one condition, and the active choice of the next touch."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from zoo.errors import UsageError
from zoo.models.conditioners.pointnet import PointNetEncoder
from zoo.systems.shape_from_grasp.active_touch import (
    choose_touch,
    contact_scores,
    doubt_scores,
    swept_probability,
    swept_scores,
    touch_candidates,
)
from zoo.systems.shape_from_grasp.shape_metrics import ShapeRowMetrics
from zoo.systems.shape_from_grasp.touches import draw_touches, gather_touches, union_of_touches

B, G, K, F = 3, 4, 5, 6


@pytest.fixture
def grasps() -> dict[str, torch.Tensor]:
    """Per-grasp arrays (B, G, ...) with some padded contact and free-point slots."""
    gen = torch.Generator().manual_seed(0)
    return {
        "contacts": torch.rand(B, G, K, 3, generator=gen) - 0.5,
        "normals": torch.nn.functional.normalize(torch.randn(B, G, K, 3, generator=gen), dim=-1),
        "contact_mask": torch.rand(B, G, K, generator=gen) > 0.3,
        "free_points": torch.rand(B, G, F, 3, generator=gen) - 0.5,
        "free_mask": torch.rand(B, G, F, generator=gen) > 0.3,
    }


@pytest.mark.parametrize("free_space", [False, True])
def test_one_touch_is_the_one_grasp_condition(grasps, free_space) -> None:
    torch.manual_seed(0)
    encoder = PointNetEncoder(
        "contacts", normals=True, cond_dim=8, hidden=16, free_space=free_space
    )
    g = 2
    one = {k: v[:, g] for k, v in grasps.items()}  # grasp g as the dataset gives it
    chosen = torch.zeros(B, G, dtype=torch.bool)
    chosen[:, g] = True
    union = union_of_touches(grasps, chosen)
    assert union["contacts"].shape == (B, G * K, 3) and union["free_points"].shape == (B, G * F, 3)
    torch.testing.assert_close(encoder(union).pooled, encoder(one).pooled)


def test_the_union_holds_every_chosen_touch_and_nothing_else(grasps) -> None:
    chosen = torch.tensor([[True, True, False, False]] * B)
    union = union_of_touches(grasps, chosen)
    for b in range(B):
        got = union["contacts"][b][union["contact_mask"][b]]
        want = torch.cat([grasps["contacts"][b, t][grasps["contact_mask"][b, t]] for t in (0, 1)])
        torch.testing.assert_close(got, want)


def test_drawn_touch_sets_start_with_the_items_grasp_and_take_valid_grasps_only() -> None:
    valid = torch.tensor(
        [[True, True, True, True], [True, False, True, False], [False, True, False, False]]
    )
    first = torch.tensor([3, 2, 1])
    counts = {b: set() for b in range(3)}
    for seed in range(50):
        picked, chosen = draw_touches(valid, first, 5, torch.Generator().manual_seed(seed))
        assert picked.shape == chosen.shape == (3, 4)
        assert torch.equal(picked[:, 0], first) and chosen[:, 0].all()
        for b in range(3):
            taken = picked[b][chosen[b]]
            assert valid[b, taken].all() and len(set(taken.tolist())) == len(taken)
            counts[b].add(int(chosen[b].sum()))
    assert counts == {0: {1, 2, 3, 4}, 1: {1, 2}, 2: {1}}  # k from 1 to min(5, valid grasps)


def test_gather_touches_reads_the_named_shapes_and_grasps() -> None:
    arrays = {"contacts": np.arange(2 * 3 * 1 * 3, dtype=np.float32).reshape(2, 3, 1, 3)}
    out = gather_touches(arrays, torch.tensor([1]), torch.tensor([[2, 0]]))
    np.testing.assert_array_equal(out["contacts"][0, 0], arrays["contacts"][1, 2])
    np.testing.assert_array_equal(out["contacts"][0, 1], arrays["contacts"][1, 0])


def test_the_active_policy_takes_the_candidate_the_model_doubts_most() -> None:
    probability = torch.tensor([[0.95, 0.9, 0.97], [0.5, 0.6, 0.4], [0.0, 1.0, 0.02]])
    mask = torch.ones(3, 3, dtype=torch.bool)
    scores = doubt_scores(probability, mask)
    torch.testing.assert_close(scores, (probability * (1 - probability)).mean(1))
    rng = np.random.default_rng(0)
    assert choose_touch("active", set(), 3, rng, scores) == 1
    assert choose_touch("active", {1}, 3, rng, scores) == 0  # a taken candidate is not retaken
    for _ in range(20):
        assert choose_touch("random", {0, 2}, 3, rng) == 1
    with pytest.raises(ValueError, match="all 3 candidates are taken"):
        choose_touch("random", {0, 1, 2}, 3, rng)
    # the oracle takes the best score of the untaken candidates, as active does
    assert choose_touch("oracle", {1}, 3, rng, torch.tensor([0.2, 0.9, 0.5])) == 2
    with pytest.raises(ValueError, match="the oracle policy needs the candidates' scores"):
        choose_touch("oracle", set(), 3, rng)


def test_the_contact_policy_takes_the_candidate_whose_sweep_the_object_fills_most() -> None:
    # candidate 0: the samples are sure it is full; 1: they doubt; 2: half full, half empty
    probability = torch.tensor([[0.95, 0.9, 0.97, 0.0], [0.5, 0.6, 0.4, 0.5], [0.0, 1.0, 0.0, 1.0]])
    mask = torch.tensor([[True, True, True, False], [True] * 4, [True] * 4])
    scores = contact_scores(probability, mask)
    torch.testing.assert_close(scores, torch.tensor([0.94, 0.5, 0.5]))  # padded slots left out
    rng = np.random.default_rng(0)
    assert choose_touch("contact", set(), 3, rng, scores) == 0
    assert choose_touch("active", set(), 3, rng, doubt_scores(probability, mask)) == 1
    from zoo.systems.shape_from_grasp.active_touch import SWEPT_SCORES
    from zoo.systems.shape_from_grasp.touch_policies import SAMPLED_POLICIES

    assert tuple(SWEPT_SCORES) == SAMPLED_POLICIES  # the light names and the scores agree
    with pytest.raises(ValueError, match="policy must be one of"):
        swept_scores(
            "random", lambda p, z: p[None, :, 0], torch.zeros(1, 1), touch_candidates(2, 1)
        )


def test_a_row_of_some_shape_metrics_gives_the_full_rows_values_for_them() -> None:
    gen = torch.Generator().manual_seed(0)
    grid = torch.zeros(2, 8, 8, 8)
    grid[:, 2:6, 2:6, 2:6] = 1
    probs = (grid * 0.8 + torch.rand(2, 8, 8, 8, generator=gen) * 0.4).clamp(0, 1)
    surface = torch.rand(2, 64, 3, generator=gen) * 0.5 - 0.25
    full, some = ShapeRowMetrics(), ShapeRowMetrics(shape_metrics=("iou", "chamfer"))
    for row in (full, some):
        row.update(probs, grid, surface, index=torch.arange(2))
    values = some.compute()
    assert set(values) == {"iou", "chamfer", "mmd2", "coverage", "density"}
    assert values["iou"] == pytest.approx(full.compute()["iou"])
    assert values["chamfer"] == pytest.approx(full.compute()["chamfer"])
    with pytest.raises(ValueError, match=r"unknown shape metrics \['volume'\]"):
        ShapeRowMetrics(shape_metrics=("iou", "volume"))


def test_candidate_scores_read_the_mean_of_the_samples_at_the_swept_points() -> None:
    candidates = touch_candidates(4, 2, sweep_points=16)
    assert candidates.sweeps.shape == (8, 16, 3) and candidates.sweep_mask.all()
    assert np.abs(candidates.sweeps).max() <= 0.5  # swept points inside the cube only
    # samples that agree on every point but those of candidate 5's region, where they split
    target = torch.from_numpy(candidates.sweeps[5])

    def decode(points: torch.Tensor, z: torch.Tensor) -> torch.Tensor:
        exact = "donot_use_mm_for_euclid_dist"
        near = torch.cdist(points, target, compute_mode=exact).min(dim=1).values < 1e-6
        return torch.where(near[None], z[:, :1] * 50, torch.full((len(z), len(points)), -50.0))

    latents = torch.tensor([[1.0], [-1.0]])  # one sample solid there, one empty
    p = swept_probability(decode, latents, candidates)
    assert p.shape == (8, 16)
    torch.testing.assert_close(p[5], torch.full((16,), 0.5))
    assert float(p[[0, 1, 2, 3, 4, 6, 7]].max()) < 1e-6  # both samples empty elsewhere
    scores = swept_scores("active", decode, latents, candidates)
    assert int(scores.argmax()) == 5 and scores[5] == pytest.approx(0.25, abs=1e-4)
    torch.testing.assert_close(swept_scores("contact", decode, latents, candidates), p.mean(1))


def test_only_conditioners_on_contacts_and_free_space_read_a_union_of_touches() -> None:
    from zoo.systems.shape_from_grasp.touches import touch_keys_read

    contacts = PointNetEncoder("contacts", normals=True, cond_dim=8, hidden=8, free_space=True)
    assert touch_keys_read(contacts) == {"contacts", "normals", "contact_mask", "free_points",
                                         "free_mask"}  # fmt: skip
    assert touch_keys_read(PointNetEncoder("fingertips", cond_dim=8, hidden=8)) is None
    assert touch_keys_read(None) is None


def _touch_record(iou: float, low: float, high: float) -> dict:
    """A record of one split, one touch, one policy, as ``TouchExperiment.record`` writes."""
    value = {"split": "test", "policy": "contact", "touches": 1, "estimate": "model"}
    return {
        "settings": {"touches": 1, "seed": 0}, "shapes": {"test": 4}, "estimates": ["model"],
        "values": [{**value, "iou": iou, "chamfer": 2 * iou}],
        "differences": [{"split": "test", "policy": "contact", "touches": 1, "versus": "random",
                         "shapes": 4, "iou": iou - 0.5, "iou_low": low, "iou_high": high}],
    }  # fmt: skip


def test_the_touch_records_of_several_seeds_pool_into_means_sds_and_intervals() -> None:
    import statistics

    from zoo.systems.shape_from_grasp.touch_experiment import pool_records, touch_table_markdown

    records = [_touch_record(0.6, 0.0, 0.2), _touch_record(0.7, 0.1, 0.3)]
    pooled = pool_records(records)
    assert pooled["seeds"] == 2 and pooled["runs"] == records
    (value,) = pooled["values"]
    assert value["iou"] == pytest.approx(0.65)
    assert value["iou_sd"] == pytest.approx(statistics.stdev([0.6, 0.7]))
    assert value["chamfer_sd"] == pytest.approx(statistics.stdev([1.2, 1.4]))
    (diff,) = pooled["differences"]
    se = ((0.2 / 3.919928) ** 2 * 2) ** 0.5 / 2  # each seed's interval is 0.2 wide
    assert diff["iou"] == pytest.approx(0.15)
    assert (diff["iou_low"], diff["iou_high"]) == pytest.approx((0.15 - 1.959964 * se,
                                                                 0.15 + 1.959964 * se))  # fmt: skip
    table = touch_table_markdown(pooled)
    assert "| contact | model | 0.650 ± 0.071 | 1.3000 ± 0.1414 |" in table
    assert "mean ± sd over 2 seeds" in table
    other = _touch_record(0.7, 0.1, 0.3)
    other["shapes"] = {"test": 5}
    with pytest.raises(UsageError, match="ran different settings"):
        pool_records([records[0], other])


def _shape_record(ious: list[float], shapes: int | None) -> dict:
    """A seed's record of one split and one policy's estimate after 1 touch, shape by shape."""
    settings = {"touches": 1, "samples": 2, "shapes": shapes, "splits": ["test"],
                "n_directions": 16, "n_rolls": 4, "seed": 0, "oracle_shapes": 0, "dense": False}  # fmt: skip
    return {"settings": settings, "shapes": {"test": len(ious)},
            "per_shape_iou": {"test/random/1/model": ious}}  # fmt: skip


def test_versus_pairs_each_split_s_first_shapes_of_an_earlier_run_on_more(tmp_path) -> None:
    import json

    from zoo.systems.shape_from_grasp.touch_experiment import (
        TouchSettings,
        read_versus,
        versus_differences,
    )

    # the earlier run scored all 4 shapes, this one the first 2: the same 2 shapes are paired
    earlier = _shape_record([0.5, 0.4, 0.9, 0.9], None)
    mine = _shape_record([0.7, 0.5], 2)
    path = tmp_path / "touches.json"
    path.write_text(json.dumps(earlier))
    settings = TouchSettings(touches=1, samples=2, shapes=2, splits=("test",))
    assert read_versus(path, 1, settings) == earlier
    (diff,) = versus_differences([mine], earlier)
    assert diff["shapes"] == 2 and diff["iou"] == pytest.approx((0.2 + 0.1) / 2)
    # an earlier run on fewer shapes cannot pair with this one, before or after running
    path.write_text(json.dumps(mine))
    with pytest.raises(UsageError, match="it needs at least this run's shapes"):
        read_versus(path, 1, TouchSettings(touches=1, samples=2, splits=("test",)))
    with pytest.raises(UsageError, match="needs at least this run's shapes of every split"):
        versus_differences([earlier], mine)

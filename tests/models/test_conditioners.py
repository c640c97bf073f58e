"""Condition encoders of seed Table III, each checked against an independent answer."""

from __future__ import annotations

import inspect

import numpy as np
import pytest
import torch

import zoo.models  # noqa: F401  (registers the conditioners)
from zoo.models import OccupancyVAE
from zoo.models.conditioners import (
    Condition,
    Conditioner,
    ConditionSizes,
    HandConfigMLP,
    LatentConditioner,
    LinearFingertipEncoder,
    PointNetEncoder,
    VAEFingertipEncoder,
    grasp_points,
)
from zoo.registry import CONDITIONERS

B, K = 3, 6


def random_rotations(n: int, gen: torch.Generator) -> torch.Tensor:
    q, r = torch.linalg.qr(torch.randn(n, 3, 3, generator=gen))
    q = q * torch.sign(torch.diagonal(r, dim1=-2, dim2=-1))[:, None, :]
    return q * torch.linalg.det(q)[:, None, None]  # proper rotations


def fake_batch(seed: int = 0) -> dict[str, torch.Tensor]:
    gen = torch.Generator().manual_seed(seed)
    mask = torch.ones(B, K, dtype=torch.bool)
    mask[0, 4:] = False
    mask[2, 1:] = False
    base = torch.eye(4).repeat(B, 1, 1)
    base[:, :3, :3] = random_rotations(B, gen)
    base[:, :3, 3] = torch.rand(B, 3, generator=gen) - 0.5
    return {
        "contacts": torch.rand(B, K, 3, generator=gen) - 0.5,
        "normals": torch.nn.functional.normalize(torch.randn(B, K, 3, generator=gen), dim=-1),
        "contact_mask": mask,
        "fingertips": torch.rand(B, 4, 3, generator=gen) - 0.5,
        "fingertip_rot": random_rotations(B * 4, gen).view(B, 4, 3, 3),
        "base_pose": base,
        "hand_config": torch.randn(B, 18, generator=gen),
    }


def test_grasp_points_fingertips_are_the_tips_then_the_base():
    batch = fake_batch()
    xyz, dirs, mask = grasp_points(batch, "fingertips", orientations=True)
    tips, rot, pose = (batch[k].numpy() for k in ("fingertips", "fingertip_rot", "base_pose"))
    for b in range(B):
        expected_xyz = np.concatenate([tips[b], pose[b, :3, 3][None]])
        expected_dirs = np.stack([rot[b, f][:, 0] for f in range(4)] + [pose[b, :3, 2]])
        np.testing.assert_allclose(xyz[b].numpy(), expected_xyz)
        np.testing.assert_allclose(dirs[b].numpy(), expected_dirs)
    assert mask.shape == (B, 5) and mask.all()
    assert grasp_points(batch, "fingertips", orientations=False)[1] is None


def test_grasp_points_contacts_and_its_errors():
    batch = fake_batch()
    xyz, dirs, mask = grasp_points(batch, "contacts", orientations=True)
    assert xyz is batch["contacts"] and dirs is batch["normals"]
    assert torch.equal(mask, batch["contact_mask"])
    with pytest.raises(ValueError, match="points must be 'contacts' or 'fingertips'"):
        grasp_points(batch, "palm", orientations=False)
    with pytest.raises(KeyError, match="lacks \\['fingertip_rot'\\]"):
        no_rot = {k: batch[k] for k in ("fingertips", "base_pose")}
        grasp_points(no_rot, "fingertips", orientations=True)


def pointnet(**kw) -> PointNetEncoder:
    torch.manual_seed(0)
    return PointNetEncoder(cond_dim=8, hidden=16, layers=2, **kw)


def test_pointnet_shape_order_invariance_and_padding():
    enc, batch = pointnet(normals=True), fake_batch()
    out = enc(batch).pooled
    assert out.shape == (B, 8)
    perm = torch.randperm(K)
    shuffled = {**batch, **{k: batch[k][:, perm] for k in ("contacts", "normals", "contact_mask")}}
    assert torch.allclose(enc(shuffled).pooled, out, atol=1e-6)
    pad = ~batch["contact_mask"]
    far = torch.full_like(batch["contacts"], 7.0)
    moved = {
        **batch,
        "contacts": torch.where(pad[..., None], far, batch["contacts"]),
        "normals": torch.where(pad[..., None], -batch["normals"], batch["normals"]),
    }
    assert torch.allclose(enc(moved).pooled, out, atol=1e-6)


def test_pointnet_all_masked_grasp_is_finite():
    batch = fake_batch()
    batch["contact_mask"] = batch["contact_mask"].clone()
    batch["contact_mask"][1] = False
    enc = pointnet()
    out = enc(batch).pooled
    assert torch.isfinite(out).all()
    out.sum().backward()
    assert all(torch.isfinite(p.grad).all() for p in enc.parameters())


@pytest.mark.parametrize("points", ["contacts", "fingertips"])
def test_pointnet_normals_feed_six_numbers_per_point(points):
    batch = fake_batch()
    flipped = {**batch, "normals": -batch["normals"], "fingertip_rot": -batch["fingertip_rot"]}
    flipped["base_pose"] = batch["base_pose"].clone()
    flipped["base_pose"][:, :3, 2] *= -1
    with_dirs = pointnet(points=points, normals=True)
    assert with_dirs.point_mlp[0].in_features == 6
    assert not torch.allclose(with_dirs(batch).pooled, with_dirs(flipped).pooled)
    without = pointnet(points=points, normals=False)
    assert without.point_mlp[0].in_features == 3
    assert torch.equal(without(batch).pooled, without(flipped).pooled)


@pytest.mark.parametrize("normals", [False, True])
def test_linear_fingertips_is_w_flat_plus_b(normals):
    batch = fake_batch()
    enc = LinearFingertipEncoder(normals=normals, cond_dim=8)
    W, b = enc.linear.weight.detach().numpy(), enc.linear.bias.detach().numpy()
    tips, rot, pose = (batch[k].numpy() for k in ("fingertips", "fingertip_rot", "base_pose"))
    out = enc(batch).pooled.detach().numpy()
    for i in range(B):
        flat = [tips[i].ravel(), pose[i, :3, 3]]
        if normals:
            flat += [rot[i, :, :, 0].ravel(), pose[i, :3, 2]]
        np.testing.assert_allclose(out[i], W @ np.concatenate(flat) + b, rtol=1e-5, atol=1e-6)


def test_hand_config_mlp_shape_and_dependence():
    batch = fake_batch()
    enc = HandConfigMLP(cond_dim=8, hidden=16, layers=2)
    out = enc(batch).pooled
    assert out.shape == (B, 8)
    assert not torch.allclose(enc({"hand_config": batch["hand_config"] + 1.0}).pooled, out)
    with pytest.raises(ValueError, match="expects 18"):
        enc({"hand_config": torch.zeros(B, 17)})


@pytest.mark.parametrize("normals", [False, True])
def test_vae_fingertip_point_set(normals):
    batch = fake_batch()
    enc = VAEFingertipEncoder(
        latent_dim=8, cond_dim=8, normals=normals, normal_offset=0.1, n_points=16
    )
    if not normals:  # the orientations are not read
        batch = {k: batch[k] for k in ("fingertips", "base_pose")}
    points, occ = enc.point_set(batch)
    assert points.shape == (B, 16, 3) and occ.shape == (B, 16)
    tips = torch.cat([batch["fingertips"], batch["base_pose"][:, None, :3, 3]], dim=1)
    assert torch.equal(points[:, :5], tips) and occ[:, :5].all() and not occ[:, 5:].any()
    dirs = torch.cat([fake_batch()["fingertip_rot"][..., 0], batch["base_pose"][:, None, :3, 2]], 1)
    behind = (tips - 0.1 * dirs).clamp(-0.5, 0.5)  # the directions point at the object
    if normals:
        assert torch.allclose(points[:, 5:10], behind)
    else:  # random fill, not offset points
        assert (points[:, 5:10] - behind).norm(dim=-1).min() > 1e-4
    assert points[:, 10:].abs().max() <= 0.5


def test_vae_fingertips_needs_room_for_its_points():
    enc = VAEFingertipEncoder(latent_dim=8, normals=True, n_points=9)
    with pytest.raises(ValueError, match="raise n_points to at least 10"):
        enc.point_set(fake_batch())


def small_node(name: str, **choices) -> dict:
    params = inspect.signature(CONDITIONERS.get(name)).parameters
    sizes = {"cond_dim": 8, "hidden": 16, "layers": 1, "latent_dim": 8, "n_points": 32}
    return {"name": name, **{k: v for k, v in {**sizes, **choices}.items() if k in params}}


# conditioners of other systems than the tactile-exploration paper's grasps, tested below on their
# own batches
NOT_GRASP_CONDITIONERS = {"class_label", "text", "text_clip", "image", "image_dinov2", "actions"}


def variants():
    for name in CONDITIONERS.names():
        if not CONDITIONERS.get(name).__module__.startswith("zoo."):
            continue  # a plugin's
        if name in NOT_GRASP_CONDITIONERS:
            continue
        params = inspect.signature(CONDITIONERS.get(name)).parameters
        for normals in [False, True] if "normals" in params else [None]:
            for points in ["contacts", "fingertips"] if "points" in params else [None]:
                choices = {
                    k: v for k, v in {"normals": normals, "points": points}.items() if v is not None
                }
                yield pytest.param(name, choices, id=f"{name}-{choices}")


def test_every_zoo_conditioner_of_table_iii_is_registered():
    names = {"pointnet", "vae_contacts", "vae_fingertips", "linear_fingertips", "hand_config"}
    assert names <= set(CONDITIONERS.names())


@pytest.mark.parametrize("name, choices", list(variants()))
def test_registered_conditioner_builds_runs_and_names_its_keys(name, choices):
    torch.manual_seed(0)
    enc = CONDITIONERS.build(small_node(name, **choices))
    assert isinstance(enc, Conditioner) and enc.sizes == ConditionSizes(pooled=8)
    if isinstance(enc, LatentConditioner):
        enc.bind_vae(OccupancyVAE(latent_dim=8, hidden=16, layers=1))
    batch = fake_batch()
    assert enc.batch_keys and set(enc.batch_keys) <= set(batch)
    only = {k: batch[k] for k in enc.batch_keys}
    torch.manual_seed(1)
    out = enc(only)
    assert isinstance(out, Condition) and out.sizes == enc.sizes  # what it said it gives
    assert out.pooled.shape == (B, 8) and torch.isfinite(out.pooled).all()
    torch.manual_seed(1)
    assert torch.allclose(enc(batch).pooled, out.pooled)  # the other keys play no part
    if isinstance(enc, LatentConditioner):  # the precomputed-latent path: the same condition
        torch.manual_seed(1)
        assert torch.allclose(enc.project(enc.latent(only)).pooled, out.pooled)


def test_actions_stack_the_past_frames_and_encode_the_actions():
    torch.manual_seed(0)
    enc = CONDITIONERS.build(
        {"name": "actions", "dim": 6, "hidden": 8}, context_frames=2, action_dim=3, channels=3
    )
    assert enc.sizes == ConditionSizes(pooled=6, concat=6) and enc.batch_keys == (
        "context",
        "actions",
    )
    context = torch.rand(2, 2, 3, 8, 8)
    actions = torch.randn(2, 2, 3)
    out = enc({"context": context, "actions": actions})
    # frame k's channels sit at 3k..3k+2, in [-1, 1]
    torch.testing.assert_close(out.concat[:, 3:6], context[:, 1] * 2 - 1)
    moved = enc({"context": context, "actions": actions + 1})
    assert torch.equal(moved.concat, out.concat) and not torch.allclose(moved.pooled, out.pooled)
    with pytest.raises(ValueError, match=r"batch\['actions'\] must be \(B, 2, 3\)"):
        enc({"context": context, "actions": actions[:, :1]})


def test_class_label_embeds_each_class_as_the_pooled_vector_and_one_token():
    torch.manual_seed(0)
    enc = CONDITIONERS.build({"name": "class_label", "n_classes": 3, "dim": 5})
    assert enc.sizes == ConditionSizes(pooled=5, tokens=5) and enc.batch_keys == ("family",)
    out = enc({"family": torch.tensor([2, 0, 2])})
    assert torch.equal(out.pooled, enc.embedding.weight[[2, 0, 2]])
    assert torch.equal(out.tokens[:, 0], out.pooled) and out.mask.all()
    with pytest.raises(ValueError, match=r"outside \[0, 3\)"):
        enc({"family": torch.tensor([3])})


def test_text_conditioner_masks_the_padding():
    from zoo.geometry.prompts import tokenize

    torch.manual_seed(0)
    enc = CONDITIONERS.build({"name": "text", "dim": 16, "layers": 2, "heads": 2})
    ids = torch.from_numpy(np.stack([tokenize("a tall narrow box")[0], tokenize("a mug")[0]]))
    full = enc({"prompt": ids})
    assert full.tokens.shape == (2, 16, 16) and full.mask.sum(1).tolist() == [4, 2]
    short = enc({"prompt": ids[:, :4]})  # the same words, less padding: the same encoding
    assert torch.allclose(short.pooled, full.pooled, atol=1e-5)
    assert torch.allclose(short.tokens[0], full.tokens[0, :4], atol=1e-5)
    with pytest.raises(ValueError, match="outside the grammar's vocabulary"):
        enc({"prompt": torch.full((1, 4), 999)})


def test_image_conditioner_reads_only_its_views():
    torch.manual_seed(0)
    enc = CONDITIONERS.build({"name": "image", "dim": 16, "channels": [8], "views": [1, 3],
                              "image_size": 16})  # fmt: skip
    views = torch.rand(2, 4, 4, 16, 16)
    out = enc({"views": views})
    assert out.tokens.shape == (2, 2 * 4 * 4, 16) and out.pooled.shape == (2, 16)
    other = views.clone()
    other[:, [0, 2]] = 0  # views it does not read
    assert torch.allclose(enc({"views": other}).pooled, out.pooled)
    other[:, 1] = 0
    assert not torch.allclose(enc({"views": other}).pooled, out.pooled)
    with pytest.raises(ValueError, match="the batch has 2 views"):
        enc({"views": views[:, :2]})

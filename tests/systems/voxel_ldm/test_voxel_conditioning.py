"""The pre-grasp paper's text- and image-conditional voxel latent diffusion: the conditioners train,
the rows carry their measures, the retrieval baselines and ``zoo sample --prompt/--image``, and the
pretrained encoders read from local folders (tiny random models written by save_pretrained)."""

from __future__ import annotations

import json
import string
from pathlib import Path

import numpy as np
import pytest
import torch
from conftest import tiny, zoo_at

from zoo.checkpoint import load
from zoo.errors import RecipeError
from zoo.geometry.prompts import tokenize
from zoo.recipe import load_recipe
from zoo.registry import DATAMODULES
from zoo.runs import fit
from zoo.systems.voxel_ldm.evaluation import (
    RowMeasures,
    VoxelRowMetrics,
    nearest_with_ties,
    word_counts,
)
from zoo.systems.voxel_ldm.views import write_view_png

TEXT = "recipes/voxel_ldm_text.yaml"
IMAGE = "recipes/voxel_ldm_image.yaml"
MODEL_ROWS = {TEXT: "flow_text", IMAGE: "flow_image"}


zoo = zoo_at


@pytest.fixture(scope="module")
def fitted(module_home, shared_cache) -> dict[str, Path]:
    """The tiny text and image models' checkpoints."""
    with pytest.MonkeyPatch.context() as patch:
        patch.setenv("ZOO_HOME", str(module_home))
        patch.setenv("ZOO_CACHE", str(shared_cache))
        return {
            r: fit(load_recipe(r, tiny(r, pictures=False))).run.best_checkpoint for r in MODEL_ROWS
        }


# -- training and the table ------------------------------------------------------------------------


def tiny_data(recipe: str):
    """The tiny recipe's voxel datamodule, set up."""
    data = DATAMODULES.build(load_recipe(recipe, tiny(recipe)).cfg["data"], "data")
    data.setup("fit")
    return data


@pytest.mark.parametrize("recipe", [TEXT, IMAGE], ids=["text", "image"])
def test_the_conditioner_trains_with_the_denoiser(shared, fitted, recipe):
    task = load(fitted[recipe])
    data = tiny_data(recipe)
    task._lent_datamodule = data  # as a comparing stage lends its own: the latents need the data
    batch = next(iter(data.train_dataloader()))
    task.train()
    task.loss(batch, "train").backward()
    params = dict(task.conditioner.named_parameters())
    assert params and all(p.requires_grad for p in params.values())
    silent = [n for n, p in params.items() if p.grad is None or not p.grad.abs().sum() > 0]
    assert not silent, f"no gradient reaches {silent}"
    optimised = {
        id(p) for group in task.configure_optimizers().param_groups for p in group["params"]
    }
    assert all(id(p) in optimised for p in params.values())


@pytest.mark.parametrize("recipe", [TEXT, IMAGE], ids=["text", "image"])
def test_rows_and_measures_of_each_split(shared, fitted, recipe):
    result = fit(load_recipe(recipe, tiny(recipe, pictures=False)))  # reused: evaluated again
    metrics = result.metrics["metrics"]
    row = MODEL_ROWS[recipe]
    assert result.metrics["row"] == row
    extra = {"attribute"} if recipe == TEXT else {"iou", "chamfer"}
    for split in ("test", "ood_test"):
        rows = {k.split("/")[1] for k in metrics if k.startswith(f"{split}/")}
        assert rows == {row, "uncond", "retrieval", "vae_recon"}
        for r in rows:
            names = {k.split("/")[2] for k in metrics if k.startswith(f"{split}/{r}/")}
            assert {"mmd_cd", "cov_cd", "1nna_cd", "occupancy", *extra} <= names, (split, r)
    # the classifier knows only the training families: no accuracy on the held-out family
    assert 0 <= metrics[f"test/{row}/accuracy"] <= 1
    assert not [k for k in metrics if k.startswith("ood_test/") and k.endswith("/accuracy")]
    assert "test/uncond/accuracy" not in metrics


# -- the measures and the retrieval baselines ------------------------------------------------------


def test_paired_and_attribute_measures_against_hand_counts():
    real = torch.zeros(2, 16, 16, 16, dtype=torch.bool)
    real[:, 4:8, 4:8, 2:14] = True  # 4 x 4 x 12: tall
    shifted = torch.zeros_like(real)
    shifted[:, 6:10, 4:8, 2:14] = True  # half of it overlaps: IoU 96 / 288
    flat = torch.zeros_like(real)
    flat[:, 2:14, 2:14, 4:6] = True
    clouds = torch.rand(2, 8, 3)
    row = VoxelRowMetrics(RowMeasures(attribute=True, paired=True))
    row.update(
        clouds, clouds, torch.stack([shifted[0], flat[0]]), real, heights=torch.tensor([1, 2])
    )
    out = row.compute()
    assert out["iou"] == pytest.approx((96 / 288 + 32 / 448) / 2)  # the flat slab meets it in 4x4x2
    assert out["attribute"] == pytest.approx(1.0)  # tall asked, tall made; flat asked, flat made
    assert out["chamfer"] == pytest.approx(0.0)
    unnamed = VoxelRowMetrics(RowMeasures(attribute=True))
    unnamed.update(clouds, clouds, real, real, heights=torch.tensor([0, 1]))
    assert unnamed.compute()["attribute"] == 1.0  # the prompt without a height word is skipped


def test_the_attribute_is_read_off_the_prompt_given():
    from zoo.geometry.prompts import prompt_height
    from zoo.systems.voxel_ldm.evaluation import prompt_heights

    ids = np.stack([tokenize(p)[0] for p in ("a tall box", "a box that is flat", "the box")])
    assert [prompt_height(i) for i in ids] == [1, 2, 0]
    assert prompt_heights(torch.from_numpy(ids)).tolist() == [1, 2, 0]


def test_nearest_with_ties_is_a_seeded_choice_among_the_tied():
    distances = torch.tensor([[1.0, 0.0, 3.0, 0.0, 0.0], [2.0, 1.0, 5.0, 4.0, 3.0]])
    picks = [nearest_with_ties(distances, torch.tensor([u, u])).tolist() for u in (0.0, 0.5, 0.99)]
    assert picks == [[1, 1], [3, 1], [4, 1]]


def test_text_retrieval_embedding_counts_words():
    ids = np.stack([tokenize("a flat box")[0], tokenize("the box that is flat")[0]])
    counts = word_counts(ids)
    assert counts.shape == (2, len(counts[0])) and counts[:, 0].sum() == 0  # no padding
    assert counts[0].sum() == 3 and counts[1].sum() == 5
    assert torch.cdist(counts[:1], counts[1:], p=1).item() == 4  # "a" vs "the", "that", "is"


# -- zoo sample ------------------------------------------------------------------------------------


def test_zoo_sample_a_prompt_reports_unknown_words(shared, fitted, tmp_path):
    out = tmp_path / "samples"
    done = zoo(shared, "sample", str(fitted[TEXT]), "--prompt", "a tall teapot",
               "--samples", "2", "--steps", "2", "--out", str(out))  # fmt: skip
    assert done.returncode == 0, done.stderr[-2000:]
    assert "sampled as <unk>: teapot" in done.stdout
    grids = np.load(out / "a_tall_teapot.npz")["probability"]
    assert grids.shape == (2, 16, 16, 16)
    assert (out / "a_tall_teapot.png").stat().st_size > 0


def test_zoo_sample_views_from_a_png(shared, fitted, tmp_path):
    view = tiny_data(IMAGE).dataset("val")[0]["views"][0].numpy()
    png = write_view_png(view, tmp_path / "view.png")
    out = tmp_path / "samples"
    done = zoo(shared, "sample", str(fitted[IMAGE]), "--image", str(png),
               "--samples", "2", "--steps", "2", "--out", str(out))  # fmt: skip
    assert done.returncode == 0, done.stderr[-2000:]
    assert np.load(out / "view.npz")["probability"].shape == (2, 16, 16, 16)


@pytest.mark.parametrize(
    "recipe, args, message",
    [
        (TEXT, ["--class", "box"], "is conditioned on a text: give --prompt, not --class"),
        (TEXT, ["--prompt", " ".join(["box"] * 17)], "has 17 words; at most 16 fit"),
        (IMAGE, ["--image", "small.png"], "32x32 pixels, the model takes 64x64"),
        (IMAGE, ["--image", "small.png", "--image", "small.png"], "give --image 1 time(s)"),
        (IMAGE, ["--prompt", "a box"], "give --image, not --prompt"),
    ],
    ids=["class-for-text", "long-prompt", "small-image", "two-images", "prompt-for-image"],
)
def test_zoo_sample_refuses_a_condition_the_model_does_not_read(
    shared, fitted, tmp_path, recipe, args, message
):
    from PIL import Image

    Image.new("RGBA", (32, 32)).save(tmp_path / "small.png")
    out = tmp_path / "samples"
    args = [str(tmp_path / a) if a.endswith(".png") else a for a in args]
    done = zoo(shared, "sample", str(fitted[recipe]), *args, "--out", str(out))
    assert done.returncode == 2, done.stderr[-2000:]
    assert message in done.stderr.strip().splitlines()[-1]
    assert not out.exists()


# -- pretrained encoders from local folders --------------------------------------------------------


def tiny_clip_folder(folder: Path) -> Path:
    """A random tiny CLIP text tower and a letter-level CLIP tokenizer, by save_pretrained."""
    from transformers import CLIPTextConfig, CLIPTextModel, CLIPTokenizer

    folder.mkdir(parents=True, exist_ok=True)
    letters = list(string.ascii_lowercase)
    vocab = ["<|startoftext|>", "<|endoftext|>", *letters, *(c + "</w>" for c in letters)]
    (folder / "vocab.json").write_text(json.dumps({w: i for i, w in enumerate(vocab)}))
    (folder / "merges.txt").write_text("#version: 0.2\n")
    config = CLIPTextConfig(
        vocab_size=len(vocab), hidden_size=16, intermediate_size=32, num_hidden_layers=1,
        num_attention_heads=2, max_position_embeddings=40, bos_token_id=0, eos_token_id=1,
        pad_token_id=1,
    )  # fmt: skip
    torch.manual_seed(0)
    CLIPTextModel(config).save_pretrained(folder)
    CLIPTokenizer(str(folder / "vocab.json"), str(folder / "merges.txt")).save_pretrained(folder)
    return folder


def tiny_dinov2_folder(folder: Path) -> Path:
    from transformers import Dinov2Config, Dinov2Model

    config = Dinov2Config(
        hidden_size=16, num_hidden_layers=1, num_attention_heads=2, intermediate_size=32,
        patch_size=8, image_size=32,
    )  # fmt: skip
    torch.manual_seed(0)
    Dinov2Model(config).save_pretrained(folder)
    return folder


@pytest.fixture(scope="module")
def pretrained(tmp_path_factory) -> dict[str, Path]:
    pytest.importorskip("transformers")
    root = tmp_path_factory.mktemp("pretrained")
    return {"clip": tiny_clip_folder(root / "clip"), "dinov2": tiny_dinov2_folder(root / "dinov2")}


def test_clip_text_tower_reads_the_prompt_frozen(pretrained):
    from zoo.models.conditioners import CLIPTextEncoder

    enc = CLIPTextEncoder(str(pretrained["clip"]), max_length=24)
    ids = torch.from_numpy(np.stack([tokenize("a tall box")[0], tokenize("a mug")[0]]))
    cond = enc({"prompt": ids})
    assert cond.tokens.shape == (2, 24, 16) and cond.pooled.shape == (2, 16)
    # letters plus start and end tokens: "a tall box" is 8 letters + 2
    assert cond.mask.sum(1).tolist() == [10, 6]
    enc.train()
    assert not enc.training and not any(p.requires_grad for p in enc.parameters())


def test_dinov2_reads_the_chosen_views(pretrained):
    from zoo.models.conditioners import DINOv2ImageEncoder

    enc = DINOv2ImageEncoder(str(pretrained["dinov2"]), views=[0, 3], image_size=32)
    cond = enc({"views": torch.rand(2, 4, 4, 64, 64)})
    assert cond.tokens.shape == (2, 2 * (1 + 16), 16) and cond.pooled.shape == (2, 16)


def test_a_missing_or_mismatched_folder_is_a_one_line_error(pretrained, tmp_path):
    from zoo.models.conditioners import CLIPTextEncoder, DINOv2ImageEncoder

    with pytest.raises(RecipeError, match="has no config.json; expected a Dinov2Model folder"):
        DINOv2ImageEncoder(str(tmp_path / "nowhere"))
    with pytest.raises(RecipeError, match="holds a 'dinov2' model; expected a CLIPTextModel"):
        CLIPTextEncoder(str(pretrained["dinov2"]))
    broken = tmp_path / "broken"
    broken.mkdir()
    for name in ("config.json",):
        (broken / name).write_text((pretrained["dinov2"] / name).read_text())
    (broken / "model.safetensors").write_bytes(b"not weights")
    with pytest.raises(RecipeError) as error:
        DINOv2ImageEncoder(str(broken))
    message = str(error.value)
    assert "\n" not in message and str(broken) in message and "Dinov2Model" in message


def test_a_text_model_trains_on_a_local_clip_folder_through_the_recipe(shared, pretrained):
    node = f"{{name: text_clip, path: {pretrained['clip']}, max_length: 20}}"
    result = fit(load_recipe(TEXT, [*tiny(TEXT, pictures=False), f"task.conditioner={node}"]))
    assert result.metrics["row"] == "flow_text"
    state = torch.load(result.run.best_checkpoint, weights_only=True)["state_dict"]
    # the frozen tower is referenced, not copied: its folder and files' sha256
    assert not any(k.startswith("conditioner.model.") for k in state)
    reference = state["conditioner._extra_state"]
    assert reference["folder"] == str(pretrained["clip"])
    assert set(reference["files"]) >= {"config.json", "model.safetensors", "vocab.json"}
    from transformers import CLIPTextModel

    task = load(result.run.best_checkpoint)  # reads the folder again
    own = CLIPTextModel.from_pretrained(str(pretrained["clip"])).state_dict()
    for key, value in task.conditioner.model.state_dict().items():
        assert torch.equal(value, own[key]), key


def test_a_referenced_encoder_refuses_a_changed_folder_and_embed_keeps_the_weights(
    pretrained, tmp_path
):
    """DINOv2 as CLIP: the state references the folder; a folder whose weights changed is one
    line naming it; ``embed: true`` keeps the weights in the state instead."""
    import shutil

    from zoo.models.conditioners import DINOv2ImageEncoder

    folder = shutil.copytree(pretrained["dinov2"], tmp_path / "dinov2")
    encoder = DINOv2ImageEncoder(str(folder), image_size=32)
    state = encoder.state_dict()
    assert not any(k.startswith("model.") for k in state)
    DINOv2ImageEncoder(str(folder), image_size=32).load_state_dict(state)  # the same folder
    from transformers import Dinov2Model

    torch.manual_seed(1)  # other weights of the same architecture, in the same folder
    Dinov2Model(Dinov2Model.from_pretrained(str(folder)).config).save_pretrained(folder)
    with pytest.raises(RecipeError, match="is not the one the checkpoint references") as error:
        DINOv2ImageEncoder(str(folder), image_size=32).load_state_dict(state)
    message = str(error.value)
    assert "\n" not in message and str(folder) in message
    embedded = DINOv2ImageEncoder(str(pretrained["dinov2"]), image_size=32, embed=True)
    kept = embedded.state_dict()
    assert any(k.startswith("model.") for k in kept) and kept["_extra_state"] == {"embedded": True}

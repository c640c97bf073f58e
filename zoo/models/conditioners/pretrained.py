"""The paper's pretrained encoders through ``transformers``, frozen, from local folders:
``conditioner/text_clip`` (CLIP's text tower) and ``conditioner/image_dinov2`` (DINOv2).

Nothing is downloaded: ``path`` is a folder written by ``save_pretrained`` (``config.json`` and
the weights; for CLIP also the tokenizer's files, ``tokenizer.save_pretrained`` into the same
folder), e.g. a copy of ``openai/clip-vit-base-patch32`` or ``facebook/dinov2-small`` made on
a machine with a network. A missing folder, another architecture or weights that do not fit
are one line naming the folder and the architecture expected. ``transformers`` is imported only
when such a conditioner is built (``pip install transformers``; the ``dev`` extra has it).

The encoders stay frozen and in eval mode. Their weights are not copied into the stage's
checkpoints (a real CLIP text tower is about 500 MB a checkpoint): a checkpoint holds a
reference instead, the folder and each of its files' sha256, and rebuilding the task
(``zoo eval``, ``zoo sample``, ``zoo.load``) reads the folder again and checks it against the
reference; a folder that is missing or changed is one line naming it. ``embed: true`` copies
the weights into the checkpoint, which then needs the folder only for its configuration and
tokenizer.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import torch
from torch.nn import functional as F

from zoo.errors import RecipeError, RegistryError
from zoo.geometry.prompts import detokenize
from zoo.models.condition import Condition, Conditioner, ConditionSizes
from zoo.models.conditioners.image import check_views, chosen_views
from zoo.registry import CONDITIONERS

IMAGENET_MEAN = (0.485, 0.456, 0.406)
IMAGENET_STD = (0.229, 0.224, 0.225)


def _load_pretrained(
    path: str, name: str, model_types: Sequence[str], loader: Any, architecture: str
) -> Any:
    """``loader.from_pretrained`` of a local ``save_pretrained`` folder whose ``config.json``
    names one of ``model_types``; every failure is a one-line :class:`RecipeError`.

    On the meta device (the task's probe of a conditioner's sizes) a model class is built from
    the folder's config alone: no weights are read.
    """
    folder = Path(path).expanduser()
    expected = f"a {architecture} folder written by save_pretrained"
    config = folder / "config.json"
    if not config.is_file():
        raise RecipeError(f"conditioner {name}: {folder} has no config.json; expected {expected}")
    try:
        model_type = json.loads(config.read_text()).get("model_type")
    except (OSError, ValueError) as exc:
        raise RecipeError(f"conditioner {name}: {config} is unreadable ({exc})") from exc
    if model_type not in model_types:
        raise RecipeError(
            f"conditioner {name}: {folder} holds a {model_type!r} model; expected {expected} "
            f"(model_type {' or '.join(map(repr, model_types))})"
        )
    if hasattr(loader, "config_class") and torch.empty(0).device.type == "meta":
        try:
            return loader(loader.config_class.from_pretrained(str(folder)))
        except Exception as exc:  # noqa: BLE001 - the task's probe then builds it on the CPU
            raise RegistryError(f"conditioner {name}: cannot be built on the meta device") from exc
    try:
        return loader.from_pretrained(str(folder), local_files_only=True)
    except Exception as exc:  # noqa: BLE001 - transformers and safetensors raise many kinds
        reason = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise RecipeError(
            f"conditioner {name}: {folder} does not load as {expected}: {reason}"
        ) from exc


class FrozenEncoder(Conditioner):
    """A conditioner around a pretrained network, ``self.model`` read from the folder ``path``,
    that never trains: no gradients, and eval mode whatever the task's mode.

    Its state in a checkpoint is a reference to the folder unless ``embed`` (module
    docstring): the ``model.`` weights are left out of :meth:`state_dict` and its extra state
    is ``{"folder": ..., "files": {name: sha256}}``; loading such a state checks the folder's
    files against it and keeps the weights read from the folder.
    """

    def __init__(self, path: str, embed: bool = False) -> None:
        super().__init__()
        self.path = str(Path(path).expanduser())
        self.embed = embed
        self._files: dict[str, str] | None = None
        self.register_state_dict_post_hook(_leave_out_referenced_weights)
        self.register_load_state_dict_pre_hook(_check_reference_and_keep_weights)

    def folder_files(self) -> dict[str, str]:
        """The sha256 of every file of the folder, by its path in the folder (hashed once)."""
        if self._files is None:
            folder = Path(self.path)
            self._files = {
                str(p.relative_to(folder)): _sha256(p) for p in sorted(folder.rglob("*"))
                if p.is_file()
            }  # fmt: skip
        return self._files

    def get_extra_state(self) -> dict[str, Any]:
        if self.embed:
            return {"embedded": True}
        return {"folder": self.path, "files": self.folder_files()}

    def set_extra_state(self, state: Any) -> None:
        """Checked by the load pre-hook, before the weights (nothing left to do)."""

    def freeze(self) -> None:
        self.requires_grad_(False)
        self.eval()

    def train(self, mode: bool = True) -> FrozenEncoder:
        return super().train(False)


def _sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            digest.update(chunk)
    return digest.hexdigest()


def _leave_out_referenced_weights(
    module: FrozenEncoder, state: dict[str, Any], prefix: str, local_metadata: Any
) -> None:
    if not module.embed:
        for key in [k for k in state if k.startswith(f"{prefix}model.")]:
            del state[key]


def _check_reference_and_keep_weights(
    module: FrozenEncoder, state: dict[str, Any], prefix: str, *args: Any
) -> None:
    """Before loading: a state that references the folder (no ``model.`` weights) is checked
    against this encoder's folder, and its weights are this encoder's own (read from it)."""
    extra = state.get(f"{prefix}_extra_state")
    if any(k.startswith(f"{prefix}model.") for k in state):
        state.setdefault(f"{prefix}_extra_state", {"embedded": True})  # saved before references
        return
    if not isinstance(extra, Mapping) or "files" not in extra:
        return  # not a state of this encoder's: load_state_dict names the missing weights
    name = type(module).__name__
    saved, now = dict(extra["files"]), module.folder_files()
    changed = sorted(f for f in set(saved) | set(now) if saved.get(f) != now.get(f))
    if changed:
        raise RecipeError(
            f"{name}: the folder {module.path} is not the one the checkpoint references "
            f"({extra.get('folder')}): {changed[0]} {'differs' if changed[0] in now else 'is missing'}"
            "; restore the folder, or fit again (with embed: true the weights are kept in "
            "the checkpoint)"
        )
    for key, value in module.model.state_dict(prefix=f"{prefix}model.").items():
        state[key] = value


@CONDITIONERS.register("text_clip")
class CLIPTextEncoder(FrozenEncoder):
    """CLIP's text tower on the prompt: its last hidden states are the tokens (with the
    tokenizer's attention mask), its pooled (end-of-text) output the pooled vector.

    The grammar's token ids are turned back into words (:func:`zoo.geometry.prompts.detokenize`)
    and tokenized by CLIP's own tokenizer. The prompts therefore pass through the grammar's
    vocabulary: the training prompts are all in it, but a word of ``zoo sample --prompt``
    outside it reaches CLIP as ``<unk>``, as it reaches the ``text`` transformer.

    Args:
        path: the local folder (module docstring).
        key: the batch key of the grammar token ids.
        max_length: CLIP tokens a prompt (padded and truncated).
        embed: copy the weights into the checkpoints instead of referencing the folder.

    Shapes:
        ``forward(batch) -> Condition(pooled (B, H), tokens (B, max_length, H), mask)`` from
        ``batch[key] (B, L)``; ``H`` is the model's ``hidden_size``.
    """

    def __init__(
        self, path: str, key: str = "prompt", max_length: int = 32, embed: bool = False
    ) -> None:
        super().__init__(path, embed)
        from transformers import CLIPTextModel, CLIPTokenizer

        types = ("clip_text_model", "clip")
        self.model = _load_pretrained(path, "text_clip", types, CLIPTextModel, "CLIPTextModel")
        self.tokenizer = _load_pretrained(
            path, "text_clip", types, CLIPTokenizer,
            "CLIPTextModel with its CLIPTokenizer's files (vocab.json, merges.txt)",
        )  # fmt: skip
        self.key = key
        self.batch_keys = (key,)
        self.max_length = min(max_length, self.model.config.max_position_embeddings)
        width = self.model.config.hidden_size
        self.sizes = ConditionSizes(pooled=width, tokens=width)
        self.freeze()

    def forward(self, batch: dict[str, torch.Tensor]) -> Condition:
        texts = [detokenize(ids) for ids in batch[self.key].cpu().numpy()]
        encoded = self.tokenizer(
            texts, padding="max_length", truncation=True, max_length=self.max_length,
            return_tensors="pt",
        )  # fmt: skip
        device = next(self.model.parameters()).device
        with torch.no_grad():
            out = self.model(
                input_ids=encoded["input_ids"].to(device),
                attention_mask=encoded["attention_mask"].to(device),
            )
        return Condition(
            pooled=out.pooler_output,
            tokens=out.last_hidden_state,
            mask=encoded["attention_mask"].to(device).bool(),
        )


@CONDITIONERS.register("image_dinov2")
class DINOv2ImageEncoder(FrozenEncoder):
    """DINOv2 on the chosen views: its patch and class tokens of every view are the tokens, the
    mean of the views' class tokens the pooled vector.

    A view's normal map is its colour image (``(n + 1) / 2`` on the surface, black on the
    background): DINOv2 reads RGB, and the normals carry the shading a photograph would. It is
    resized to ``image_size`` and normalised with ImageNet's statistics, as DINOv2 was trained.

    Args:
        path: the local folder (module docstring).
        views: which of the data's views to read.
        image_size: the side DINOv2 sees (a multiple of its patch size; 224 as trained).
        key: the batch key of the views.
        embed: copy the weights into the checkpoints instead of referencing the folder.

    Shapes:
        ``forward(batch) -> Condition(pooled (B, H), tokens (B, V' * (1 + P), H))`` from
        ``batch[key] (B, V, 4, h, w)``; ``P`` patches a view, ``H`` the ``hidden_size``.
    """

    def __init__(
        self, path: str, views: Sequence[int] = (0,), image_size: int = 224,
        key: str = "views", embed: bool = False,
    ) -> None:  # fmt: skip
        super().__init__(path, embed)
        from transformers import Dinov2Model

        self.model = _load_pretrained(path, "image_dinov2", ("dinov2",), Dinov2Model, "Dinov2Model")
        patch = self.model.config.patch_size
        if image_size % patch:
            raise RecipeError(
                f"conditioner image_dinov2: image_size {image_size} must be a multiple of the "
                f"model's patch size {patch}"
            )
        self.views = check_views(views)
        self.image_size = image_size
        self.key = key
        self.batch_keys = (key,)
        width = self.model.config.hidden_size
        self.sizes = ConditionSizes(pooled=width, tokens=width)
        self.register_buffer("mean", torch.tensor(IMAGENET_MEAN)[:, None, None], persistent=False)
        self.register_buffer("std", torch.tensor(IMAGENET_STD)[:, None, None], persistent=False)
        self.freeze()

    def forward(self, batch: dict[str, torch.Tensor]) -> Condition:
        views = chosen_views(batch[self.key], self.views, self.key)
        b, v = views.shape[:2]
        views = views.flatten(0, 1)
        surface = (views[:, :1] > 0).float()
        rgb = (views[:, 1:] + 1) / 2 * surface
        rgb = F.interpolate(rgb, size=self.image_size, mode="bilinear", align_corners=False)
        with torch.no_grad():
            hidden = self.model(pixel_values=(rgb - self.mean) / self.std).last_hidden_state
        hidden = hidden.reshape(b, v, *hidden.shape[1:])  # (B, V', 1 + P, H)
        return Condition(pooled=hidden[:, :, 0].mean(1), tokens=hidden.flatten(1, 2))

"""``zoo sample`` of a tactile checkpoint (``tactile_regression`` or ``gasf_gan``): the 15
properties of one surface image (a file of yours, or a val material of the checkpoint's own
data), printed as a table and written as JSON and as a picture beside their GASF code (the
GAN's generated one, the regressor's estimate coded at every location)."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import torch

from zoo.checkpoint import recipe_datamodule
from zoo.errors import UsageError
from zoo.registry import SAMPLERS
from zoo.systems.vision_to_touch import TactileEstimationTask
from zoo.systems.vision_to_touch.materials import PROPERTY_NAMES
from zoo.systems.vision_to_touch.surface_folder import read_image
from zoo.tasks.sampler import Sampler


@torch.no_grad()
def estimate_to_files(
    task: TactileEstimationTask, image: Path | None, val_index: int | None, out: Path
) -> tuple[dict[str, dict[str, float]], list[Path]]:
    """The record ``{"estimate": {property: value}}`` of ``image`` (a photograph, cropped to a
    centred square and resized to the data's size) or of val material ``val_index`` (with
    ``"true"`` beside it), and the files written under ``out``: ``<name>.json`` (the record)
    and ``<name>.png``.

    Raises:
        UsageError: neither or both sources, an unreadable image, an index out of range.
    """
    from zoo.systems.vision_to_touch.pictures import plot_property_estimates

    if (image is None) == (val_index is None):
        raise UsageError(f"a {task.task_name} checkpoint estimates --image FILE or --val-index N")
    data = recipe_datamodule(task)
    true = None
    if image is not None:
        pixels = read_image(Path(image), data.image_size)
        name, label = Path(image).stem, Path(image).name
    else:
        data.setup()
        dataset = data.dataset("val")
        if not 0 <= val_index < len(dataset):
            raise UsageError(f"--val-index {val_index} is out of range: val has {len(dataset)}")
        item = dataset[val_index]
        pixels = (item["image"].numpy() * 255).round().astype(np.uint8)
        true = item["target"].numpy()
        name = f"val_{val_index:04d}"
        label = f"val {val_index}: {data.types[int(item['type'])]}"
    x = torch.from_numpy(pixels).float()[None] / 255
    values_batch, codes = task.estimate(x.to(task.device))
    estimate, code = values_batch[0].cpu(), codes[0, 0].cpu().numpy()
    values = {p: round(float(v), 3) for p, v in zip(PROPERTY_NAMES, estimate, strict=True)}
    out.mkdir(parents=True, exist_ok=True)
    record = {"estimate": values}
    true_code = None
    if true is not None:
        record["true"] = {p: round(float(v), 3) for p, v in zip(PROPERTY_NAMES, true, strict=True)}
        true_code = task.code.encode(item["properties"][None])[0, 0].numpy()  # every location
    json_path = out / f"{name}.json"
    json_path.write_text(json.dumps(record, indent=2) + "\n")
    item = {
        "image": pixels,
        "true": true if true is not None else np.full(len(values), np.nan),
        "estimate": estimate.numpy(),
        "true_code": true_code,
        "estimate_code": code,
        "label": label,
    }
    png = plot_property_estimates([item], PROPERTY_NAMES, out / f"{name}.png",
                                  title=f"tactile properties estimated from the image ({task.row_name})")  # fmt: skip
    return record, [json_path, png]


@SAMPLERS.register("gasf_gan")
@SAMPLERS.register("tactile_regression")
class TactileSampler(Sampler):
    """``zoo sample`` of a tactile checkpoint (the GAN or the CNN): the 15 properties of
    ``--image`` or of val material ``--val-index``, printed, as JSON and beside the GASF code."""

    summary = "the 15 tactile properties of a surface image"
    tiny_arguments = ("--val-index", "0")

    def add_arguments(self, parser: argparse.ArgumentParser) -> None:
        source = parser.add_mutually_exclusive_group()
        source.add_argument("--image", type=Path, help="a photograph of a surface")
        source.add_argument("--val-index", type=int, help="estimate this val material")

    def sample(self, task: TactileEstimationTask, args: argparse.Namespace) -> list[Path]:
        record, paths = estimate_to_files(task, args.image, args.val_index, args.out)
        columns = [c for c in ("estimate", "true") if c in record]
        print(f"{'property':<10}" + "".join(f"{c:>10}" for c in columns))
        for prop in record["estimate"]:
            print(f"{prop:<10}" + "".join(f"{record[c][prop]:>10.1f}" for c in columns))
        return paths

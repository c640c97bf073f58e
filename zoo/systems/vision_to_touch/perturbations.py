"""The paper's robustness settings (its Table 2): evaluation images under other light, noise or
viewing angles. Evaluation-only (``task.perturbation``): the model trains on clean -45° images.

==============  ===================================================================
setting         what happens to an image in [0, 1]
==============  ===================================================================
none            nothing
lighting_up     every pixel × :data:`LIGHT_GAIN` (1.4), clipped to 1
lighting_down   every pixel × :data:`LIGHT_LOSS` (0.6)
gaussian        + Gaussian noise of std :data:`NOISE_STD` (0.05), clipped to [0, 1]
salt            :data:`SPECK_SHARE` (3 %) of the pixels, all channels, set to 1
pepper          3 % of the pixels set to 0
salt_pepper     3 % of the pixels set to 1 or 0 (half each)
angle_25        the image at a viewing angle deviating 1-25° from -45°
angle_45        the image at a viewing angle deviating 1-45° from -45°
==============  ===================================================================

Every random number (noise, which pixels, which view) comes from the item's own key (the
recipe's seed, the split, the setting, the item): the same images whatever the batch or process.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import torch

from zoo.models.item_random import Random

PERTURBATIONS = (
    "none", "lighting_up", "lighting_down", "gaussian", "salt", "pepper", "salt_pepper",
    "angle_25", "angle_45",
)  # fmt: skip
#: the angle settings' deviations from the training view, degrees (inclusive)
ANGLE_DEVIATIONS = {"angle_25": (1.0, 25.0), "angle_45": (1.0, 45.0)}
LIGHT_GAIN = 1.4
LIGHT_LOSS = 0.6
NOISE_STD = 0.05
SPECK_SHARE = 0.03


def perturb_images(images: torch.Tensor, setting: str, rng: Random) -> torch.Tensor:
    """``(B, 3, S, S)`` images in [0, 1] under ``setting`` (module table; the angle settings
    change no pixel here: :func:`deviating_views` picks their images)."""
    if setting not in PERTURBATIONS:
        raise ValueError(f"unknown perturbation {setting!r}; the settings are {PERTURBATIONS}")
    if setting == "lighting_up":
        return (images * LIGHT_GAIN).clamp(max=1)
    if setting == "lighting_down":
        return images * LIGHT_LOSS
    if setting == "gaussian":
        return (images + NOISE_STD * rng.randn(images.shape, images.device, images.dtype)).clamp(
            0, 1
        )
    if setting in ("salt", "pepper", "salt_pepper"):
        b, _, h, w = images.shape
        u = rng.rand((b, 1, h, w), images.device, images.dtype)
        specks = u < SPECK_SHARE
        if setting == "salt_pepper":  # the first half of the share white, the second black
            value = (u < SPECK_SHARE / 2).to(images.dtype)
        else:
            value = torch.full_like(u, 1.0 if setting == "salt" else 0.0)
        return torch.where(specks, value, images)
    return images


def deviating_views(
    angles: Sequence[float], view: float, setting: str, rng: Random, n: int
) -> np.ndarray:
    """For an angle setting, each of ``n`` items' view (an index into ``angles``): uniform among
    the stored views whose deviation ``|angle - view|`` lies in the setting's range.

    Raises:
        ValueError: no stored view deviates that much (naming the angles to store).
    """
    lo, hi = ANGLE_DEVIATIONS[setting]
    allowed = [i for i, a in enumerate(angles) if lo <= abs(a - view) <= hi]
    if not allowed:
        raise ValueError(
            f"task.perturbation={setting} needs views {lo:g}-{hi:g}° from {view:g}°; "
            f"data.view_angles has {list(angles)}"
        )
    pick = rng.randint(0, len(allowed), (n,)).cpu().numpy()
    return np.asarray(allowed)[pick]

"""The names of the next-touch policies (:mod:`zoo.systems.shape_from_grasp.active_touch` says
what each does), light enough for a command line's choices."""

from __future__ import annotations

from typing import Literal

Policy = Literal["active", "contact", "random", "oracle"]
#: the policies every shape of ``zoo touches`` runs (the oracle, a bound, runs on a few)
POLICIES: tuple[str, ...] = ("active", "contact", "random")
#: the policies that score the candidates by the model's samples
SAMPLED_POLICIES: tuple[str, ...] = ("active", "contact")
#: the policy ``zoo sample --next-touch`` takes unless told: the one chosen on val
#: (docs/results/touches.md)
NEXT_TOUCH_POLICY = "contact"

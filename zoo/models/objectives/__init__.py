"""Training objectives and samplers, registered as ``objective/<name>``.

An objective is a small, framework-free object: it draws a training pair and target, computes
the loss from a denoiser's output, and samples with a chosen number of steps from a chosen
source: Gaussian noise, or a warm start ``x0 = mu_c + sigma * eps`` passed by the caller. The
denoiser always sees ``t`` in [0, 1], so any denoiser trains under any objective by changing one
recipe line (``objective: {name: ddpm, prediction: v}``).

- ``objective/flow_matching``: :class:`FlowMatching` (Lipman et al. 2023).
- ``objective/ddpm``: :class:`DDPM`, cosine schedule, ``eps`` or ``v``, DDIM or ancestral.
- ``objective/edm``: :class:`EDM` (Karras et al. 2022), Heun sampler.
- ``objective/regression``: :class:`Regression`, the deterministic regressor baseline.

Importing this package registers all of them.
"""

from zoo.models.objectives.base import Objective
from zoo.models.objectives.ddpm import DDPM
from zoo.models.objectives.edm import EDM
from zoo.models.objectives.flow_matching import FlowMatching
from zoo.models.objectives.regression import Regression

__all__ = ["DDPM", "EDM", "FlowMatching", "Objective", "Regression"]

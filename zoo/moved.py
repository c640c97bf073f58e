"""Import paths that moved in zoo 0.2.0, and the aliases that keep the old ones working.

zoo 0.2.0 gave each system a folder of its own (``zoo/systems/<name>/``) and put what the
datamodules share into ``zoo/data/``. An old path still imports, for one release, with a
``DeprecationWarning`` that names the new one; zoo 0.3.0 removes the aliases. The table of old
and new paths is :data:`MOVED` (docs/PLUGINS.md prints it).

The alias is the new module itself, registered under the old name too, so ``isinstance`` checks
and ``unittest.mock.patch("old.path.name")`` reach the one module.
"""

from __future__ import annotations

import importlib
import importlib.abc
import importlib.machinery
import sys
import warnings
from collections.abc import Callable
from types import ModuleType
from typing import Any

#: the release that removes the old paths
REMOVED_IN = "0.3.0"

#: old module path -> new module path (packages too, below)
MOVED: dict[str, str] = {
    "zoo.tasks.grasps.latent_flow": "zoo.systems.shape_from_grasp.latent_flow",
    "zoo.tasks.grasps.active_touch": "zoo.systems.shape_from_grasp.active_touch",
    "zoo.tasks.grasps.figures": "zoo.systems.shape_from_grasp.estimate_figures",
    "zoo.tasks.grasps.refine": "zoo.systems.shape_from_grasp.refine",
    "zoo.tasks.grasps.retrieval": "zoo.systems.shape_from_grasp.retrieval",
    "zoo.tasks.grasps.shape_metrics": "zoo.systems.shape_from_grasp.shape_metrics",
    "zoo.tasks.grasps.touches": "zoo.systems.shape_from_grasp.touches",
    "zoo.tasks.vae": "zoo.systems.shape_from_grasp.vae",
    "zoo.tasks.shape_data": "zoo.systems.shape_from_grasp.shape_data",
    "zoo.datamodules.grasps": "zoo.systems.shape_from_grasp.datamodule",
    "zoo.datamodules.grasp_data": "zoo.systems.shape_from_grasp.grasp_data",
    "zoo.geometry.grasps": "zoo.systems.shape_from_grasp.grasp_simulation",
    "zoo.geometry.hand": "zoo.systems.shape_from_grasp.hand",
    "zoo.geometry.grasp_file": "zoo.systems.shape_from_grasp.grasp_file",
    "zoo.viz.grasp_figure": "zoo.systems.shape_from_grasp.grasp_figure",
    "zoo.viz.shape_estimates": "zoo.systems.shape_from_grasp.shape_estimates",
    "zoo.viz.latent_space": "zoo.systems.shape_from_grasp.latent_space",
    "zoo.viz.touches": "zoo.systems.shape_from_grasp.touch_plot",
    "zoo.sampling": "zoo.systems.shape_from_grasp.sample",
    "zoo.touch_experiment": "zoo.systems.shape_from_grasp.touch_experiment",
    "zoo.tasks.voxels.ldm": "zoo.systems.voxel_ldm.ldm",
    "zoo.tasks.voxels.vae": "zoo.systems.voxel_ldm.vae",
    "zoo.tasks.voxels.classifier": "zoo.systems.voxel_ldm.classifier",
    "zoo.tasks.voxels.evaluation": "zoo.systems.voxel_ldm.evaluation",
    "zoo.datamodules.voxels": "zoo.systems.voxel_ldm.datamodule",
    "zoo.geometry.views": "zoo.systems.voxel_ldm.views",
    "zoo.viz.voxel_grids": "zoo.systems.voxel_ldm.voxel_grids",
    "zoo.voxel_sampling": "zoo.systems.voxel_ldm.sample",
    "zoo.tasks.pregrasps.grasp_net": "zoo.systems.pregrasp.grasp_net",
    "zoo.tasks.pregrasps.generated_shapes": "zoo.systems.pregrasp.generated_shapes",
    "zoo.datamodules.grasp_views": "zoo.systems.pregrasp.datamodule",
    "zoo.datamodules.acronym": "zoo.systems.pregrasp.acronym",
    "zoo.geometry.antipodal": "zoo.systems.pregrasp.antipodal",
    "zoo.geometry.grasp_quality": "zoo.systems.pregrasp.grasp_quality",
    "zoo.geometry.gripper": "zoo.systems.pregrasp.gripper",
    "zoo.geometry.depth_view": "zoo.systems.pregrasp.depth_view",
    "zoo.viz.grasps_on_meshes": "zoo.systems.pregrasp.grasps_on_meshes",
    "zoo.grasp_sampling": "zoo.systems.pregrasp.sample",
    "zoo.tasks.tactile.clusters": "zoo.systems.vision_to_touch.clusters",
    "zoo.tasks.tactile.code_features": "zoo.systems.vision_to_touch.code_features",
    "zoo.tasks.tactile.estimation": "zoo.systems.vision_to_touch.estimation",
    "zoo.tasks.tactile.gan": "zoo.systems.vision_to_touch.gan",
    "zoo.tasks.tactile.gan_losses": "zoo.systems.vision_to_touch.gan_losses",
    "zoo.tasks.tactile.perturbations": "zoo.systems.vision_to_touch.perturbations",
    "zoo.tasks.tactile.property_rows": "zoo.systems.vision_to_touch.property_rows",
    "zoo.tasks.tactile.regression": "zoo.systems.vision_to_touch.regression",
    "zoo.tasks.tactile.surface_data": "zoo.systems.vision_to_touch.surface_data",
    "zoo.datamodules.surfaces": "zoo.systems.vision_to_touch.datamodule",
    "zoo.datamodules.surface_folder": "zoo.systems.vision_to_touch.surface_folder",
    "zoo.geometry.surfaces": "zoo.systems.vision_to_touch.materials",
    "zoo.viz.surfaces": "zoo.systems.vision_to_touch.pictures",
    "zoo.tactile_sampling": "zoo.systems.vision_to_touch.sample",
    "zoo.tasks.world_model.task": "zoo.systems.world_model.task",
    "zoo.tasks.world_model.evaluation": "zoo.systems.world_model.evaluation",
    "zoo.tasks.world_model.frame_denoiser": "zoo.systems.world_model.frame_denoiser",
    "zoo.datamodules.robot_video": "zoo.systems.world_model.robot_video",
    "zoo.datamodules.video_episodes": "zoo.systems.world_model.video_episodes",
    "zoo.datamodules.lerobot": "zoo.systems.world_model.lerobot",
    "zoo.geometry.tabletop": "zoo.systems.world_model.tabletop",
    "zoo.geometry.tabletop_render": "zoo.systems.world_model.tabletop_render",
    "zoo.viz.video": "zoo.systems.world_model.video",
    "zoo.video_sampling": "zoo.systems.world_model.sample",
    "zoo.component_index": "zoo.registry.component_index",
    "zoo.datamodules.cache": "zoo.data.cache",
    "zoo.datamodules.split_data": "zoo.data.split_data",
    "zoo.datamodules.samplers": "zoo.data.samplers",
}

#: old package path -> new package path
MOVED_PACKAGES: dict[str, str] = {
    "zoo.tasks.grasps": "zoo.systems.shape_from_grasp",
    "zoo.tasks.voxels": "zoo.systems.voxel_ldm",
    "zoo.tasks.pregrasps": "zoo.systems.pregrasp",
    "zoo.tasks.tactile": "zoo.systems.vision_to_touch",
    "zoo.tasks.world_model": "zoo.systems.world_model",
    "zoo.datamodules": "zoo.data",
}
MOVED.update(MOVED_PACKAGES)

#: names that old packages re-exported and their new modules: ``(old package, name) -> module``
MOVED_NAMES: dict[tuple[str, str], str] = {
    ("zoo.tasks", "LatentFlowTask"): "zoo.systems.shape_from_grasp.latent_flow",
    ("zoo.tasks", "VAETask"): "zoo.systems.shape_from_grasp.vae",
    ("zoo.tasks", "VoxelClassifierTask"): "zoo.systems.voxel_ldm.classifier",
    ("zoo.tasks", "VoxelLDMTask"): "zoo.systems.voxel_ldm.ldm",
    ("zoo.tasks", "VoxelVAETask"): "zoo.systems.voxel_ldm.vae",
    ("zoo.tasks", "WorldModelTask"): "zoo.systems.world_model.task",
    ("zoo.geometry", "DEFAULT_MIN_QUALITY"): "zoo.systems.shape_from_grasp.grasp_simulation",
    ("zoo.geometry", "Grasp"): "zoo.systems.shape_from_grasp.grasp_simulation",
    ("zoo.geometry", "grasp_quality"): "zoo.systems.shape_from_grasp.grasp_simulation",
    ("zoo.geometry", "simulate_grasps"): "zoo.systems.shape_from_grasp.grasp_simulation",
    ("zoo.geometry", "HAND_CONFIG_DIM"): "zoo.systems.shape_from_grasp.hand",
    ("zoo.geometry", "HandModel"): "zoo.systems.shape_from_grasp.hand",
    ("zoo.geometry", "HandPose"): "zoo.systems.shape_from_grasp.hand",
    ("zoo.geometry", "config_from_pose"): "zoo.systems.shape_from_grasp.hand",
    ("zoo.viz", "plot_shapes_with_grasps"): "zoo.systems.shape_from_grasp.grasp_figure",
    ("zoo.systems.shape_from_grasp.grasp_data", "check_split_settings"): "zoo.data.shape_specs",
    ("zoo.systems.shape_from_grasp.grasp_data", "procedural_specs"): "zoo.data.shape_specs",
    ("zoo.systems.shape_from_grasp.grasp_data", "mesh_file_specs"): "zoo.data.shape_specs",
    ("zoo.datamodules", "GraspDataModule"): "zoo.systems.shape_from_grasp.datamodule",
    ("zoo.datamodules", "ShapeGraspDataset"): "zoo.systems.shape_from_grasp.datamodule",
}


def _warn(old: str, new: str) -> None:
    """The warning, attributed to the code that asked for the old path (the first frame outside
    this module, a package's ``__getattr__`` and importlib), so that Python's default filters
    show it where they show a deprecation of the caller's own code."""
    frame, level = sys._getframe(1), 1
    while frame is not None and (
        frame.f_globals.get("__name__") == __name__
        or frame.f_code.co_name == "__getattr__"
        or frame.f_code.co_filename.startswith("<frozen importlib")
    ):
        # warnings.warn skips importlib's own frames when it counts: they count for nothing
        level += not frame.f_code.co_filename.startswith("<frozen importlib")
        frame = frame.f_back
    warnings.warn(
        f"{old} moved to {new}; the old path goes in zoo {REMOVED_IN}",
        DeprecationWarning,
        stacklevel=level + 1,
    )


def moved_name(package: str, name: str) -> Any:
    """The object ``name`` that ``package`` used to export, with a ``DeprecationWarning``
    (a package's module ``__getattr__`` calls this).

    Raises:
        AttributeError: ``package`` never exported ``name``.
    """
    module = MOVED_NAMES.get((package, name))
    if module is None:
        raise AttributeError(f"module {package!r} has no attribute {name!r}")
    _warn(f"{package}.{name}", f"{module}.{name}")
    return getattr(importlib.import_module(module), name)


def lazy_exports(package: str, exports: dict[str, str]) -> Callable[[str], Any]:
    """A module ``__getattr__`` for ``package`` that imports ``exports[name]`` (a submodule's
    path) when ``name`` is first asked for: a system's package imports nothing heavy itself,
    so that a process pool's workers, which import one module of it, start without Lightning."""

    def __getattr__(name: str) -> Any:
        if name in exports:
            return getattr(importlib.import_module(exports[name]), name)
        return moved_name(package, name)

    return __getattr__


class _AliasLoader(importlib.abc.Loader):
    """Hands back the module ``new`` for an old name; the module keeps its own ``__spec__``
    (importlib sets the alias's on whatever ``create_module`` returns, and this puts it back,
    so that ``importlib.reload`` and anything that reads the spec see the new name)."""

    def __init__(self, new: str) -> None:
        self.new = new
        self.spec: importlib.machinery.ModuleSpec | None = None

    def create_module(self, spec: importlib.machinery.ModuleSpec) -> ModuleType:
        _warn(spec.name, self.new)
        module = importlib.import_module(self.new)
        self.spec = module.__spec__
        return module

    def exec_module(self, module: ModuleType) -> None:
        """The new module ran when it was imported: give it back its own spec."""
        module.__spec__ = self.spec


class MovedModuleFinder(importlib.abc.MetaPathFinder):
    """Finds an old module path of :data:`MOVED` and hands back the new module."""

    def find_spec(
        self, fullname: str, path: Any = None, target: Any = None
    ) -> importlib.machinery.ModuleSpec | None:
        new = MOVED.get(fullname)
        if new is None:
            return None
        package = fullname in MOVED_PACKAGES
        return importlib.machinery.ModuleSpec(fullname, _AliasLoader(new), is_package=package)


def install() -> None:
    """Put the finder of old paths on ``sys.meta_path`` (once; ``import zoo`` calls it)."""
    if not any(isinstance(f, MovedModuleFinder) for f in sys.meta_path):
        sys.meta_path.insert(0, MovedModuleFinder())

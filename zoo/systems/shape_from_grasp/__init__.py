"""Shape from grasp: a shape estimated from the contacts of one grasp, or of several touches.

After *Latent shape representation for tactile exploration*: an occupancy VAE encodes shapes
into latents (``task/vae``), and latent flow matching (or DDPM, EDM) conditioned on the grasp's
contacts and normals samples them (``task/latent_flow``), from a Gaussian or from a warm start
at the contacts' encoding. The main job, ``zoo fit recipes/cond_fm_contacts.yaml``.

What the folder holds:

- tasks: ``latent_flow`` (the flow stage, a thin specialisation of
  :class:`~zoo.tasks.latent_generative.LatentGenerativeTask`), ``vae`` (the occupancy VAE),
  ``shape_data`` (what both read of a batch), ``shape_metrics`` (the evaluation rows),
  ``retrieval`` (the nearest training shape), ``refine`` (contact-consistent refinement),
  ``touches`` (the union of several touches as one condition);
- data: ``grasp_data`` (preparing the procedural grasp dataset), ``datamodule``
  (``datamodule/grasps``), ``grasp_simulation`` and ``hand`` (the kinematic four-finger hand),
  ``grasp_file`` (a user's grasp as JSON or npz);
- pictures: ``grasp_figure``, ``shape_estimates``, ``estimate_figures``, ``latent_space``,
  ``touch_plot``;
- commands: ``sample`` (``zoo sample`` of a flow checkpoint), ``touch_experiment`` and
  ``active_touch`` (``zoo touches``: shape estimates after 1 to T touches, the next one chosen).
"""

from zoo.moved import lazy_exports

__all__ = ["HIGHER_IS_BETTER", "ContactRetrieval", "LatentFlowTask", "ShapeRowMetrics", "VAETask"]
__getattr__ = lazy_exports(
    __name__,
    {
        "LatentFlowTask": "zoo.systems.shape_from_grasp.latent_flow",
        "VAETask": "zoo.systems.shape_from_grasp.vae",
        "ContactRetrieval": "zoo.systems.shape_from_grasp.retrieval",
        "HIGHER_IS_BETTER": "zoo.systems.shape_from_grasp.shape_metrics",
        "ShapeRowMetrics": "zoo.systems.shape_from_grasp.shape_metrics",
    },
)

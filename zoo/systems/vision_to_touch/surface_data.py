"""What the vision-to-touch tasks read from their datamodule (``datamodule/surfaces`` provides
it)."""

from __future__ import annotations

from zoo.errors import RecipeError
from zoo.models.tactile_codes import TactileCode

#: what the tactile tasks read of their datamodule's class (their ``datamodule_needs``, ``READS`` their ``datamodule_reads``; the
#: ``view_angles`` they also read are the instance's, set from the data node)
MEMBERS = ("property_names", "targets", "view_images", "types")
READS = "surface images with tactile properties (datamodule/surfaces)"


def check_surface_data(datamodule: object, task: str, code: TactileCode | None = None) -> None:
    """Refuse data with another number of properties than the code holds."""
    names = datamodule.property_names
    if code is not None and code.properties != len(names):
        raise RecipeError(
            f"task/{task}: the tactile code holds {code.properties} properties a location but "
            f"the data has {len(names)}; set task.code.properties: {len(names)}"
        )


def check_code_locations(code: TactileCode, locations: int, task: str) -> None:
    """Refuse data measured at another number of locations than the code holds."""
    if code.locations != locations:
        raise RecipeError(
            f"task/{task}: the tactile code holds {code.locations} locations but the data has "
            f"{locations}; set task.code.locations: {locations}"
        )

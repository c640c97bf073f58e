"""Image codes of tactile property vectors (``tactile_code/<name>``): vision to touch translates a
surface image into such a code image and reads the properties back from it."""

from zoo.models.tactile_codes.base import TactileCode
from zoo.models.tactile_codes.gasf import GASF

__all__ = ["GASF", "TactileCode"]

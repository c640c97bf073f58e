"""The Gramian Angular Summation Field of a tactile sequence, ``tactile_code/gasf`` (vision to
touch, Sec. 3.1, after Wang & Oates 2015).

The ``L × P`` values of an item are ordered location-major into a sequence of ``n = L P``
(location 1's ``P`` properties, then location 2's, ...), rescaled by the fixed range
(``x = value / value_range``, in ``[0, 1]``; not by each sample's min and max, which could not
be inverted), and coded as

    φᵢ = arccos(xᵢ),    GASFᵢⱼ = cos(φᵢ + φⱼ) = xᵢ xⱼ − √(1 − xᵢ²) √(1 − xⱼ²)    (Eq. 1-3)

an ``n × n`` image in ``[-1, 1]``. Its diagonal is ``cos(2φᵢ)``, from which ``xᵢ = √((GASFᵢᵢ +
1) / 2)`` (Eq. 4, exact on ``[0, 1]``). The networks see a side ``size``:

- ``size = k n`` (``k`` an integer, ``layout: upsample``): every cell becomes a ``k × k`` block
  (nearest up-sampling); the inverse reads the ``k`` diagonal pixels of each diagonal block
  and averages them;
- ``size > n`` (``layout: pad``): the ``n × n`` field at the top left, the rest ``pad_value``;
  the inverse reads the first ``n`` diagonal pixels.

A generated image's diagonal is clamped to ``[-1, 1]`` before the inverse. The paper's size:
``n = 75`` (5 locations × 15 properties).

Exact means exact in float64 (round trip within 1e-12). In float32 the square root of Eq. 4
loses the values near 0, where ``GASFᵢᵢ = 2xᵢ² − 1`` is near −1: values within about 2 % of
the range's bottom come back within 0.02 units (of 100) of themselves, the rest within 1e-3;
:meth:`GASF.decode` of a network's float32 output is limited by the network long before that.
"""

from __future__ import annotations

from typing import Literal

import torch
import torch.nn.functional as F

from zoo.models.tactile_codes.base import TactileCode
from zoo.registry import TACTILE_CODES


@TACTILE_CODES.register("gasf")
class GASF(TactileCode):
    """Gramian Angular Summation Field code (module docstring).

    Args:
        locations: ``L``, measured locations per item.
        properties: ``P``, properties per location.
        size: the side of the code images (``null``: ``L P``, the field itself).
        layout: ``upsample`` (``size`` a multiple of ``L P``) or ``pad`` (``size >= L P``).
        value_range: the values' fixed range, ``[0, value_range]`` (100 for the paper's).
        pad_value: the value of the padding (``layout: pad``).

    Example:
        >>> code = GASF(locations=5, properties=15, size=150)
        >>> values = torch.rand(2, 5, 15) * 100
        >>> code.encode(values).shape
        torch.Size([2, 1, 150, 150])
        >>> torch.allclose(code.decode_locations(code.encode(values)), values, atol=1e-3)
        True
    """

    def __init__(
        self,
        locations: int = 5,
        properties: int = 15,
        size: int | None = None,
        layout: Literal["upsample", "pad"] = "upsample",
        value_range: float = 100.0,
        pad_value: float = -1.0,
    ) -> None:
        super().__init__()
        if locations < 1 or properties < 1:
            raise ValueError(
                f"locations and properties must be >= 1, got {locations}, {properties}"
            )
        n = locations * properties
        size = n if size is None else int(size)
        if layout == "upsample" and size % n:
            raise ValueError(
                f"tactile_code.size={size} is not a multiple of {n} (= {locations} locations × "
                f"{properties} properties): choose {n * max(1, size // n)} or {n * (size // n + 1)}"
                ", or layout: pad"
            )
        if layout == "pad" and size < n:
            raise ValueError(f"tactile_code.size={size} is smaller than the field's side {n}")
        if layout not in ("upsample", "pad"):
            raise ValueError(f"tactile_code.layout must be 'upsample' or 'pad', got {layout!r}")
        if value_range <= 0:
            raise ValueError(f"tactile_code.value_range must be > 0, got {value_range}")
        self.locations, self.properties, self.size = locations, properties, size
        self.layout = layout
        self.value_range = float(value_range)
        self.pad_value = float(pad_value)
        self.n = n

    def sequence(self, values: torch.Tensor) -> torch.Tensor:
        """``(B, L, P)`` values -> ``(B, L P)`` rescaled sequence in ``[0, 1]``, location-major.

        Raises:
            ValueError: another shape, or values outside ``[0, value_range]``.
        """
        expected = (self.locations, self.properties)
        if values.dim() != 3 or tuple(values.shape[1:]) != expected:
            raise ValueError(f"GASF.encode takes values (B, {expected[0]}, {expected[1]}), got "
                             f"{tuple(values.shape)}")  # fmt: skip
        x = values.reshape(len(values), self.n) / self.value_range
        if x.numel() and (x.min() < -1e-6 or x.max() > 1 + 1e-6):
            raise ValueError(f"GASF codes values in [0, {self.value_range:g}]; got "
                             f"{float(values.min()):g} to {float(values.max()):g}")  # fmt: skip
        return x.clamp(0, 1)

    def field(self, x: torch.Tensor) -> torch.Tensor:
        """``(B, n)`` sequence in ``[0, 1]`` -> ``(B, n, n)`` GASF, ``cos(φᵢ + φⱼ)``."""
        sine = torch.sqrt((1 - x * x).clamp(min=0))
        return x[:, :, None] * x[:, None, :] - sine[:, :, None] * sine[:, None, :]

    def encode(self, values: torch.Tensor) -> torch.Tensor:
        gasf = self.field(self.sequence(values))[:, None]
        if self.size == self.n:
            return gasf
        if self.layout == "upsample":
            return F.interpolate(gasf, scale_factor=self.size // self.n, mode="nearest")
        pad = self.size - self.n
        return F.pad(gasf, (0, pad, 0, pad), value=self.pad_value)

    def diagonal(self, images: torch.Tensor) -> torch.Tensor:
        """``(B, 1, S, S)`` -> ``(B, n)``: each cell's diagonal value, ``cos(2φᵢ)`` (the
        mean of its block's diagonal pixels when up-sampled)."""
        if images.dim() != 4 or tuple(images.shape[1:]) != (1, self.size, self.size):
            raise ValueError(f"GASF decodes images (B, 1, {self.size}, {self.size}), got "
                             f"{tuple(images.shape)}")  # fmt: skip
        diag = torch.diagonal(images[:, 0], dim1=-2, dim2=-1)
        if self.layout == "upsample":
            return diag.reshape(len(images), self.n, self.size // self.n).mean(-1)
        return diag[:, : self.n]

    def decode_locations(self, images: torch.Tensor) -> torch.Tensor:
        """Eq. 4 on the diagonal: ``x = √((d + 1) / 2)``, back to ``(B, L, P)`` values."""
        d = self.diagonal(images).clamp(-1, 1)
        x = torch.sqrt((d + 1) / 2)
        return (x * self.value_range).reshape(len(images), self.locations, self.properties)

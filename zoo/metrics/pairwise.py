"""Pairwise Euclidean distances of two point or vector sets, a bounded block of pairs at a time.

Every set metric that compares all pairs (Coverage, Density, MMD², PointFlow's Chamfer
matrices, and the Chamfer distance with ``method="blocks"``) computes its squared distances
here, as one matrix product of augmented coordinates on the tensors' own device::

    [x, |x|^2, 1] . [-2 y, 1, |y|^2] = |x|^2 + |y|^2 - 2 x.y = |x - y|^2

That expansion is fast but rounds: in float32 it is off by up to :func:`rounding_bound`. Where a
metric compares a distance with a threshold (a k-NN radius), it settles the pairs within that
bound of the threshold with :func:`exact_distances`, the direct ``sqrt(sum((x - y)^2))`` in
float64, so that its counts are those of exact arithmetic; where it only sums (MMD²), the rounding
stays far below the statistic's own noise.
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Iterator

import torch

#: Pairs in one block: 2^20 float32 distances take 4 MiB.
DEFAULT_BLOCK_PAIRS = 2**20
# The widest block: longer rows cost fewer top-k merges, shorter ones stay in cache.
_MAX_COLUMNS = 2048


def augmented(x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """The left ``[x, |x|^2, 1]`` and right ``[-2 x, 1, |x|^2]`` factors of ``x (..., N, D)``,
    each ``(..., N, D + 2)``: ``left(x) @ right(y).mT`` is the squared distance matrix of ``x``
    and ``y``, in their dtype, batch dimensions broadcast (not clamped at 0)."""
    sq = x.square().sum(-1, keepdim=True)
    ones = torch.ones_like(sq)
    return torch.cat([x, sq, ones], dim=-1), torch.cat([-2 * x, ones, sq], dim=-1)


def exact_distances(x: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
    """``|x - y|`` of paired rows, ``(..., D)`` broadcast to ``(...)``: the direct difference in
    float64, the value every threshold test of zoo's set metrics is decided on.

    "Exact" here means this one formula, summed over ``D`` in torch's order: numpy and scipy
    sum in other orders and may differ in the last bit, so where exact arithmetic would have a
    tie that float64 cannot represent, they may break it differently.
    """
    return (x.double() - y.double()).square().sum(-1).sqrt()


def rounding_bound(dim: int) -> float:
    """``c`` such that the float32 expansion's ``|x - y|^2`` is within ``c (|x|^2 + |y|^2)``
    of the exact value, for ``dim``-dimensional float64 vectors rounded to float32.

    The inputs' rounding, the ``dim + 2``-term dot product (``(dim + 2) u`` for any summation
    order) and the norms' own sums give about ``(2 dim + 4) u (|x| + |y|)^2``, with ``u`` the
    unit roundoff, which is at most twice that in ``|x|^2 + |y|^2``; ``c`` doubles it again for
    the rounding of the thresholds it is compared with. Results in float32's subnormal range
    (flushed to zero on some hardware) round absolutely, not relatively:
    :func:`underflow_bound` covers them.
    """
    unit = torch.finfo(torch.float32).eps / 2
    return 4 * (2 * dim + 8) * unit


def underflow_bound(dim: int) -> float:
    """An absolute allowance for the float32 expansion's results below float32's smallest normal
    number: ``2 dim + 8`` roundings of at most that number each, doubled. :class:`BlockDistances`
    scales the data to about 1, so it matters only for pairs closer than about 1e-19 of the
    data's spread."""
    return 2 * (2 * dim + 8) * torch.finfo(torch.float32).tiny


@contextlib.contextmanager
def full_precision_matmul() -> Iterator[None]:
    """Float32 matrix products in full IEEE precision inside the block (no TF32 or bfloat16
    passes, which ``torch.set_float32_matmul_precision("high")`` or
    ``torch.backends.cuda.matmul.fp32_precision = "tf32"`` allow): :func:`rounding_bound`
    assumes them. The settings are restored afterwards; they are global to the process.
    """
    backends = [
        b.matmul
        for b in (torch.backends.cuda, torch.backends.mkldnn)
        if hasattr(getattr(b, "matmul", None), "fp32_precision")
    ]
    if not backends:  # torch before the per-backend settings
        before = torch.get_float32_matmul_precision()
        torch.set_float32_matmul_precision("highest")
        try:
            yield
        finally:
            torch.set_float32_matmul_precision(before)
        return
    saved = [b.fp32_precision for b in backends]
    for b in backends:
        b.fp32_precision = "ieee"
    try:
        yield
    finally:
        for b, value in zip(backends, saved, strict=True):
            b.fp32_precision = value


class BlockDistances:
    """Float32 squared distances between the rows of ``x (N, D)`` and ``y (M, D)``, a block at
    a time, in units of the data's own scale.

    Both sets are shifted by ``shift`` (default: the mean of ``y``) and multiplied by a power of
    two, ``scale``, that brings their largest coordinate to between 0.5 and 1: the rounding is
    then relative to the spread of the data, not to its offset, float32 neither overflows nor
    underflows, and scaling costs no rounding. A block holds ``scale^2 |x_i - y_j|^2``
    (:meth:`to_block_units` converts a threshold). The augmented factors are built once;
    :meth:`block` multiplies two slices of them into a buffer it reuses.

    With ``lower_bounds``, a block holds instead a value certainly below the exact squared
    distance: the allowance :meth:`tolerance` (twice the rounding error) is folded into the
    augmented coordinates, so it costs nothing and is each pair's own.

    Attributes:
        x_sq, y_sq: ``(N,)``, ``(M,)`` float64 squared norms of the shifted, scaled rows.
        bound, floor: :func:`rounding_bound` and :func:`underflow_bound` for ``D``: a block
            value is within ``(bound * (x_sq[i] + y_sq[j]) + floor) / 2`` of
            ``to_block_units(d^2)``.
    """

    def __init__(
        self,
        x: torch.Tensor,
        y: torch.Tensor,
        shift: torch.Tensor | None = None,
        lower_bounds: bool = False,
    ) -> None:
        shift = y.double().mean(0) if shift is None else shift.double()
        xs, ys = x.double() - shift, y.double() - shift
        largest = max(float(xs.abs().max()) if xs.numel() else 0.0, float(ys.abs().max()))
        if not math.isfinite(largest):
            raise ValueError("the sets hold NaN or infinite values; distances need finite ones")
        self.scale = 2.0 ** -math.frexp(largest)[1] if largest > 0 else 1.0
        xs, ys = xs * self.scale, ys * self.scale
        self.x_sq, self.y_sq = xs.square().sum(1), ys.square().sum(1)
        self.bound, self.floor = rounding_bound(x.shape[1]), underflow_bound(x.shape[1])
        self.left, _ = augmented(xs.float())
        _, right = augmented(ys.float())
        if lower_bounds:  # |x|^2 (1 - c) - floor and |y|^2 (1 - c): d^2 - c (|x|^2 + |y|^2) - floor
            self.left[:, -2] = (self.x_sq * (1 - self.bound) - self.floor).float()
            right[:, -1] = (self.y_sq * (1 - self.bound)).float()
        self.right_t = right.T.contiguous()  # (D + 2, M): column slices need no copy
        self._buffer: torch.Tensor | None = None

    def to_block_units(self, squared: torch.Tensor | float) -> torch.Tensor | float:
        """A squared distance in the block's units (exact: a power of two)."""
        return squared * self.scale**2

    def tolerance(
        self, x_sq: torch.Tensor | float, y_sq: torch.Tensor | float
    ) -> torch.Tensor | float:
        """Twice the most a block value with those squared norms may be off the exact one: the
        margin left covers rounding the threshold it is compared with."""
        return self.bound * (x_sq + y_sq) + self.floor

    def block(self, rows: slice, cols: slice) -> torch.Tensor:
        """``(len(rows), len(cols))`` float32 squared distances (or lower bounds), not
        clamped: a value may be below 0 by less than the rounding bound.

        The block is written into one buffer that the next call overwrites (use it in place,
        copy what you keep). Allocating a fresh block each time would leave the allocator's
        heap riddled with the small tensors kept between blocks: at 50,000 x 50,000 pairs the
        resident memory grew by gigabytes.
        """
        shape = (rows.stop - rows.start, cols.stop - cols.start)
        size = shape[0] * shape[1]
        if self._buffer is None or self._buffer.numel() < size:
            self._buffer = torch.empty(size, dtype=torch.float32, device=self.left.device)
        out = self._buffer[:size].view(shape)
        return torch.matmul(self.left[rows], self.right_t[:, cols], out=out)


class GrowingTensor:
    """A 1-D tensor appended to block after block, its storage doubled when full.

    What a pass over blocks keeps goes here rather than into a list of small tensors: those,
    interleaved with the pass's temporaries, fragment the allocator's heap (see
    :meth:`BlockDistances.block`).
    """

    def __init__(self, dtype: torch.dtype, device: torch.device | str = "cpu") -> None:
        self._data = torch.empty(1024, dtype=dtype, device=device)
        self._size = 0

    def extend(self, values: torch.Tensor) -> None:
        end = self._size + len(values)
        if end > len(self._data):
            grown = torch.empty(
                max(end, 2 * len(self._data)), dtype=self._data.dtype, device=self._data.device
            )
            grown[: self._size] = self._data[: self._size]
            self._data = grown
        self._data[self._size : end] = values
        self._size = end

    def tensor(self) -> torch.Tensor:
        """The values appended so far (a view)."""
        return self._data[: self._size]


def slices(n: int, size: int) -> Iterator[slice]:
    """Consecutive slices of at most ``size`` of ``range(n)``."""
    for i in range(0, n, size):
        yield slice(i, min(i + size, n))


def check_block_pairs(block_pairs: int, owner: str) -> int:
    """``block_pairs`` when it is a whole number of at least 1; a ValueError naming ``owner``
    otherwise."""
    if isinstance(block_pairs, bool) or not isinstance(block_pairs, int) or block_pairs < 1:
        raise ValueError(
            f"{owner}: block_pairs must be a whole number of at least 1, got {block_pairs!r}"
        )
    return block_pairs


def block_shape(m: int, block_pairs: int) -> tuple[int, int]:
    """``(rows, columns)`` of the blocks of an ``(n, m)`` matrix: rows as long as ``m``, up to
    2,048 columns (and ``block_pairs``), then as many rows as ``block_pairs`` allows."""
    check_block_pairs(block_pairs, "block_shape")
    columns = max(1, min(m, block_pairs, _MAX_COLUMNS))
    return max(1, block_pairs // columns), columns


def block_slices(n: int, m: int, block_pairs: int) -> Iterator[tuple[slice, slice]]:
    """Row and column slices of the blocks of an ``(n, m)`` matrix (:func:`block_shape`)."""
    rows, columns = block_shape(m, block_pairs)
    for row_slice in slices(n, rows):
        for column_slice in slices(m, columns):
            yield row_slice, column_slice


def upper_block_slices(n: int, block_pairs: int) -> Iterator[tuple[slice, slice]]:
    """Square blocks of a symmetric ``(n, n)`` matrix on or above its diagonal, each of at most
    ``block_pairs`` pairs: the pairs ``i < j`` once each, with :func:`mask_lower_`."""
    side = max(1, math.isqrt(check_block_pairs(block_pairs, "upper_block_slices")))
    for rows in slices(n, side):
        for cols in slices(n, side):
            if cols.start >= rows.start:
                yield rows, cols


def mask_lower_(block: torch.Tensor, rows: slice, cols: slice) -> torch.Tensor:
    """``block`` with its entries ``(i, j)``, ``j <= i`` (global indices), set to ``+inf`` in
    place: a squared distance there counts in no threshold and in no Gaussian kernel sum."""
    if cols.start < rows.stop:  # the block reaches the diagonal
        i = torch.arange(rows.start, rows.stop, device=block.device)
        j = torch.arange(cols.start, cols.stop, device=block.device)
        block.masked_fill_(j[None, :] <= i[:, None], torch.inf)
    return block

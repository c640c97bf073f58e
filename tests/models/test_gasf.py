"""The Vision2Touch paper's GASF code: pyts' transform on the rescaled sequence (a slow test: pyts
compiles at
import), the exact inverse of Eq. 4 on every layout, and its errors."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from zoo.models.tactile_codes import GASF
from zoo.registry import TACTILE_CODES


def values(n: int = 6, seed: int = 0) -> torch.Tensor:
    """(n, 5, 15) float64 values in 0-100, the range's ends included."""
    v = torch.rand(n, 5, 15, generator=torch.Generator().manual_seed(seed), dtype=torch.float64)
    v[0, 0, 0], v[0, 0, 1] = 0.0, 1.0
    return v * 100


@pytest.mark.slow  # importing pyts compiles its numba kernels: about 45 s here
def test_the_field_equals_pyts_on_the_location_major_sequence_rescaled_by_100():
    from pyts.image import GramianAngularField

    v = values()
    sequence = v.reshape(len(v), 75).numpy() / 100  # location 1's 15, then location 2's, ...
    reference = GramianAngularField(method="summation", sample_range=None).fit_transform(sequence)
    ours = GASF().encode(v)
    assert ours.shape == (6, 1, 75, 75)
    np.testing.assert_allclose(ours[:, 0].numpy(), reference, atol=1e-12)
    # location-major: cell (15, 15) is location 2's first property
    x = v[1, 1, 0] / 100
    assert float(ours[1, 0, 15, 15]) == pytest.approx(float(2 * x * x - 1), abs=1e-12)


@pytest.mark.parametrize(
    ("size", "layout"), [(None, "upsample"), (150, "upsample"), (225, "upsample"), (96, "pad")]
)
def test_the_inverse_reads_the_diagonal_exactly_on_every_layout(size, layout):
    code = GASF(size=size, layout=layout)
    v = values()
    images = code.encode(v)
    assert images.shape[-1] == (size or 75)
    np.testing.assert_allclose(code.decode_locations(images).numpy(), v.numpy(), atol=1e-6)
    np.testing.assert_allclose(code.decode(images).numpy(), v.mean(1).numpy(), atol=1e-6)
    if layout == "pad":
        assert float(images[0, 0, -1, -1]) == -1.0  # the padding


def test_an_upsampled_code_is_nearest_neighbour_blocks_and_its_inverse_averages_each_block():
    code = GASF(size=150)
    v = values(2)
    images = code.encode(v)
    field = GASF().encode(v)
    assert torch.equal(images[:, :, ::2, ::2], field) and torch.equal(
        images[:, :, 1::2, 1::2], field
    )
    # a generated image: each cell's two diagonal pixels disagree; the inverse takes their mean
    noisy = images.clone()
    noisy[:, 0, 0, 0] += 0.02
    noisy[:, 0, 1, 1] -= 0.02
    np.testing.assert_allclose(code.decode_locations(noisy).numpy(), v.numpy(), atol=1e-3)


def test_a_generated_image_outside_the_range_is_clamped_before_the_inverse():
    code = GASF(locations=1, properties=3)
    images = torch.tensor([[[[1.5, 0, 0], [0, -2.0, 0], [0, 0, 0.0]]]])
    decoded = code.decode_locations(images)[0, 0]
    np.testing.assert_allclose(decoded.numpy(), [100.0, 0.0, 100 * np.sqrt(0.5)], atol=1e-5)


def test_bad_sizes_and_values_are_refused_with_what_to_change():
    with pytest.raises(ValueError, match="not a multiple of 75.*choose 75 or 150"):
        GASF(size=128)
    with pytest.raises(ValueError, match="smaller than the field's side 75"):
        GASF(size=64, layout="pad")
    with pytest.raises(ValueError, match=r"in \[0, 100\]; got .*120"):
        GASF().encode(torch.full((1, 5, 15), 120.0))
    with pytest.raises(ValueError, match=r"\(B, 5, 15\)"):
        GASF().encode(torch.zeros(1, 75))
    with pytest.raises(ValueError, match=r"images \(B, 1, 75, 75\)"):
        GASF().decode(torch.zeros(1, 1, 80, 80))


def test_gasf_is_a_registered_tactile_code():
    code = TACTILE_CODES.build({"name": "gasf", "size": 150}, "task.code")
    assert isinstance(code, GASF) and code.size == 150

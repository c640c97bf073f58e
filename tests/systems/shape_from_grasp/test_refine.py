"""Contact-consistent refinement on a toy decoder whose shape is known in closed form."""

from __future__ import annotations

import pytest
import torch

from zoo.systems.shape_from_grasp.refine import constraint_loss, refine_latents, touch_constraints


def toy_logits(z: torch.Tensor, points: torch.Tensor) -> torch.Tensor:
    """Solid where ``x < z[0] / 10``: a half-space whose face the first latent moves."""
    return z[:, :1] - 10 * points[..., 0]


def one_contact(x: float = 0.1) -> dict[str, torch.Tensor]:
    """A contact on the face x = ``x`` with outward normal +x, and one free point beyond it."""
    return {
        "contacts": torch.tensor([[[x, 0.0, 0.0]]]),
        "normals": torch.tensor([[[1.0, 0.0, 0.0]]]),
        "contact_mask": torch.ones(1, 1, dtype=torch.bool),
        "free_points": torch.tensor([[[x + 0.1, 0.0, 0.0]]]),
        "free_mask": torch.ones(1, 1, dtype=torch.bool),
    }


def test_constraints_are_the_points_either_side_of_each_contact_and_the_free_space() -> None:
    points, solid, mask = touch_constraints(one_contact(), offset=0.02)
    torch.testing.assert_close(points[0, :, 0], torch.tensor([0.08, 0.12, 0.2]))
    assert solid[0].tolist() == [True, False, False]
    assert mask.all()


def test_refinement_lowers_its_loss_and_moves_the_face_to_the_contact() -> None:
    points, solid, mask = touch_constraints(one_contact(0.1))
    z0 = torch.zeros(1, 4)  # face at x = 0: the inner point 0.08 decodes empty, a violation
    before = constraint_loss(toy_logits(z0, points), solid, mask)
    z = refine_latents(toy_logits, z0, points, solid, mask, steps=40, lr=0.1, prior=0.01)
    after = constraint_loss(toy_logits(z, points), solid, mask)
    assert before.item() == pytest.approx(0.8 / 3)  # relu(0.8 - 0) over three points
    assert after.item() < 0.1 * before.item()
    assert 0.8 <= z[0, 0].item() < 1.2  # the face between the inner (0.08) and outer (0.12) point
    torch.testing.assert_close(z[0, 1:], z0[0, 1:])  # the latents no constraint reads stay put


def test_a_latent_that_meets_every_constraint_is_left_unchanged() -> None:
    points, solid, mask = touch_constraints(one_contact(0.1))
    z0 = torch.tensor([[1.0, 0.3, -0.2, 0.5]])  # face at x = 0.1: solid 0.08, empty 0.12, 0.2
    assert constraint_loss(toy_logits(z0, points), solid, mask).item() == 0
    z = refine_latents(toy_logits, z0, points, solid, mask, steps=20)
    assert torch.equal(z, z0)


def test_the_prior_keeps_the_latent_near_its_sample() -> None:
    points, solid, mask = touch_constraints(one_contact(0.3))  # asks the face to move to 0.3
    z0 = torch.zeros(1, 4)
    loose = refine_latents(toy_logits, z0, points, solid, mask, steps=60, lr=0.1, prior=0.0)
    tight = refine_latents(toy_logits, z0, points, solid, mask, steps=60, lr=0.1, prior=10.0)
    assert tight[0, 0].abs() < loose[0, 0].abs()


def test_refinement_works_inside_inference_mode_as_evaluation_runs_it() -> None:
    points, solid, mask = touch_constraints(one_contact(0.1))
    with torch.inference_mode():
        z = refine_latents(toy_logits, torch.zeros(1, 4), points, solid, mask, steps=10, lr=0.1)
    assert z[0, 0] > 0


def test_negative_steps_are_refused() -> None:
    points, solid, mask = touch_constraints(one_contact())
    with pytest.raises(ValueError, match="refine steps"):
        refine_latents(toy_logits, torch.zeros(1, 4), points, solid, mask, steps=-1)

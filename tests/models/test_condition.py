"""The condition a conditioner returns and a denoiser reads."""

from __future__ import annotations

import pytest
import torch

from zoo.models.condition import Condition, ConditionSizes


def test_a_condition_knows_its_batch_and_sizes_and_masks_its_tokens_by_default():
    cond = Condition(pooled=torch.zeros(3, 8), tokens=torch.zeros(3, 5, 16))
    assert len(cond) == 3 and cond.sizes == ConditionSizes(pooled=8, tokens=16)
    assert cond.mask.dtype == torch.bool and cond.mask.shape == (3, 5) and cond.mask.all()
    assert cond.sizes.present == ("pooled", "tokens")
    concat = Condition(concat=torch.zeros(2, 6, 4, 4))
    assert concat.sizes == ConditionSizes(concat=6) and len(concat) == 2


def test_dropping_fields_and_mapping_tensors():
    mask = torch.tensor([[True, False], [True, True]])
    cond = Condition(pooled=torch.ones(2, 4), tokens=torch.ones(2, 2, 3), mask=mask)
    no_tokens = cond.drop("tokens")
    assert no_tokens.tokens is None and no_tokens.mask is None and no_tokens.pooled is cond.pooled
    assert cond.drop("pooled").tokens is cond.tokens  # the original is unchanged
    first = cond.map(lambda t: t[:1])
    assert len(first) == 1 and torch.equal(first.mask, mask[:1])
    with pytest.raises(ValueError, match="unknown condition fields \\['token'\\]"):
        cond.drop("token")  # type: ignore[arg-type]


@pytest.mark.parametrize(
    "fields, message",
    [
        ({"pooled": torch.zeros(2, 3, 4)}, "pooled must have 2 dimensions"),
        ({"tokens": torch.zeros(2, 4)}, "tokens must have 3 dimensions"),
        ({"mask": torch.ones(2, 3, dtype=torch.bool)}, "give tokens with it"),
        ({"tokens": torch.zeros(2, 3, 4), "mask": torch.ones(2, 4)}, "mask must be \\(B, L\\)"),
        ({"pooled": torch.zeros(2, 4), "tokens": torch.zeros(3, 1, 4)}, "batch size: \\[2, 3\\]"),
        ({"concat": torch.zeros(2)}, "concat must be \\(B, C', \\*spatial\\)"),
    ],
)
def test_a_malformed_condition_says_what_is_wrong(fields, message):
    with pytest.raises(ValueError, match=message):
        Condition(**fields)


def test_sizes_are_non_negative_integers():
    with pytest.raises(ValueError, match="condition size tokens must be an integer >= 0"):
        ConditionSizes(tokens=-1)

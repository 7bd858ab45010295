"""``eval_mode``: eval inside the block, the module's training mode restored after."""

from __future__ import annotations

import pytest
from torch import nn

from dreamwalker.nn_modes import eval_mode


def test_a_training_module_is_in_eval_mode_inside_and_training_after_even_on_error():
    model = nn.Sequential(nn.Linear(2, 2), nn.Dropout(0.5)).train()
    with eval_mode(model):
        assert not model.training and not model[1].training
    assert model.training and model[1].training
    with pytest.raises(RuntimeError), eval_mode(model):
        raise RuntimeError("inside")
    assert model.training and model[1].training


def test_a_module_in_eval_mode_stays_so():
    model = nn.Sequential(nn.Linear(2, 2), nn.Dropout(0.5)).eval()
    with eval_mode(model) as inside:
        assert inside is model and not model.training
    assert not model.training and not model[1].training

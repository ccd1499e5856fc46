"""The lumped model's own checks: one friction coefficient per contact."""
import dataclasses

import numpy as np
import pytest

from fingersim.case import parse_case
from fingersim.model.lumped import build_lumped_model


def test_mu_is_one_coefficient_per_contact_from_the_case():
    model = build_lumped_model(parse_case({"contact": {"mu": 0.7}}))
    assert model.mu.shape == (model.n_contact,) == (5,)
    assert model.mu.tolist() == [0.7] * 5


def test_a_replaced_mu_is_checked_and_copied():
    model = build_lumped_model(parse_case({}))
    mu = np.linspace(0.1, 0.5, 5)
    other = dataclasses.replace(model, mu=mu)
    mu[0] = 9.0  # the model keeps its own copy
    assert other.mu[0] == pytest.approx(0.1)
    with pytest.raises(ValueError, match=r"one coefficient per contact, \(5,\)"):
        dataclasses.replace(model, mu=np.ones(4))
    with pytest.raises(ValueError, match="finite and >= 0"):
        dataclasses.replace(model, mu=np.array([0.5, -0.1, 0.5, 0.5, 0.5]))
    with pytest.raises(ValueError, match="finite and >= 0"):
        dataclasses.replace(model, mu=np.array([0.5, np.nan, 0.5, 0.5, 0.5]))

"""The contact-zone predictor of the FE procedure (``predictor.predicted_contact``): a power law of the load.

Only the starting active set of an increment comes from it (the exact active-set test at
convergence decides the answer), so what is checked is the prediction itself: for a contact whose
half-width follows a = c F^beta exactly, the zone predicted from two earlier increments is the
exact one at any later load, and it is None where no prediction applies.
"""
from __future__ import annotations

import numpy as np
import pytest

from fingersim.engine.fe.predictor import predicted_contact
from fingersim.engine.fe.state import FEState
from fingersim.model.fe.model import FEModel

DIST = np.linspace(0.0, 4e-3, 161)  # (m,) [m] node distances from the apex, 25 um apart


def _model(control="force"):
    return FEModel(mesh=None, material=None, thickness=0.01, formulation="standard",
                   fixed=np.zeros(0, dtype=np.int64), surface=np.arange(len(DIST)), h0=0.0,
                   control=control, amp_time=np.array([0.0, 1.0, 6.0, 7.0, 17.0]),
                   amp_value=np.array([0.0, 10.0, 10.0, 0.0, 0.0]), duration=17.0, sensors={})


def _state(t, a):
    return FEState(t, np.zeros(1), 0.0, DIST <= a * (1 + 1e-12), np.zeros(0))


@pytest.mark.parametrize("beta", [0.3, 0.5, 0.8])
def test_power_law_edge_is_extrapolated_exactly(beta):
    m = _model()
    a_p, a_n = DIST[20], DIST[30]  # the two earlier edges sit on nodes, as held sets do
    c = a_n / 5.0 ** beta  # a = c F^beta, F = 5 N at t = 0.5 s on the 10 N/s ramp
    t_p = (a_p / c) ** (1.0 / beta) / 10.0
    prev, state = _state(t_p, a_p), _state(0.5, a_n)
    for t_new in (0.6, 0.8, 1.0):
        got = predicted_contact(DIST, m, state, prev, t_new)
        a_exact = c * m.plate_target(t_new) ** beta
        np.testing.assert_array_equal(got, DIST <= a_exact * (1 + 1e-9))
        assert got.sum() > 31  # it did grow


def test_unloading_shrinks_the_zone_and_no_prediction_where_none_applies():
    m = _model()
    hold_end = _state(6.0, 2e-3)
    shrunk = predicted_contact(DIST, m, hold_end, _state(5.5, 2e-3), 6.5)  # F 10 -> 5 N
    assert shrunk is not None
    assert DIST[shrunk].max() == pytest.approx(2e-3 * 0.5 ** 0.5, abs=DIST[1])  # Hertz exponent
    assert predicted_contact(DIST, m, _state(3.0, 2e-3), _state(2.5, 2e-3), 3.5) is None  # hold
    assert predicted_contact(DIST, m, hold_end, None, 7.0) is None  # released: F = 0
    assert predicted_contact(DIST, _model("displacement"), hold_end, None, 6.5) is None
    assert predicted_contact(DIST, m, _state(0.01, 0.0), None, 0.05) is None  # fewer than 3 held

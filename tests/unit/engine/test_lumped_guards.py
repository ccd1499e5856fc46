"""A run a guard ends keeps the last step that passed every guard, in its state and its records."""
import numpy as np
import pytest

from fingersim.case import parse_case
from fingersim.case.lumped import Output
from fingersim.errors import SimulationError
from fingersim.model.lumped import build_lumped_model
from fingersim.engine.lumped.simulate import simulate

# F_T > 2 F_N while stuck (mu large): the linearised lattice's free rotation runs away
# (docs/lumped.md, "Guards")
OVERTURN = {"contact": {"mu": 5.0}, "loads": [{"node": "s3", "fx": "8 N", "fy": "-200 gf"}],
            "integrator": {"duration": "1 s"}}


def rigid_rotation(model, q):
    """(n_rec,) [rad] sum m (X - X_c) x u / sum m |X - X_c|^2, from the records' q (n_rec, n_dof)."""
    m = model.mass
    r = model.X0 - (m[:, None] * model.X0).sum(0) / m.sum()
    u = q.reshape(len(q), -1, 2)
    return (m * (r[:, 0] * u[:, :, 1] - r[:, 1] * u[:, :, 0])).sum(1) / (m * (r ** 2).sum(1)).sum()


def overturn(every: int = 1):
    case = parse_case(OVERTURN)
    model = build_lumped_model(case)
    with pytest.raises(SimulationError) as ei:
        simulate(model, case.integrator, case.solver, Output(every=every), case.guards)
    return case, model, ei.value


def test_an_overturning_finger_stops_at_its_last_good_step():
    case, model, err = overturn()
    out = err.partial
    assert out.status == "stopped" and "overturned" in out.message
    rot = rigid_rotation(model, out.q)
    # every record passed the guard; the step after the last one is the one that failed
    assert np.all(np.abs(rot) <= case.guards.max_rotation)
    assert abs(rot[-1]) > 0.9 * case.guards.max_rotation  # it was on its way out
    assert out.final_rotation == pytest.approx(rot[-1], rel=1e-12)
    assert len(out.t) == out.steps + 1 and out.t[-1] == pytest.approx(out.steps * out.dt)
    assert err.time == pytest.approx(out.t[-1] + out.dt)
    # finite and bounded: a rotation of 0.2 rad moves the 1 cm lattice by millimetres
    assert np.all(np.isfinite(out.q)) and np.all(np.isfinite(out.v))
    assert np.abs(out.q).max() < 5e-3 and np.abs(out.v).max() < 5.0


def test_the_last_good_step_is_recorded_between_record_intervals():
    _, _, err1 = overturn(every=1)
    _, _, err7 = overturn(every=7)
    a, b = err1.partial, err7.partial
    assert a.steps == b.steps and a.steps % 7 != 0  # it fails between two records
    np.testing.assert_array_equal(b.t[:-1], a.t[:-1:7][:len(b.t) - 1])
    assert b.t[-1] == a.t[-1]  # the last record is the last good step, not the last multiple of 7
    np.testing.assert_array_equal(b.q[-1], a.q[-1])
    np.testing.assert_array_equal(b.cstatus[-1], a.cstatus[-1])
    # the accumulators count the steps that passed, whatever is recorded
    assert (b.episodes, b.max_penetration, b.lemke_calls) == (a.episodes, a.max_penetration, a.lemke_calls)

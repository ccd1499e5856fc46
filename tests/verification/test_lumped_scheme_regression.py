r"""Regression: the two one-step integrators on the seed finger, against each other and as dt -> 0.

The seed lattice (3 x 5, brief: lumped-finger.md) in its two readings, both integrators
(``theta_moreau_jean`` with theta = 1/2 and the seed's split ``moreau_rk4``), at
dt = 1e-4, 5e-5, 2.5e-5, 1.25e-5 s:

* the literal case F_T = 6.9 N, F_N = 340 gf: the finger slides and accelerates; we compare the
  centre-of-mass acceleration over the final 0.3 s of a 0.6 s run (closed form
  (F_T - mu F_N) / M_total = 31.6435 m/s^2);
* the 4.6 N reading: the finger stick-slips and stops; we compare the final rest positions of
  e1..e5 (after 1 s) and the time of the last slip (the last step in which a contact slips).

Tolerances, derived from the observed convergence
-------------------------------------------------
If x_s(h) -> x* at order p, Richardson gives |x_s(h) - x*| ~ |x_s(h) - x_s(h/2)| 2^p / (2^p - 1)
<= 2 |x_s(h) - x_s(h/2)| for p >= 1. Both schemes are only guaranteed first order here (the
split leaks momentum at O(h); non-smooth events cost a time-stepping scheme one order), so:

* acceleration: tol(h) = 2 (|a_th(h) - a_th(h/2)| + |a_rk(h) - a_rk(h/2)|). Measured:
  theta-MJ is exact to 1e-9 relative at every dt; the split's bias is 8.8e-3, 2.2e-3, 5.5e-4,
  1.4e-4 m/s^2 (order 2.0: the O(h^2) interpolation bias derived in
  test_lumped_closed_forms.test_seed_lattice_sliding_acceleration), so tol(1e-4) = 1.3e-2 and
  tol(5e-5) = 3.3e-3 m/s^2 against differences 8.8e-3 and 2.2e-3 m/s^2.
* rest positions: here the error is O(h) but not monotone in h (where the stops and landings
  fall on the step grid shifts them by an erratic O(h) amount, the same for both schemes), so
  the first-order constant is taken as the envelope over the refinement,
  C_s = max_i |x_s(h_i) - x_s(h_i / 2)| / (h_i / 2); then |x_s(h) - x*| <~ C_s h and
  tol(h) = (C_th + C_rk) h. Measured C_th = 0.26 m/s, C_rk = 0.33 m/s (about 1.5 times the
  peak slip speed, 0.19 m/s: a stop is placed to within about a step of sliding), i.e.
  tol(1e-4) = 60 um and tol(5e-5) = 30 um against differences of 7.2 and 3.3 um.
* last slip: each scheme ends the last slip within a step of the continuous stop, so the two
  agree to 2 h (measured: one step at 1e-4, the same step at 5e-5 and below).

Same limit: the difference between the schemes is much cleaner than either's own error (the
erratic event part is common to both and cancels): it halves with h, 7.2, 3.3, 1.6, 0.87 um
(= 0.064 .. 0.072 m/s times h), while each scheme's own increments are 5-8 um. We assert
halving (ratio 1.5 .. 2.8 per octave) and the regression bound 0.1 m/s times h. For the
acceleration the difference falls by ~4 per octave (ratio 3 .. 5) towards the closed form.
"""
from __future__ import annotations

import numpy as np
import pytest

from fingersim.case import parse_case
from fingersim.case.lumped import Guards, Integrator, Output, Solver
from fingersim.engine.lumped.output import SLIP, STICK
from fingersim.engine.lumped.simulate import simulate
from fingersim.model.lumped import G0, build_lumped_model

SCHEMES = ("theta_moreau_jean", "moreau_rk4")
DTS = (1e-4, 5e-5, 2.5e-5, 1.25e-5)  # [s]; the split is stable below ~1.2e-4 s
COMPARED = (1e-4, 5e-5)  # the dts at which the schemes must agree
MU = 1.5
F_N = 340e-3 * G0  # [N]


def seed_model(F_T: float):
    return build_lumped_model(parse_case({"loads": [{"node": "s3", "fx": f"{F_T} N", "fy": "-340 gf"}]}))


@pytest.fixture(scope="module")
def literal():
    """Centre-of-mass acceleration [m/s^2] over [0.3, 0.6] s, per (scheme, dt)."""
    model = seed_model(6.9)
    out = {}
    for scheme in SCHEMES:
        for dt in DTS:
            integrator = Integrator(scheme=scheme, dt=f"{float(dt)!r} s", duration="0.6 s")
            traj = simulate(model, integrator, Solver(), Output(), Guards())
            vx_cm = traj.v[:, 0::2] @ model.mass / model.total_mass
            sel = traj.t >= 0.3
            assert not np.any(traj.cstatus[sel] == STICK), "a contact sticks: not the sliding regime"
            out[scheme, dt] = float(np.polyfit(traj.t[sel], vx_cm[sel], 1)[0])
    return model, out


@pytest.fixture(scope="module")
def reading():
    """Final (x, y) of e1..e5 [m] (5, 2) and the time of the last slip [s], per (scheme, dt)."""
    model = seed_model(4.6)
    out = {}
    for scheme in SCHEMES:
        for dt in DTS:
            integrator = Integrator(scheme=scheme, dt=f"{float(dt)!r} s", duration="1.0 s")
            traj = simulate(model, integrator, Solver(), Output(), Guards())
            assert np.abs(traj.v[-1]).max() < 1e-6, "the finger has not stopped"
            slipping = np.nonzero((traj.cstatus == SLIP).any(axis=1))[0]
            assert slipping.size and traj.episodes >= 1, "no stick-slip"
            rest = traj.q[-1].reshape(-1, 2)[model.contact_nodes]
            out[scheme, dt] = (rest, float(traj.t[slipping[-1]]))
    assert [model.node_names[c] for c in model.contact_nodes] == ["e1", "e2", "e3", "e4", "e5"]
    return model, out


def test_literal_340gf_sliding_acceleration_agrees_and_converges(literal):
    model, a = literal
    a_exact = (6.9 - MU * F_N) / model.total_mass
    assert a_exact == pytest.approx(31.6435, abs=1e-4)
    for h in COMPARED:
        tol = 2 * sum(abs(a[s, h] - a[s, h / 2]) for s in SCHEMES) + 1e-6 * a_exact
        diff = abs(a["theta_moreau_jean", h] - a["moreau_rk4", h])
        assert diff <= tol, f"dt = {h}: |a_th - a_rk| = {diff:.3g} > tol {tol:.3g} m/s^2"
    # the same limit: the difference shrinks ~4x per octave, and both reach the closed form
    d = [abs(a["theta_moreau_jean", h] - a["moreau_rk4", h]) for h in DTS]
    for coarse, fine in zip(d, d[1:]):
        assert 3.0 <= coarse / fine <= 5.0, d
    for s in SCHEMES:
        err = [abs(a[s, h] - a_exact) for h in DTS]
        # alpha M damping slows the translation by a relative alpha t < 1e-6
        assert err[-1] <= 2e-5 * a_exact, (s, err)
    assert max(abs(a["theta_moreau_jean", h] - a_exact) for h in DTS) <= 1e-6 * a_exact


def test_reading_4p6N_rest_positions_agree_and_converge(reading):
    _, r = reading
    x = {k: v[0] for k, v in r.items()}
    C = {s: max(np.abs(x[s, h] - x[s, h / 2]).max() / (h / 2) for h in DTS[:-1]) for s in SCHEMES}
    assert all(0.05 < C[s] < 0.5 for s in SCHEMES), C  # [m/s] an O(h) envelope of slip speeds
    for h in COMPARED:
        tol = (C["theta_moreau_jean"] + C["moreau_rk4"]) * h
        diff = np.abs(x["theta_moreau_jean", h] - x["moreau_rk4", h]).max()
        assert diff <= tol, f"dt = {h}: rest positions differ by {diff:.3g} m > tol {tol:.3g} m"
    # the same limit: the difference is first order and clean
    d = [np.abs(x["theta_moreau_jean", h] - x["moreau_rk4", h]).max() for h in DTS]
    for h, dh in zip(DTS, d):
        assert dh <= 0.1 * h, d  # [m]: 0.1 m/s x h (measured 0.064 .. 0.072 m/s)
    for coarse, fine in zip(d, d[1:]):
        assert 1.5 <= coarse / fine <= 2.8, d
    # where they stop: e1 about 1.61 mm downstream, the front e5 about 1.50 mm
    for s in SCHEMES:
        assert x[s, DTS[-1]][0, 0] == pytest.approx(1.61e-3, abs=2e-5)
        assert x[s, DTS[-1]][4, 0] == pytest.approx(1.50e-3, abs=2e-5)


def test_reading_4p6N_last_slip_time_agrees_and_converges(reading):
    _, r = reading
    t_last = {k: v[1] for k, v in r.items()}
    for h in COMPARED:
        assert abs(t_last["theta_moreau_jean", h] - t_last["moreau_rk4", h]) <= 2 * h + 1e-12
    h_min = DTS[-1]
    for s in SCHEMES:
        for h in DTS:
            assert abs(t_last[s, h] - t_last[s, h_min]) <= 2 * h + h_min, (s, h, t_last)
    assert t_last["theta_moreau_jean", h_min] == pytest.approx(0.0848, abs=1e-3)

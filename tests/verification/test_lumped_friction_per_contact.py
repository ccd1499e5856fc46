r"""Friction coefficients per contact, against the closed forms of independent blocks.

Three blocks a, b, c of mass m on the plane y = 0, no springs, no gravity, contacts listed in
that order with their own coefficients mu_a, mu_b, mu_c:

* a is 1 mm above the plane with no load: it stays OPEN (p = 0);
* b and c are pressed with F_N and pushed along the plane with F_T = F_N / 2;
* mu_b = 0.2 < 1/2: b slides, |f_T| = mu_b f_N with f_N = F_N, and accelerates at
  (F_T - mu_b F_N) / m;
* mu_c = 1 > 1/2: c sticks, f_T = -F_T, |f_T| < mu_c f_N, and does not move.

The open contact comes first, with the largest coefficient: the active set is (b, c), so a
kernel that took the coefficients by position in the active set (mu[:na]) instead of by contact
id would give b mu_a = 5 (stuck) and c mu_b = 0.2 (sliding), and both checks would fail.
"""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from fingersim.case import parse_case
from fingersim.case.lumped import Guards, Integrator, Output, Solver
from fingersim.engine.lumped.output import OPEN, SLIP, STICK
from fingersim.engine.lumped.simulate import simulate
from fingersim.model.lumped import build_lumped_model

SCHEMES = ("theta_moreau_jean", "moreau_rk4")
EPS = np.finfo(float).eps
MASS = 0.01  # [kg]
F_N = 0.1  # [N]
F_T = 0.5 * F_N  # [N]
MU = np.array([5.0, 0.2, 1.0])  # [-] a (open), b (slides), c (sticks)


def three_blocks():
    nodes = [{"name": name, "mass": f"{MASS} kg", "x": f"{0.01 * i} m", "y": "1 mm" if name == "a" else "0 m"}
             for i, name in enumerate("abc")]
    case = parse_case({
        "model": {"kind": "custom", "nodes": nodes, "damping": {"alpha": "0 1/s", "beta": "0 s"}},
        "contact": {"nodes": ["a", "b", "c"], "mu": 1.0},
        "loads": [{"node": n, "fx": f"{F_T} N", "fy": f"{-F_N} N"} for n in ("b", "c")],
    })
    return dataclasses.replace(build_lumped_model(case), mu=MU)


@pytest.mark.parametrize("scheme", SCHEMES)
@pytest.mark.parametrize("lcp", ["lemke", "pgs"])
def test_each_contact_uses_its_own_coefficient(scheme, lcp):
    model = three_blocks()
    assert model.mu.tolist() == MU.tolist()
    h = 1e-4
    integrator = Integrator(scheme=scheme, dt=f"{float(h)!r} s", duration="0.1 s")
    traj = simulate(model, integrator, Solver(lcp=lcp), Output(), Guards())
    f = traj.p[1:] / h  # (n_rec - 1, 2 nc) [N] mean contact force of each step
    fN, fT = f[:, 0::2], f[:, 1::2]
    status = traj.cstatus[1:]
    # a: never touches
    assert np.all(status[:, 0] == OPEN) and np.all(f[:, 0:2] == 0.0)
    # b: slides, the friction force at the cone's edge of its own coefficient
    assert np.all(status[:, 1] == SLIP)
    np.testing.assert_allclose(fN[:, 1], F_N, rtol=1e-12)
    np.testing.assert_allclose(np.abs(fT[:, 1]), MU[1] * fN[:, 1], rtol=1e-9)
    a_b = (F_T - MU[1] * F_N) / MASS  # [m/s^2]
    # constant forces on a free block: the trapezoidal update is exact up to round-off
    n = len(traj.t)
    np.testing.assert_allclose(traj.v[:, 2], a_b * traj.t, rtol=0, atol=10 * n * EPS * a_b * traj.t[-1])
    # c: sticks, inside the cone of its own coefficient, and does not move
    assert np.all(status[:, 2] == STICK)
    np.testing.assert_allclose(fT[:, 2], -F_T, rtol=1e-9)
    assert np.all(np.abs(fT[:, 2]) < MU[2] * fN[:, 2])
    assert np.abs(traj.q[:, 4]).max() < 1e-15
    # the slip path is b's alone: the integral of its sliding speed, a_b t^2 / 2
    assert traj.slip_path[[0, 2]].tolist() == [0.0, 0.0]
    assert traj.slip_path[1] == pytest.approx(0.5 * a_b * traj.t[-1] ** 2, rel=2e-3)

"""The local Coulomb law as a semi-smooth equation (engine/fe/friction.py): its zeros are the
Signorini-Coulomb solutions in every state, its generalised Jacobian is the derivative of each
branch, and a semi-smooth Newton method on a spring-loaded block on a rigid flat gives the closed
form of stick and slip whatever the augmentation (exact, not a penalty)."""
from __future__ import annotations

import numpy as np
import pytest

from fingersim.engine.fe.friction import OPEN, SLIP, STICK, Friction, flips, linearise, states

C = (1e3, 2e3)  # [N/m] augmentation


def test_the_zeros_are_signorini_and_coulomb():
    f = Friction(0.5)
    one = np.ones(1)
    # open: a gap, no force
    assert np.allclose(linearise([1e-4], [3e-5], [0.0], [0.0], f, one, *C).C, 0.0)
    # stick: closed, no slip, inside the cone
    lz = linearise([0.0], [0.0], [2.0], [0.7], f, one, *C)
    assert lz.state[0] == STICK and np.allclose(lz.C, 0.0)
    # slip: closed, on the cone's edge, the force opposing the slip
    lz = linearise([0.0], [1e-4], [2.0], [-1.0], f, one, *C)
    assert lz.state[0] == SLIP and np.allclose(lz.C, 0.0)
    # not solutions: penetration, sliding inside the cone, friction along the slip, a pull
    for g, u, ln, lt in ((-1e-6, 0.0, 2.0, 0.0), (0.0, 1e-4, 2.0, 0.2), (0.0, 1e-4, 2.0, 1.0),
                         (1e-4, 0.0, -0.5, 0.0)):
        assert np.abs(linearise([g], [u], [ln], [lt], f, one, *C).C).max() > 1e-9


@pytest.mark.parametrize("n", [1.0, 0.8, 1.3])
def test_the_jacobian_is_the_derivative_of_each_branch(n):
    rng = np.random.default_rng(3)
    f = Friction(0.6, n=n, p0=2e4)
    area = np.full(200, 1e-5)
    x = np.column_stack([rng.normal(0, 1e-4, 200), rng.normal(0, 1e-4, 200), rng.uniform(-1, 3, 200),
                         rng.normal(0, 1.5, 200)])
    base = linearise(*x.T, f, area, *C)
    h = np.array([1e-10, 1e-10, 1e-7, 1e-7])
    for j in range(4):
        xp, xm = x.copy(), x.copy()
        xp[:, j] += h[j]
        xm[:, j] -= h[j]
        # the same branch on both sides (points near a kink are left out)
        same = (states(*xp.T, f.mu(np.maximum(xp[:, 2] - C[0] * xp[:, 0], 0), area), *C) == base.state) & \
               (states(*xm.T, f.mu(np.maximum(xm[:, 2] - C[0] * xm[:, 0], 0), area), *C) == base.state)
        fd = (linearise(*xp.T, f, area, *C, state=base.state).C - linearise(*xm.T, f, area, *C, state=base.state).C) / (2 * h[j])
        assert same.sum() > 150
        scale = np.abs(base.dC[same, :, j]).max() + 1.0
        assert np.abs(fd[same] - base.dC[same, :, j]).max() < 1e-6 * scale, j
    assert {OPEN, STICK, SLIP} <= set(base.state.tolist())


def spring_block(friction, anchors, kx=2000.0, ky=5000.0, Ya=-1e-3, area=1e-5, c=C):
    """A point on a rigid flat (y >= 0), tied to an anchor at (X_a, Ya) by springs kx, ky [N/m];
    the anchor moves along x. Semi-smooth Newton on (x, y, lam_N, lam_T) per increment: the slip
    is x - x_n. Returns the positions, the forces and the iterations of each increment."""
    x_n, y, lam_N, lam_T = 0.0, 0.0, ky * (-Ya), 0.0
    out = []
    for Xa in anchors:
        x = x_n
        z = np.array([x, y, lam_N, lam_T])
        for it in range(1, 30):
            x, y, lam_N, lam_T = z
            lz = linearise([y], [x - x_n], [lam_N], [lam_T], friction, np.array([area]), *c)
            # equilibrium: spring + contact force = 0; then the two complementarity rows
            r = np.array([kx * (Xa - x) + lam_T, ky * (Ya - y) + lam_N, lz.C[0, 0], lz.C[0, 1]])
            if np.abs(r).max() < 1e-12 * ky * 1e-3:
                break
            J = np.zeros((4, 4))
            J[0] = [-kx, 0, 0, 1]
            J[1] = [0, -ky, 1, 0]
            for row in (0, 1):  # d/dx via u_T, d/dy via g_N
                J[2 + row] = [lz.dC[0, row, 1], lz.dC[0, row, 0], lz.dC[0, row, 2], lz.dC[0, row, 3]]
            z = z - np.linalg.solve(J, r)
        out.append((z[0], z[1], z[2], z[3], it, lz.state[0]))
        x_n = z[0]
    return np.array(out)


@pytest.mark.parametrize("c", [(1e2, 1e2), (1e3, 2e3), (1e6, 1e5)])
def test_a_dragged_block_sticks_then_slides_whatever_the_augmentation(c):
    mu, kx, ky, Ya = 0.5, 2000.0, 5000.0, -1e-3
    N = ky * (-Ya)  # [N] 5 N
    anchors = np.linspace(0.0, 3e-3, 31)
    res = spring_block(Friction(mu), anchors, kx, ky, Ya, c=c)
    x, y, lam_N, lam_T, its, st = res.T
    onset = mu * N / kx  # [m] the anchor travel at which the spring's pull reaches mu N
    stuck = anchors <= onset * (1 - 1e-9)
    assert np.allclose(y, 0.0, atol=1e-15) and np.allclose(lam_N, N, rtol=1e-12)
    assert np.allclose(x[stuck], 0.0, atol=1e-15) and (st[stuck] == STICK).all()
    assert np.allclose(lam_T[stuck], -kx * anchors[stuck], rtol=1e-12)
    slid = anchors > onset * (1 + 1e-9)
    assert np.allclose(x[slid], anchors[slid] - onset, rtol=1e-12)  # the spring holds mu N behind
    assert np.allclose(lam_T[slid], -mu * N, rtol=1e-12) and (st[slid] == SLIP).all()
    assert its.max() <= 4  # piecewise linear: exact once the state is right


def test_a_pressure_dependent_coefficient_gives_its_power_law():
    """Slip force = mu0 p0^(1-n) A^(1-n) N^n: the friction force of a skin-like power law."""
    mu0, n, p0, area = 0.8, 0.7, 1e4, 1e-5
    for Ya in (-1e-3, -2e-3, -4e-3):
        N = 5000.0 * (-Ya)
        res = spring_block(Friction(mu0, n=n, p0=p0), [0.02], 2000.0, 5000.0, Ya, area=area)
        expect = mu0 * p0 ** (1 - n) * area ** (1 - n) * N ** n
        assert res[0, 5] == SLIP and res[0, 3] == pytest.approx(-expect, rel=1e-10)
        assert res[0, 4] <= 8


def test_chattering_points_are_found():
    h = [np.array([STICK, STICK, OPEN]), np.array([SLIP, STICK, OPEN]), np.array([STICK, STICK, OPEN]),
         np.array([SLIP, STICK, STICK])]
    assert list(flips(h)) == [0]
    assert list(flips(h[:2])) == []


@pytest.mark.parametrize("bad", [dict(mu0=-0.1), dict(mu0=np.inf), dict(mu0=0.5, n=0.0), dict(mu0=0.5, p0=0.0)])
def test_a_bad_law_is_refused(bad):
    with pytest.raises(ValueError):
        Friction(**bad)

"""Tests of the contact LCP solvers (fingersim.engine.lcp).

References used here are independent of the code under test: a brute-force enumeration of
all complementary bases, the closed-form single point-mass impact, and the non-smooth
invariants of Signorini + Coulomb checked directly on (p, u).
"""
import itertools

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.linalg import null_space
from scipy.optimize import linprog

from fingersim.engine.lcp import (
    basis_inverse,
    fc2d_residual,
    fc2d_to_lcp,
    lcp_to_fc2d,
    lemke,
    lemke_workspace,
    pgs_fc2d,
)

HYP = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])


# ----------------------------------------------------------------------------------------
# helpers
# ----------------------------------------------------------------------------------------
def lcp_residual(M, q, z):
    """Natural-map residual of an LCP, ||min(z, M z + q)||_inf / (1 + ||q||_inf): 0 iff z
    solves it."""
    return float(np.abs(np.minimum(z, M @ z + q)).max() / (1.0 + np.abs(q).max()))


def basic_solution(Binv, q, zbasic):
    """(z, w, x_B) of the LCP in the basis whose inverse is Binv: x_B = B^-1 q, z_i = x_B[i]
    where z_i is basic, w_i = x_B[i] where w_i is (the kernel's warm-start fast path)."""
    xB = Binv @ q
    basic = zbasic == 1
    return np.where(basic, xB, 0.0), np.where(basic, 0.0, xB), xB


def run_lemke(M, q, max_pivots=None):
    n = q.shape[0]
    z = np.empty(n)
    w = np.empty(n)
    zb = np.zeros(n, dtype=np.uint8)
    tab = lemke_workspace(n)
    status = lemke(M, q, z, w, zb, tab, 50 * n + 10 if max_pivots is None else max_pivots)
    return status, z, w, zb


def solve_fc2d_lemke(W, q, mu):
    nc = mu.shape[0]
    M = np.empty((4 * nc, 4 * nc))
    ql = np.empty(4 * nc)
    fc2d_to_lcp(W, q, mu, M, ql)
    status, z, w, zb = run_lemke(M, ql)
    p = np.empty(2 * nc)
    lcp_to_fc2d(z, p)
    return status, p, M, ql, z, w, zb


def brute_force_lcp(M, q, tol=1e-9):
    """All basic solutions of the LCP, by enumeration of the 2^n complementary bases."""
    n = q.shape[0]
    sols = []
    for mask in itertools.product((False, True), repeat=n):
        S = np.flatnonzero(mask)
        z = np.zeros(n)
        if S.size:
            MSS = M[np.ix_(S, S)]
            zS, *_ = np.linalg.lstsq(MSS, -q[S], rcond=None)
            if np.linalg.norm(MSS @ zS + q[S]) > tol * (1 + np.abs(q).max()):
                continue
            z[S] = zS
        w = M @ z + q
        scale = tol * (1 + np.abs(q).max())
        if z.min() >= -scale and w.min() >= -scale:
            sols.append(z)
    return sols


def random_delassus(rng, nc, ndof, return_H=False):
    """W = H M^-1 H^T [m/(N s^2)] from random positive masses [kg] and a random H [-]."""
    m = rng.uniform(0.2, 5.0, ndof)
    H = rng.normal(size=(2 * nc, ndof))
    W = (H / m) @ H.T
    return (W, H) if return_H else W


def ray_certificate(H, q, mu):
    """min q . p over impulses p in null(W) (= null(H^T)) and in the friction cones, with
    sum p_N <= 1 [m/s * N s].

    A negative value certifies q not in SOL(0, M)^* for the FC2D LCP matrix M: only then may
    Lemke's method end on a ray (Cottle, Pang & Stone 1992, ray-termination argument for
    copositive M; SOL(0, M) = {z >= 0, M z >= 0, z^T M z = 0} = {p in null(W) cap K}).
    """
    N = null_space(H.T)
    if N.shape[1] == 0:
        return 0.0
    A, b = [], []
    for i, mu_i in enumerate(mu):
        A += [-N[2 * i], N[2 * i + 1] - mu_i * N[2 * i], -N[2 * i + 1] - mu_i * N[2 * i]]
        b += [0.0, 0.0, 0.0]
    A.append(N[0::2].sum(axis=0))
    b.append(1.0)
    res = linprog(q @ N, A_ub=np.array(A), b_ub=np.array(b), bounds=[(None, None)] * N.shape[1])
    assert res.status == 0
    return res.fun


def random_q(rng, nc, modes):
    """Free velocity [m/s]; mode per contact: 0 closed (q_N = 0), 1 approaching, 2 leaving,
    3 resting (q = 0)."""
    q = rng.normal(size=2 * nc)
    for i, mode in enumerate(modes):
        if mode == 0:
            q[2 * i] = 0.0
        elif mode == 1:
            q[2 * i] = -abs(q[2 * i]) - 0.01
        elif mode == 2:
            q[2 * i] = abs(q[2 * i])
        else:
            q[2 * i : 2 * i + 2] = 0.0
    return q


@st.composite
def fc2d_problems(draw, max_nc=6, spd=False):
    nc = draw(st.integers(1, max_nc))
    ndof = draw(st.integers(2 * nc, 2 * nc + 3)) if spd else draw(st.integers(1, 2 * nc + 2))
    seed = draw(st.integers(0, 2**32 - 1))
    modes = draw(st.lists(st.integers(0, 3), min_size=nc, max_size=nc))
    mu = np.array(draw(st.lists(st.floats(0.0, 2.0), min_size=nc, max_size=nc)))
    if draw(st.booleans()):
        mu[:] = mu[0]
    # Unit scales: 1/mass over six decades, velocities over four.
    w_scale = 10.0 ** draw(st.floats(-3.0, 3.0))
    q_scale = 10.0 ** draw(st.floats(-3.0, 1.0))
    rng = np.random.default_rng(seed)
    W, H = random_delassus(rng, nc, ndof, return_H=True)
    if not spd and nc > 1 and draw(st.booleans()):
        # Two coincident contacts (duplicated rows of H).
        H[2:4] = H[0:2]
        W = H @ np.linalg.solve(np.diag(rng.uniform(0.2, 5.0, ndof)), H.T)
    q = random_q(rng, nc, modes) * q_scale
    return W * w_scale, q, mu, H


def check_coulomb(W, q, mu, p, rtol=1e-9):
    """Signorini + Coulomb invariants on (p, u), with tolerances scaled by the data."""
    u = W @ p + q
    pN, pT = p[0::2], p[1::2]
    uN, uT = u[0::2], u[1::2]
    ps = 1e-300 + np.abs(p).max() + np.abs(q).max() / max(np.abs(np.diag(W)).max(), 1e-300)
    us = 1.0e-300 + np.abs(q).max() + np.abs(W).max() * np.abs(p).max()
    assert pN.min() >= -rtol * ps
    assert uN.min() >= -rtol * us
    assert np.abs(pN * uN).max() <= rtol * ps * us
    assert np.all(np.abs(pT) <= mu * pN * (1 + 1e-9) + rtol * ps)
    assert np.all(pT * uT <= rtol * ps * us)  # friction dissipates
    # Sticking contacts (strictly inside the cone) do not slide.
    inside = np.abs(pT) < mu * pN * (1 - 1e-6) - rtol * ps
    assert np.all(np.abs(uT[inside]) <= 1e-7 * us)


# ----------------------------------------------------------------------------------------
# FC2D <-> LCP
# ----------------------------------------------------------------------------------------
def test_fc2d_to_lcp_matches_definition():
    rng = np.random.default_rng(1)
    nc = 3
    W = random_delassus(rng, nc, 4)
    q = rng.normal(size=2 * nc)
    mu = rng.uniform(0, 1, nc)
    M = np.empty((4 * nc, 4 * nc))
    ql = np.empty(4 * nc)
    fc2d_to_lcp(W, q, mu, M, ql)
    z = rng.uniform(0, 1, 4 * nc)
    p = np.empty(2 * nc)
    lcp_to_fc2d(z, p)
    assert np.allclose(p[0::2], z[0::4]) and np.allclose(p[1::2], z[1::4] - z[2::4])
    u = W @ p + q
    lam = z[3::4]
    w_ref = np.empty(4 * nc)
    w_ref[0::4] = u[0::2]
    w_ref[1::4] = lam + u[1::2]
    w_ref[2::4] = lam - u[1::2]
    w_ref[3::4] = mu * z[0::4] - z[1::4] - z[2::4]
    assert np.allclose(M @ z + ql, w_ref, rtol=1e-13, atol=1e-13)


# ----------------------------------------------------------------------------------------
# Lemke against brute force
# ----------------------------------------------------------------------------------------
@pytest.mark.parametrize("n", [1, 2, 3, 5, 8, 10])
def test_lemke_p_matrix_unique_solution(n):
    rng = np.random.default_rng(100 + n)
    for _ in range(8 if n < 10 else 3):
        A = rng.normal(size=(n, n))
        B = rng.normal(size=(n, n))
        M = A @ A.T + 0.1 * np.eye(n) + (B - B.T)  # positive definite symmetric part
        q = rng.normal(size=n)
        sols = brute_force_lcp(M, q)
        assert len(sols) == 1
        status, z, w, zb = run_lemke(M, q)
        assert status == 0
        assert np.allclose(z, sols[0], rtol=0, atol=1e-10 * (1 + np.abs(sols[0]).max()))
        assert lcp_residual(M, q, z) < 1e-13


@pytest.mark.parametrize("nc", [1, 2])
def test_lemke_fc2d_lcp_solution_exists(nc):
    rng = np.random.default_rng(7 + nc)
    for trial in range(20):
        W = random_delassus(rng, nc, 2 * nc + 1)
        q = random_q(rng, nc, rng.integers(0, 3, nc))
        mu = rng.uniform(0, 2, nc)
        status, p, M, ql, z, w, zb = solve_fc2d_lemke(W, q, mu)
        assert len(brute_force_lcp(M, ql)) >= 1
        assert status == 0
        assert z.min() >= 0 and w.min() >= -1e-12 * (1 + np.abs(ql).max())
        assert np.abs(z * w).max() <= 1e-12 * (1 + np.abs(z).max()) * (1 + np.abs(ql).max())
        assert lcp_residual(M, ql, z) < 1e-12


# ----------------------------------------------------------------------------------------
# Property tests on random FC2D problems
# ----------------------------------------------------------------------------------------
@HYP
@given(fc2d_problems(spd=True))
def test_lemke_fc2d_invariants_spd(prob):
    # W positive definite: q is in SOL(0, M)^*, so Lemke must find a solution.
    W, q, mu, H = prob
    status, p, M, ql, z, w, zb = solve_fc2d_lemke(W, q, mu)
    assert status == 0
    check_coulomb(W, q, mu, p)
    assert fc2d_residual(W, q, mu, p) < 1e-9
    assert lcp_residual(M, ql, z) < 1e-9


@HYP
@given(fc2d_problems())
def test_lemke_fc2d_invariants_rank_deficient(prob):
    # W only semi-definite (fewer degrees of freedom than contact directions): the problem
    # may have no solution (impulse-level Painleve jam). Lemke either solves it or ends on a
    # ray, and a ray is only allowed when an independent LP certifies q not in SOL(0, M)^*.
    W, q, mu, H = prob
    status, p, M, ql, z, w, zb = solve_fc2d_lemke(W, q, mu)
    assert status in (0, 1)
    if status == 0:
        check_coulomb(W, q, mu, p)
        assert fc2d_residual(W, q, mu, p) < 1e-9
        assert lcp_residual(M, ql, z) < 1e-9
    else:
        assert ray_certificate(H, q, mu) < -1e-9 * np.abs(q).max()


@HYP
@given(fc2d_problems())
def test_the_basis_inverse_reproduces_lemke_and_warm_starts_the_next_step(prob):
    W, q, mu, H = prob
    status, p, M, ql, z, w, zb = solve_fc2d_lemke(W, q, mu)
    if status != 0:
        return
    n = ql.shape[0]
    scale = 1e-8 * (1 + np.abs(z).max())
    Binv = np.empty((n, n))
    if not basis_inverse(M, zb, Binv):
        # Lemke may stop at a solution with an incomplete (singular) basis; then the warm
        # start must refuse it.
        B = np.where(zb == 1, -M, np.eye(n))
        assert np.linalg.cond(B) > 1e10
        return
    B = np.where(zb == 1, -M, np.eye(n))  # the basis matrix of w - M z = q
    assert np.abs(Binv @ B - np.eye(n)).max() <= 1e-8 * np.linalg.cond(B)
    z2, w2, _ = basic_solution(Binv, ql, zb)
    assert np.allclose(z2, z, rtol=0, atol=scale)
    assert np.allclose(w2, np.where(zb == 1, 0.0, w), rtol=0, atol=scale)
    # Next time step: a slightly different free velocity. Whenever the old basis is feasible
    # (its basic values >= 0 up to the kernel's 1e-12 relative test), it solves the new LCP.
    rng = np.random.default_rng(int(np.abs(q).sum() * 1e6) % 2**32)
    q2 = q + 1e-3 * np.abs(q).max() * rng.normal(size=q.size)
    ql2 = np.empty(n)
    fc2d_to_lcp(W, q2, mu, M, ql2)
    z2, w2, xB = basic_solution(Binv, ql2, zb)
    if xB.min() >= -1e-12 * np.abs(xB).max():
        z2 = np.maximum(z2, 0.0)
        assert lcp_residual(M, ql2, z2) < 1e-10


@HYP
@given(fc2d_problems(spd=True), st.floats(0.0, 0.9))
def test_pgs_agrees_with_lemke_unique_regime(prob, frac):
    W, q, mu, H = prob
    # Uniqueness: p -> W p + q + (mu |u_T|, 0) is strongly monotone if mu ||W|| < lambda_min.
    ev = np.linalg.eigvalsh(W)
    mu = np.full_like(mu, frac * ev[0] / ev[-1])
    status, p_ref, *_ = solve_fc2d_lemke(W, q, mu)
    assert status == 0
    p = np.zeros_like(q)
    it, err = pgs_fc2d(W, q, mu, p, 20000, 1e-12)
    assert err < 1e-12
    assert fc2d_residual(W, q, mu, p) == err
    check_coulomb(W, q, mu, p)
    pscale = np.abs(p_ref).max() + np.abs(q).max() / ev[-1]
    # Error bound from strong monotonicity: ||dp|| <~ ||W|| / (lambda_min (1 - frac)) * res.
    assert np.abs(p - p_ref).max() <= 1e-9 * pscale * ev[-1] / ev[0] / (1 - frac) + 1e-14
    # Warm start from the solution: no sweep needed.
    it2, err2 = pgs_fc2d(W, q, mu, p, 10, 1e-12)
    assert it2 == 0 and err2 == err


# ----------------------------------------------------------------------------------------
# Closed form: a single point mass on the plane, W = I / m
# ----------------------------------------------------------------------------------------
@settings(max_examples=200, deadline=None)
@given(
    st.floats(1e-3, 1e3),
    st.floats(-10.0, 10.0, allow_subnormal=False),
    st.floats(-10.0, 10.0, allow_subnormal=False),
    st.floats(0.0, 2.0),
)
def test_point_mass_closed_form(m, qN, qT, mu_):
    W = np.eye(2) / m
    q = np.array([qN, qT])
    mu = np.array([mu_])
    if qN >= 0.0:
        p_ref = np.zeros(2)  # separation
    else:
        pN = -m * qN
        if abs(qT) <= mu_ * abs(qN):
            p_ref = np.array([pN, -m * qT])  # stick
        else:
            p_ref = np.array([pN, -mu_ * pN * np.sign(qT)])  # slide
    status, p, *_ = solve_fc2d_lemke(W, q, mu)
    assert status == 0
    assert np.allclose(p, p_ref, rtol=1e-12, atol=1e-12 * m * (abs(qN) + abs(qT)))
    assert fc2d_residual(W, q, mu, p_ref) < 1e-14
    p2 = np.zeros(2)
    it, err = pgs_fc2d(W, q, mu, p2, 5, 1e-14)
    assert it <= 1 and err < 1e-14
    assert np.allclose(p2, p_ref, rtol=1e-12, atol=1e-12 * m * (abs(qN) + abs(qT)))


def test_fc2d_residual_flags_wrong_answers():
    m = 2.0
    W = np.eye(2) / m
    q = np.array([-1.0, 3.0])
    mu = np.array([0.5])
    p_ok = np.array([2.0, -1.0])  # slide: p_N = m |q_N|, p_T = -mu p_N
    assert fc2d_residual(W, q, mu, p_ok) < 1e-15
    for p_bad in ([0.0, 0.0], [2.0, 1.0], [2.0, -6.0], [4.0, -2.0], [1.0, -0.5]):
        assert fc2d_residual(W, q, mu, np.array(p_bad)) > 0.05


# ----------------------------------------------------------------------------------------
# Degenerate problems
# ----------------------------------------------------------------------------------------
def test_resting_contacts_zero_velocity():
    rng = np.random.default_rng(5)
    W = random_delassus(rng, 4, 3)
    q = np.zeros(8)
    mu = np.full(4, 0.7)
    status, p, *_ = solve_fc2d_lemke(W, q, mu)
    assert status == 0 and np.all(p == 0.0)
    p2 = np.zeros(8)
    it, err = pgs_fc2d(W, q, mu, p2, 10, 1e-12)
    assert np.all(p2 == 0.0)


def test_mixed_resting_and_impacting_contacts():
    # Closed contacts with zero free velocity next to an impacting one: zero rows in q.
    rng = np.random.default_rng(11)
    W = random_delassus(rng, 5, 12)
    q = np.zeros(10)
    q[4], q[5] = -1.0, 0.3
    mu = np.array([0.0, 0.3, 1.0, 2.0, 0.5])
    status, p, *_ = solve_fc2d_lemke(W, q, mu)
    assert status == 0
    check_coulomb(W, q, mu, p)
    assert fc2d_residual(W, q, mu, p) < 1e-10


@pytest.mark.parametrize("mu_", [0.0, 0.3, 2.0])
def test_identical_contacts_rank_deficient(mu_):
    # One point mass touching at 6 coincident points: rank(W) = 2, W is 12 x 12.
    nc, m = 6, 0.05
    H = np.tile(np.eye(2), (nc, 1))
    W = H @ H.T / m
    q = np.tile([-0.2, 0.1], nc)
    mu = np.full(nc, mu_)
    status, p, *_ = solve_fc2d_lemke(W, q, mu)
    assert status == 0
    check_coulomb(W, q, mu, p)
    assert fc2d_residual(W, q, mu, p) < 1e-10
    # The mass is stopped normally; tangentially it sticks iff 0.1 <= mu * 0.2.
    PN, PT = p[0::2].sum(), p[1::2].sum()
    assert PN == pytest.approx(0.2 * m, rel=1e-10)
    PT_ref = -0.1 * m if 0.1 <= mu_ * 0.2 else -mu_ * PN
    assert PT == pytest.approx(PT_ref, rel=1e-10, abs=1e-14)


def test_lemke_all_ties_rank_one():
    # q = -1 ties every row; M = ones is rank one: solutions are z >= 0 with sum(z) = 1.
    n = 7
    status, z, w, zb = run_lemke(np.ones((n, n)), -np.ones(n))
    assert status == 0
    assert z.min() >= 0 and z.sum() == pytest.approx(1.0, rel=1e-14)
    assert lcp_residual(np.ones((n, n)), -np.ones(n), z) < 1e-14


def test_lemke_trivial_q_nonnegative():
    M = np.array([[1.0, 2.0], [3.0, 4.0]])
    q = np.array([0.0, 1.0])
    status, z, w, zb = run_lemke(M, q)
    assert status == 0 and np.all(z == 0) and np.all(w == q) and np.all(zb == 0)


def test_painleve_jam_single_dof():
    # One degree of freedom moving the contact point along h = (1, -1): u_N = s - 1,
    # u_T = -s - 2 with s = p_N - p_T [m/s] (unit mass). The contact must slide with
    # u_T < 0, p_T = +mu p_N, so s = (1 - mu) p_N = 1: p = (2, 1) for mu = 0.5, no solution
    # for mu > 1 (friction pushes the point into the plane).
    h = np.array([[1.0], [-1.0]])
    W = h @ h.T
    q = np.array([-1.0, -2.0])
    status, p, M, ql, *_ = solve_fc2d_lemke(W, q, np.array([0.5]))
    assert status == 0
    assert np.allclose(p, [2.0, 1.0], rtol=1e-13)
    status, p, M, ql, *_ = solve_fc2d_lemke(W, q, np.array([1.5]))
    assert brute_force_lcp(M, ql) == []
    assert status == 1
    assert ray_certificate(h, q, np.array([1.5])) < 0


@pytest.mark.parametrize(
    "M, q",
    [
        (np.array([[-1.0]]), np.array([-1.0])),
        (-np.eye(2), np.array([-1.0, 0.5])),
        (np.array([[0.0, -1.0], [1.0, 0.0]]) - np.eye(2), np.array([-1.0, -1.0])),
    ],
)
def test_lemke_ray_on_infeasible(M, q):
    assert brute_force_lcp(M, q) == []
    status, *_ = run_lemke(M, q)
    assert status == 1


def test_lemke_pivot_limit():
    rng = np.random.default_rng(2)
    A = rng.normal(size=(8, 8))
    M = A @ A.T + np.eye(8)
    q = -np.abs(rng.normal(size=8)) - 1.0
    status, *_ = run_lemke(M, q, max_pivots=2)
    assert status == 2


def test_the_basis_inverse_detects_an_infeasible_basis_and_a_singular_one():
    # Basis of one problem, applied to a problem it does not solve.
    M = np.array([[2.0, 1.0], [1.0, 2.0]])
    q1 = np.array([-1.0, -1.0])
    status, z, w, zb = run_lemke(M, q1)
    assert status == 0 and np.all(zb == 1)
    Binv = np.empty((2, 2))
    assert basis_inverse(M, zb, Binv)
    z2, _, xB = basic_solution(Binv, np.array([-1.0, -0.8]), zb)
    assert xB.min() >= 0 and np.allclose(z2, [0.4, 0.2], rtol=1e-14)
    _, _, xB = basic_solution(Binv, np.array([-1.0, 1.0]), zb)
    assert xB.min() < 0  # z = (1, -1): this basis does not solve it
    # Singular basis is reported.
    assert not basis_inverse(np.zeros((2, 2)), np.array([1, 0], dtype=np.uint8), Binv)

"""Homogeneous plane-strain creep and recovery under the seed's load history.

The seed's history, as a nominal stress P11(t) on a homogeneous plane-strain block
(F = diag(l1, l2, 1), lateral stress S22 = 0): ramp 0 -> P over 0-1 s, hold to 6 s, ramp down
over 6-7 s, free recovery to 17 s.

* Kernel solution: the Prony kernel with Newton on (l1, l2) at every step (its own consistent
  tangent), the recursive update of the internal variables.
* Reference, written differently: the same constitutive model as rate equations,
  dQ_i/dt = (g_i S0iso(t) - Q_i)/tau_i and dR_i/dt = (k_i S0vol(t) - R_i)/tau_i, with the
  principal instantaneous stresses coded from scratch in scalar Python and (l1, l2) solved from
  the two algebraic equations inside the right-hand side; scipy's DOP853 at rtol 1e-10, restarted
  at the load kinks.

Asserted: relative strain error <= 1e-4 on a fine grid, observed time-convergence order 2 of
the recursive update, and the long-hold limit equal to the long-term elastic state.
"""
from __future__ import annotations


import numpy as np
import pytest
from numba import njit
from scipy.integrate import solve_ivp

from fingersim.materials import Ogden, Prony, load_material, prony_pk2_plane
from fingersim.materials.homogeneous import creep_history

MPa = 1e6
T_END = 17.0
KINKS = (0.0, 1.0, 6.0, 7.0, T_END)


@njit(cache=True)
def load(t, p0):
    if t <= 1.0:
        return p0 * t
    if t <= 6.0:
        return p0
    if t <= 7.0:
        return p0 * (7.0 - t)
    return 0.0


def creep_run(props, terms, p0, dt, n_steps, out_l1, out_l2):
    """The kernel solution: fingersim's homogeneous creep driver (Newton on (l1, l2) per step
    with the Prony kernel's consistent tangent) on the seed's history. Returns the largest Newton
    iteration count (-1 on failure)."""
    t = dt * np.arange(n_steps + 1)
    p11 = np.array([load(tk, p0) for tk in t])
    return creep_history(props, terms, t, p11, out_l1, out_l2)


def kernel_history(law: Prony, p0: float, dt: float):
    n = int(round(T_END / dt))
    assert abs(n * dt - T_END) < 1e-12 and all(abs(round(t / dt) * dt - t) < 1e-12 for t in KINKS)
    l1, l2 = np.empty(n + 1), np.empty(n + 1)
    worst = creep_run(law.props, law.terms, p0, dt, n, l1, l2)
    assert worst >= 0, "Newton did not converge"
    return np.linspace(0.0, T_END, n + 1), l1, l2


class Reference:
    """The rate-equation form of the model, independent of the kernels."""

    def __init__(self, law: Prony, p0: float):
        inst = law.instantaneous
        self.mu, self.alpha = list(inst.mu), list(inst.alpha)
        self.dinv = [1.0 / d if d > 0 else 0.0 for d in inst.D]
        self.g, self.k, self.tau = list(law.g), list(law.k), list(law.tau)
        self.p0 = p0
        self.n = len(self.g)
        self.guess = [1.0, 1.0]

    def s0(self, l1, l2, l3=1.0):
        """Principal instantaneous 2nd PK stresses: ([iso_1, iso_2, iso_3], [vol_1, vol_2, vol_3])."""
        J = l1 * l2 * l3
        lam = (l1, l2, l3)
        c = J ** (-1.0 / 3.0)
        tau = [0.0, 0.0, 0.0]
        for m, a in zip(self.mu, self.alpha):
            pw = [(c * x) ** a for x in lam]
            mean = sum(pw) / 3.0
            for i in range(3):
                tau[i] += 2.0 * m / a * (pw[i] - mean)
        p = sum(2 * (j + 1) * di * (J - 1.0) ** (2 * j + 1) for j, di in enumerate(self.dinv))
        return [tau[i] / lam[i] ** 2 for i in range(3)], [J * p / lam[i] ** 2 for i in range(3)]

    def solve_stretch(self, t, y):
        q = [sum(y[3 * i + a] for i in range(self.n)) for a in range(3)]
        r = [sum(y[3 * (self.n + i) + a] for i in range(self.n)) for a in range(3)]
        pt = float(load(t, self.p0))

        def res(l1, l2):
            si, sv = self.s0(l1, l2)
            return l1 * (si[0] + sv[0] - q[0] - r[0]) - pt, si[1] + sv[1] - q[1] - r[1]

        l1, l2 = self.guess
        for _ in range(50):   # Newton with a finite-difference Jacobian
            f1, f2 = res(l1, l2)
            if abs(f1) < 1e-11 * abs(self.p0) and abs(f2) < 1e-11 * abs(self.p0):
                break
            h = 1e-7
            a1, a2 = res(l1 + h, l2)
            b1, b2 = res(l1, l2 + h)
            j11, j21, j12, j22 = (a1 - f1) / h, (a2 - f2) / h, (b1 - f1) / h, (b2 - f2) / h
            det = j11 * j22 - j12 * j21
            l1 -= (j22 * f1 - j12 * f2) / det
            l2 -= (-j21 * f1 + j11 * f2) / det
        else:
            raise RuntimeError("reference stretch solve failed")
        self.guess = [l1, l2]
        return l1, l2

    def rhs(self, t, y):
        l1, l2 = self.solve_stretch(t, y)
        si, sv = self.s0(l1, l2)
        dy = np.empty_like(y)
        for i in range(self.n):
            for a in range(3):
                dy[3 * i + a] = (self.g[i] * si[a] - y[3 * i + a]) / self.tau[i]
                dy[3 * (self.n + i) + a] = (self.k[i] * sv[a] - y[3 * (self.n + i) + a]) / self.tau[i]
        return dy

    def history(self, t_eval):
        y = np.zeros(6 * self.n)
        out = np.empty((len(t_eval), 2))
        for t0, t1 in zip(KINKS[:-1], KINKS[1:]):
            sol = solve_ivp(self.rhs, (t0, t1), y, method="DOP853", rtol=1e-10,
                            atol=1e-9 * abs(self.p0), dense_output=True)
            assert sol.success
            sel = (t_eval >= t0) & (t_eval <= t1)
            for j in np.flatnonzero(sel):
                yy = sol.sol(t_eval[j])
                self.guess = list(out[j - 1]) if j > 0 else [1.0, 1.0]
                out[j] = self.solve_stretch(t_eval[j], yy)
            y = sol.y[:, -1]
        return out


def compressible_with_bulk_relaxation() -> Prony:
    base = Ogden.from_poisson((0.40 * MPa, 0.05 * MPa), (2.2, 6.0), 0.40)
    return Prony(base=base, g=(0.15, 0.1), k=(0.2, 0.1), tau=(0.2, 2.0), moduli="long_term")


LAWS = {
    "gls40_silicone": lambda: load_material("gls40_silicone"),
    "poly74_45_polyurethane": lambda: load_material("poly74_45_polyurethane"),
    "bulk_relaxation": compressible_with_bulk_relaxation,
}
P0 = -0.4 * MPa   # compression: l1 ~ 0.8 at the end of the hold


@pytest.mark.parametrize("name", LAWS)
def test_creep_recovery_matches_rate_equations(name):
    law = LAWS[name]()
    t, l1, l2 = kernel_history(law, P0, 1e-3)
    t_eval = t[::10]
    ref = Reference(law, P0).history(t_eval)
    strain = l1[::10] - 1.0
    err = np.abs(strain - (ref[:, 0] - 1.0)).max() / np.abs(ref[:, 0] - 1.0).max()
    err2 = np.abs(l2[::10] - ref[:, 1]).max() / np.abs(ref[:, 1] - 1.0).max()
    assert err <= 1e-4 and err2 <= 1e-4, (err, err2)
    # the history has creep during the hold and recovery after release
    i1, i6, i7, i17 = (np.searchsorted(t, x) for x in (1.0, 6.0, 7.0, 17.0))
    assert l1[i6] < l1[i1] < 1.0 and l1[i7] < 1.0
    assert abs(l1[i17] - 1.0) < abs(l1[i7] - 1.0)


@pytest.mark.parametrize("name, dts", [
    ("poly74_45_polyurethane", (0.05, 0.025, 0.0125)),
    ("gls40_silicone", (0.01, 0.005, 0.0025)),
    ("bulk_relaxation", (0.02, 0.01, 0.005)),
])
def test_time_convergence_order_two(name, dts):
    law = LAWS[name]()
    t_check = np.array([0.5, 1.0, 2.0, 4.0, 6.0, 6.5, 7.0, 7.5, 9.0, 12.0, 17.0])
    ref = Reference(law, P0).history(t_check)[:, 0]
    errs = []
    for dt in dts:
        t, l1, _ = kernel_history(law, P0, dt)
        idx = np.rint(t_check / dt).astype(int)
        errs.append(np.abs(l1[idx] - ref).max())
    orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert np.all(np.abs(orders - 2.0) < 0.15), (errs, orders)


@pytest.mark.parametrize("moduli", ["long_term", "instantaneous"])
def test_long_hold_reaches_the_long_term_elastic_state(moduli):
    """Under a constant load for many relaxation times the stretch is the elastic one of
    ``law.long_term``: with moduli="long_term" that is the base Ogden as given."""
    base = Ogden.from_poisson((0.60 * MPa, 0.08 * MPa), (1.6, 4.5), 0.475)
    law = Prony(base=base, g=(0.2, 0.12, 0.05), tau=(0.5, 5.0, 50.0), moduli=moduli)
    target = law.long_term
    # kernel: ramp over 1 s then hold 1000 s (20 tau_max), coarse steps are exact at the end
    n = law.n_terms
    old, new = law.new_state(), law.new_state()
    s, d, F = np.empty(4), np.empty((4, 4)), np.eye(3)
    l1 = l2 = 1.0
    times = np.concatenate([np.linspace(0.0, 1.0, 11), np.linspace(1.0, 1000.0, 400)[1:]])
    for t0, t1 in zip(times[:-1], times[1:]):
        pk = P0 * min(t1, 1.0)
        for _ in range(30):
            F[0, 0], F[1, 1] = l1, l2
            prony_pk2_plane(F, t1 - t0, law.props, law.terms, old, s, d, new)
            r = np.array([l1 * s[0] - pk, s[1]])
            if np.abs(r).max() < 1e-9 * abs(P0):
                break
            J = np.array([[s[0] + l1 * l1 * d[0, 0], l1 * l2 * d[0, 1]], [l1 * d[1, 0], l2 * d[1, 1]]])
            dl = np.linalg.solve(J, r)
            l1, l2 = l1 - dl[0], l2 - dl[1]
        old, new = new, old
    assert old[2 * n:].any()
    # elastic long-term state with the Ogden kernel
    e1 = e2 = 1.0
    for _ in range(50):
        F[0, 0], F[1, 1] = e1, e2
        si, sv, di, dv = target.pk2(F)
        S, D = si + sv, di + dv
        r = np.array([e1 * S[0] - P0, S[1]])
        if np.abs(r).max() < 1e-10 * abs(P0):
            break
        J = np.array([[S[0] + e1 * e1 * D[0, 0], e1 * e2 * D[0, 1]], [e1 * D[1, 0], e2 * D[1, 1]]])
        dl = np.linalg.solve(J, r)
        e1, e2 = e1 - dl[0], e2 - dl[1]
    # residual relaxation after 20 tau_max: exp(-20) of the slowest term, ~1e-10
    assert l1 == pytest.approx(e1, abs=1e-7) and l2 == pytest.approx(e2, abs=1e-7)
    if moduli == "long_term":
        assert target is base

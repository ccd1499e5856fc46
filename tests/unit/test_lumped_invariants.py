r"""Non-smooth invariants of the lumped engine, as property tests (JAX-MD ``simulate_test.py`` style).

Every example is a short run (0.05-0.2 s simulated) of a random lattice (2-4 rows x 2-6 columns)
on a plane inclined by -10..10 deg, with random loads on the bone, friction, restitution, step,
scheme (``theta_moreau_jean`` / ``moreau_rk4``) and LCP solver (``lemke`` / ``pgs``). The lattice
starts lifted, tilted (its zero-energy linearised rotation) and moving towards the plane, so that
runs contain landings, rocking, stick, slip and lift-off. Everything is checked on the recorded
trajectory (``every = 1``); step k is the map from record k to record k + 1, and ``p[k + 1]`` is
its impulse. Notation per contact: g gap [m], u_N, u_T local velocities [m/s], "-" = start of
the step (record k), "+" = end (record k + 1), h the step [s], tol the activation tolerance [m].

Derived identities and bounds
-----------------------------
**Kinematics of the contact nodes.** Both schemes advance a contact node with the midpoint
rule, q+ = q + (h/2)(v + v+) (theta = 1/2 in theta-Moreau-Jean; Moreau's midpoint in the split),
hence, the plane being fixed, g+ = g + (h/2)(u_N- + u_N+).

**Penetration bound (velocity-level Moreau-Jean, Newton restitution e).** A contact is in the
step's LCP iff phi = g + (h/2) u_N- <= tol; then u_N+ >= -e u_N-. Along a run of consecutive
active steps (a chain) the quantity psi = g - (h/2)(1 - e) max(0, -u_N) never decreases:

* u_N- < 0: u_N+ >= e|u_N-| >= 0, so psi+ = g+ >= g - (h/2)(1-e)|u_N-| = psi;
* u_N- >= 0, u_N+ >= 0: g+ >= g + (h/2)(1-e) u_N- >= g = psi;
* u_N- >= 0 > u_N+ >= -e u_N-: psi+ = g + (h/2)(u_N- - (2-e)|u_N+|) >= g + (h/2)(1-e)^2 u_N- >= psi.

After an inactive step, g+ = phi + (h/2) u_N+ > tol + (h/2) u_N+. So at the first step j of a
chain (the landing) psi_j > tol - h (1 - e/2) |u_N,j^-|, and at every recorded step::

    -g  <=  h (1 - e/2) V - tol  <=  h V + tol,      V = max landing speed |u_N-| (chain starts)

(the start of the run counts as a landing; it starts with g >= 0). The scheme never corrects
this penetration (the brief's pitfall): a velocity-level law only stops the approach.

**Impulses** (``fingersim.engine.lcp``): p_N >= 0, p = 0 for contacts outside the LCP,
0 <= u_N+ + e u_N-  _|_  p_N >= 0, |p_T| <= mu p_N, and maximal dissipation p_T u_T+ <= 0 with
p_T = -mu p_N sign(u_T+) when sliding. Solved to the kernel's residual 1e-9 (PGS) or exactly
(Lemke); checked here independently of the solver, scaled by an impulse P and a velocity U of
the run (see :func:`scales`).

**Discrete energy identity (theta-Moreau-Jean, theta = 1/2).** With v_m = (v + v+)/2,
q_m = (q + q+)/2 = q + (h/2) v_m and F_th = (F(t) + F(t + h))/2, the step equation
(M + h C/2 + h^2 K/4) v+ = (M - h C/2 - h^2 K/4) v - h K q + h F_th + H^T p rearranges to
M (v+ - v) = -h C v_m - h K q_m + h F_th + H^T p. Dotting with v_m and using h v_m = q+ - q::

    E+ - E = W_ext - D + W_c,   E = 1/2 v^T M v + 1/2 q^T K q,   W_ext = h F_th . v_m,
                                D = h v_m^T C v_m >= 0,          W_c = p . H v_m

exactly (to round-off) for any state, loads and impulses. With Signorini-Newton and maximal
dissipation (p_N u_N+ = -e p_N u_N-, p_T u_T+ <= 0)::

    W_c = 1/2 p . (H v+ + H v)  <=  1/2 [(1 - e) p_N u_N- + p_T u_T-]      (summed over contacts)

so W_c <= 0 whenever every loaded contact approaches or rests (p_N > 0 => u_N- <= 0) and friction
does not act along the pre-step slip (p_T u_T- <= 0). **W_c <= 0 for e = 0 is not true for every
step**: a penetrated contact that is separating but still inside the activation band and gets
pushed back (p_N > 0, u_N- > 0), or a slip reversal inside one step (p_T u_T- > 0), gives
W_c > 0; see test_zero_restitution_does_not_make_every_step_dissipative for two reproducers.

**Momentum balance (theta-Moreau-Jean, any theta).** For translation-invariant springs
1_d^T K = 0 (d = x, y; K symmetric, K 1_d = 0), and C = alpha M + beta K gives 1_d^T C = alpha 1_d^T M.
Summing M (v+ - v) = -h C v_th - h K (q + h theta v_th) + h F_th + H^T p over each direction,
v_th = theta v+ + (1 - theta) v, F_th = theta F(t+h) + (1 - theta) F(t)::

    sum_i m_i (v+_i - v_i)_d = h sum_i F_th,i,d - h alpha sum_i m_i v_th,i,d + (H^T p)_d summed

exactly. The split scheme breaks action = reaction between the contact nodes (spring forces from
the midpoint predictor) and the RK4 nodes (interpolated contact states): its cumulative defect
over a fixed time is O(h), checked in test_split_momentum_defect_is_first_order.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from fingersim.case import parse_case
from fingersim.case.lumped import Guards, Integrator, Output, Solver
from fingersim.engine.lumped.integrators import step_operators
from fingersim.engine.lumped.simulate import LumpedState, simulate
from fingersim.errors import SimulationError
from fingersim.model.lumped import LumpedModel, build_lumped_model

HYP = settings(max_examples=30, deadline=None,
               suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
G0 = 9.80665  # [m/s^2]
ACT_MARGIN = 1e-14  # [m] round-off band around the activation threshold (gaps are ~1e-2 m sums)
LCP_RTOL = 1e-8  # scaled complementarity / dissipation tolerance: 10x the kernel's 1e-9 residual
CONE_RTOL = 1e-9  # the brief's |p_T| <= mu p_N (1 + 1e-9)
CONE_ATOL = 1e-12  # x P: Lemke's z_T+ - z_T- is ~1e-14 P, not 0, when mu = 0
IDENTITY_RTOL = 1e-10  # discrete identities, relative to the sum of |terms| (measured <= 1e-11)


# ---------------------------------------------------------------------------------------------
# scenarios
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Scenario:
    """One drawn run; the defaults are the seed's 4.6 N / 340 gf reading."""

    rows: int = 3
    columns: int = 5
    F_T: float = 4.6  # [N] on the bone, along the plane
    F_N: float = 340 * G0 * 1e-3  # [N] on the bone, into the plane
    mu: float = 1.5
    e: float = 0.0
    inclination: float = 0.0  # [deg]
    gravity: float = 0.0  # [m/s^2]
    lift: float = 0.0  # [m] initial gap of the lowest contact node
    tilt: float = 0.0  # [rad] initial linearised rigid rotation
    v_n: float = 0.0  # [m/s] initial rigid velocity along the plane normal
    scheme: str = "theta_moreau_jean"
    lcp: str = "lemke"
    theta: float = 0.5
    dt: float = 1e-4  # [s]
    duration: float = 0.1  # [s]


SEED_4P6N = Scenario()
SEED_DROP = Scenario(F_T=0.0, F_N=0.0, gravity=G0, lift=3e-4, tilt=0.03, scheme="moreau_rk4", lcp="pgs")


@st.composite
def scenarios(draw, schemes=("theta_moreau_jean", "moreau_rk4"), thetas=(0.5,)):
    # loads are 0 or at least 1 mN: a load of 1e-308 N scales the whole state into subnormal
    # numbers, where relative round-off is no longer 1e-16 (hypothesis found F_T = 2.2e-308 N)
    F_N = draw(st.one_of(st.just(0.0), st.floats(1e-3, 5.0)))
    return Scenario(
        rows=draw(st.integers(2, 4)),
        columns=draw(st.integers(2, 6)),
        F_N=F_N,
        # beyond ~2 F_N the lattice overturns at once (its free linearised rotation)
        F_T=draw(st.one_of(st.just(0.0), st.floats(1e-3, 2.0 * F_N + 0.5))),
        mu=draw(st.floats(0.0, 1.9)),
        e=draw(st.one_of(st.just(0.0), st.floats(0.0, 1.0))),
        inclination=draw(st.floats(-10.0, 10.0)),
        gravity=draw(st.sampled_from([0.0, G0])),
        lift=draw(st.floats(0.0, 3e-4)),
        tilt=draw(st.floats(-0.05, 0.05)),
        v_n=draw(st.one_of(st.just(0.0), st.floats(-0.2, 0.0))),
        scheme=draw(st.sampled_from(schemes)),
        lcp=draw(st.sampled_from(["lemke", "pgs"])),
        theta=draw(st.sampled_from(thetas)),
        dt=draw(st.floats(2e-5, 1e-4)),
        duration=draw(st.floats(0.05, 0.2)),
    )


def build(sc: Scenario, damping: tuple[float, float] | None = None) -> LumpedModel:
    """The lattice standing on the inclined plane, the loads given in the plane's frame."""
    phi = math.radians(sc.inclination)
    t = np.array([math.cos(phi), math.sin(phi)])
    n = np.array([-math.sin(phi), math.cos(phi)])
    f = sc.F_T * t - sc.F_N * n
    model = {"lattice": {"rows": sc.rows, "columns": sc.columns}, "gravity": f"{float(sc.gravity)!r} m/s^2"}
    if damping is not None:
        model["damping"] = {"alpha": f"{damping[0]!r} 1/s", "beta": f"{damping[1]!r} s"}
    case = {
        "model": model,
        "contact": {"mu": float(sc.mu), "restitution": float(sc.e),
                    "plane_inclination": f"{float(sc.inclination)!r} deg"},
        "loads": [{"node": sc.columns + sc.columns // 2, "fx": f"{float(f[0])!r} N",
                   "fy": f"{float(f[1])!r} N"}],
    }
    return build_lumped_model(parse_case(case))


def initial_state(model: LumpedModel, lift: float, tilt: float, v_n: float) -> LumpedState:
    """Rigid initial state: the linearised rotation `tilt` about the centroid (zero spring
    energy), translated along n so that the lowest contact node is `lift` above the plane."""
    st_ = LumpedState.at_rest(model)
    R = model.X0 - model.X0.mean(0)
    u = tilt * np.stack([-R[:, 1], R[:, 0]], axis=1)
    u += (lift - model.gaps(u.ravel()).min()) * model.plane_normal
    st_.q[:] = u.ravel()
    st_.v[:] = np.tile(v_n * model.plane_normal, model.n_node)
    return st_


def run(model: LumpedModel, sc: Scenario, state: LumpedState | None = None):
    """The trajectory, recorded every step. A run stopped by the overturn guard (the lattice's
    free linearised rotation, a model limit) is checked up to where it stopped; any other
    failure (LCP, non-finite) propagates: it would be an engine bug."""
    integrator = Integrator(scheme=sc.scheme, theta=sc.theta, dt=f"{float(sc.dt)!r} s",
                            duration=f"{float(sc.duration)!r} s")
    try:
        return simulate(model, integrator, Solver(lcp=sc.lcp), Output(every=1), Guards(), state=state)
    except SimulationError as err:
        if "overturned" not in str(err):
            raise
        return err.partial


def simulate_scenario(sc: Scenario):
    model = build(sc)
    traj = run(model, sc, initial_state(model, sc.lift, sc.tilt, sc.v_n))
    return model, traj


@dataclass
class Local:
    """Contact-frame history, each (n_rec, nc)."""

    g: np.ndarray  # [m]
    uN: np.ndarray  # [m/s]
    uT: np.ndarray  # [m/s]
    pN: np.ndarray  # [N s] impulse of the step ending at that record
    pT: np.ndarray  # [N s]


def local(model: LumpedModel, traj) -> Local:
    n_rec = len(traj.t)
    c = model.contact_nodes
    x = model.X0[c][None] + traj.q.reshape(n_rec, -1, 2)[:, c]
    u = traj.v @ model.H().T
    return Local(g=(x - model.plane_point) @ model.plane_normal, uN=u[:, 0::2], uT=u[:, 1::2],
                 pN=traj.p[:, 0::2], pT=traj.p[:, 1::2])


def scales(model: LumpedModel, traj, sc: Scenario) -> tuple[float, float]:
    """Impulse and velocity scales of the run, P [N s] and U [m/s], for the scaled tests:
    P = max|p| + max|v| / max W_ii, U = max|v| + max|p| max W_ii (W the Delassus operator:
    W_ii P is the velocity an impulse P makes, max|v| / W_ii the impulse that stops max|v|)."""
    w = float(np.diag(step_operators(model, sc.scheme, sc.dt, sc.theta).W).max())
    p_max, v_max = float(np.abs(traj.p).max()), float(np.abs(traj.v).max())
    return max(p_max + v_max / w, 1e-300), max(v_max + p_max * w, 1e-300)


def predicted_gap(L: Local, h: float) -> np.ndarray:
    """phi = g + (h/2) u_N at the start of every step, (n_rec - 1, nc) [m]."""
    return L.g[:-1] + 0.5 * h * L.uN[:-1]


# ---------------------------------------------------------------------------------------------
# gap >= 0 up to the landing bound
# ---------------------------------------------------------------------------------------------
@HYP
@given(scenarios())
@example(SEED_4P6N)
@example(SEED_DROP)
def test_penetration_never_exceeds_the_landing_bound(sc):
    model, traj = simulate_scenario(sc)
    L = local(model, traj)
    h, tol = sc.dt, model.activation_tolerance
    # activity at every record, the last one too (the step it would start is not run, but a
    # contact that arrives there inactive-then-active is a landing all the same)
    active = L.g + 0.5 * h * L.uN <= tol
    start = active.copy()
    start[1:] &= ~active[:-1]  # the first step of each chain of active steps: a landing
    V = float(np.max(np.where(start, np.maximum(-L.uN, 0.0), 0.0), initial=0.0))
    pen = float(np.max(-L.g))
    assert pen <= h * (1.0 - 0.5 * sc.e) * V + tol, (pen, h * V, sc)
    # the kernel's own record of it is the same number
    assert traj.max_penetration == pytest.approx(max(float(np.max(-L.g[1:], initial=0.0)), 0.0), abs=1e-15)


# ---------------------------------------------------------------------------------------------
# impulses: sign, support, Signorini-Newton complementarity
# ---------------------------------------------------------------------------------------------
@HYP
@given(scenarios())
@example(SEED_4P6N)
def test_normal_impulses_are_signorini_newton(sc):
    model, traj = simulate_scenario(sc)
    L = local(model, traj)
    P, U = scales(model, traj, sc)
    phi = predicted_gap(L, sc.dt)
    tol = model.activation_tolerance
    pN, pT = L.pN[1:], L.pT[1:]
    assert np.all(pN >= 0.0)
    off = phi > tol + ACT_MARGIN
    assert np.all(pN[off] == 0.0) and np.all(pT[off] == 0.0), "impulse on a contact outside the LCP"
    w = L.uN[1:] + sc.e * L.uN[:-1]  # the Newton-Signorini velocity
    on = phi <= tol - ACT_MARGIN
    assert np.all(w[on] >= -LCP_RTOL * U), (float(w[on].min()) / U, sc)
    assert np.all(np.abs(pN * w) <= LCP_RTOL * P * U), (float(np.abs(pN * w).max()) / (P * U), sc)


# ---------------------------------------------------------------------------------------------
# Coulomb cone and maximal dissipation
# ---------------------------------------------------------------------------------------------
@HYP
@given(scenarios())
@example(SEED_4P6N)
def test_tangential_impulses_stay_in_the_coulomb_cone(sc):
    model, traj = simulate_scenario(sc)
    L = local(model, traj)
    P, _ = scales(model, traj, sc)
    excess = np.abs(L.pT) - sc.mu * L.pN * (1.0 + CONE_RTOL)
    assert np.all(excess <= CONE_ATOL * P), (float(excess.max()) / P, sc)


@HYP
@given(scenarios())
@example(SEED_4P6N)
def test_friction_never_does_positive_work(sc):
    model, traj = simulate_scenario(sc)
    L = local(model, traj)
    P, U = scales(model, traj, sc)
    pT, uT, pN = L.pT[1:], L.uT[1:], L.pN[1:]
    # maximal dissipation at the end-of-step slip velocity, every step
    assert np.all(pT * uT <= LCP_RTOL * P * U), (float((pT * uT).max()) / (P * U), sc)
    # and a sliding contact is braked at full strength, against its slip
    sliding = (np.abs(uT) > 1e-6 * U) & (pN > 0.0)
    assert np.all(sc.mu * pN[sliding] - np.abs(pT[sliding]) <= 1e-6 * P), sc
    assert np.all(pT[sliding] * np.sign(uT[sliding]) <= CONE_ATOL * P), sc


# ---------------------------------------------------------------------------------------------
# discrete energy identity (theta = 1/2) and the sign of the contact work
# ---------------------------------------------------------------------------------------------
def energy_terms(model: LumpedModel, traj, h: float) -> dict:
    """Per-step terms of E+ - E = W_ext - D + W_c (theta-Moreau-Jean, theta = 1/2) [J], with the
    sum of the terms' magnitudes (the round-off scale), each (n_rec - 1,)."""
    M, K, C, H = model.M, model.K, model.C, model.H()
    q, v, p, t = traj.q, traj.v, traj.p, traj.t
    E = 0.5 * np.einsum("ki,ij,kj->k", v, M, v) + 0.5 * np.einsum("ki,ij,kj->k", q, K, q)
    E_abs = (0.5 * np.einsum("ki,ij,kj->k", v, M, v)
             + 0.5 * np.einsum("ki,ij,kj->k", np.abs(q), np.abs(K), np.abs(q)))
    vm = 0.5 * (v[:-1] + v[1:])
    F = np.array([0.5 * (model.force(a) + model.force(b)) for a, b in zip(t[:-1], t[1:])])
    W_ext = h * np.einsum("ki,ki->k", F, vm)
    D = h * np.einsum("ki,ij,kj->k", vm, C, vm)
    Wc_each = p[1:] * (vm @ H.T)  # (n_rec - 1, 2 nc): per contact and direction
    W_c = Wc_each.sum(1)
    residual = np.diff(E) - (W_ext - D + W_c)
    scale = E_abs[:-1] + E_abs[1:] + np.abs(W_ext) + np.abs(D) + np.abs(Wc_each).sum(1)
    return dict(E=E, W_ext=W_ext, D=D, W_c=W_c, residual=residual, scale=scale)


def contact_work_bound(model: LumpedModel, traj, e: float) -> np.ndarray:
    """1/2 sum_c [(1 - e) p_N u_N- + p_T u_T-] per step [J]: the most W_c can be."""
    L = local(model, traj)
    return 0.5 * ((1.0 - e) * L.pN[1:] * L.uN[:-1] + L.pT[1:] * L.uT[:-1]).sum(1)


@HYP
@given(scenarios(schemes=("theta_moreau_jean",)))
@example(SEED_4P6N)
@example(Scenario(F_T=0.0, F_N=0.0, gravity=G0, lift=3e-4, tilt=0.03, v_n=-0.1, e=0.0))
def test_trapezoidal_energy_identity_and_contact_work_bound(sc):
    model, traj = simulate_scenario(sc)
    T = energy_terms(model, traj, sc.dt)
    assert np.all(np.abs(T["residual"]) <= IDENTITY_RTOL * T["scale"]), \
        (float(np.max(np.abs(T["residual"]) / T["scale"])), sc)
    assert np.all(T["D"] >= -IDENTITY_RTOL * T["scale"])
    P, U = scales(model, traj, sc)
    nc = model.n_contact
    bound = contact_work_bound(model, traj, sc.e)
    assert np.all(T["W_c"] <= bound + 2 * nc * LCP_RTOL * P * U), sc
    # hence: zero (or any) restitution dissipates on every step whose bound is <= 0
    calm = bound <= 0.0
    assert np.all(T["W_c"][calm] <= 2 * nc * LCP_RTOL * P * U), sc


# ---------------------------------------------------------------------------------------------
# the blow-up guard's energy balance holds with room to spare on sound runs
# ---------------------------------------------------------------------------------------------
@HYP
@given(scenarios())
@example(SEED_4P6N)
@example(SEED_DROP)
def test_kinetic_energy_stays_within_what_the_state_had_and_the_loads_put_in(sc):
    """T_k <= E(0) + W_k, W the loads' work, is the work-energy theorem with the dissipation
    dropped; the kernel stops a run at T > 4 (E(0) + W). A sound run stays within half of that
    trip level (measured: T / (E(0) + W) <= 1 for theta-Moreau-Jean, <= 1.002 for the split)."""
    model, traj = simulate_scenario(sc)
    T = energy_terms(model, traj, sc.dt)
    ke = 0.5 * np.einsum("ki,ij,kj->k", traj.v, model.M, traj.v)
    e_in = T["E"][0] + np.concatenate([[0.0], np.cumsum(T["W_ext"])])
    roundoff = IDENTITY_RTOL * T["scale"].max()  # E(0) of a tilted lattice is 0 up to round-off
    assert np.all(ke <= 2.0 * e_in + roundoff), (float(np.max(ke / np.maximum(e_in, 1e-300))), sc)


# ---------------------------------------------------------------------------------------------
# free fall and landing with e = 0: energy never grows
# ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize("lcp", ["lemke", "pgs"])
@pytest.mark.parametrize("mu", [0.0, 1.5])
@pytest.mark.parametrize("tilt, inclination", [(0.0, 0.0), (0.03, 0.0), (-0.05, 7.0)],
                         ids=["flat", "corner-first", "inclined"])
def test_free_fall_and_land_with_zero_restitution_never_gains_energy(tilt, inclination, mu, lcp):
    """The seed lattice (seed damping), gravity only, dropped from 0.3 mm onto the plane.
    Total energy E_tot = E - F_g . q (F_g constant, so W_ext = -(F_g . q) increment exactly)."""
    sc = Scenario(F_T=0.0, F_N=0.0, mu=mu, e=0.0, inclination=inclination, gravity=G0, lift=3e-4,
                  tilt=tilt, lcp=lcp, duration=0.1)
    model, traj = simulate_scenario(sc)
    T = energy_terms(model, traj, sc.dt)
    Fg = model.force(0.0)
    assert np.all(np.abs(T["W_ext"] - np.diff(traj.q @ Fg)) <= 1e-12 * np.abs(traj.q @ Fg).max())
    E_tot = T["E"] - traj.q @ Fg
    dE = np.diff(E_tot)
    assert np.all(np.abs(dE - (-T["D"] + T["W_c"])) <= IDENTITY_RTOL * T["scale"])
    L = local(model, traj)
    assert float(np.min(L.uN)) < -0.07  # it did fall (free fall from 0.3 mm: 0.077 m/s)
    # energy never grows, step by step (seed damping; without it see the test below)
    assert np.all(dE <= 1e-12 * np.abs(E_tot).max()), float(dE.max())
    assert E_tot[-1] < E_tot[0] - 0.1 * abs(E_tot[0])  # the landing dissipated
    P, U = scales(model, traj, sc)
    bound = contact_work_bound(model, traj, 0.0)
    assert np.all(T["W_c"] <= bound + 2 * model.n_contact * LCP_RTOL * P * U)
    if tilt == 0.0 and inclination == 0.0:
        # a flat drop: every contact lands and stays; the brief's W_c <= 0 holds on every step
        assert np.all(T["W_c"] <= 2 * model.n_contact * LCP_RTOL * P * U), float(T["W_c"].max())


def test_zero_restitution_does_not_make_every_step_dissipative():
    """The discrete contact work W_c = p . H v_m of theta-Moreau-Jean can be positive with e = 0
    (and no external work), by at most the bound 1/2 [p_N u_N- + p_T u_T-]:

    (a) slip reversal within a step: two 4 g masses on the plane joined by a spring, thrown apart
        at 0.1 m/s, no damping, gravity only (motion along the plane: no gravity work). When the
        spring turns a contact's slip around within one step, the friction impulse (against the
        end-of-step slip) points along the start-of-step slip: p_T u_T- > 0;
    (b) a penetrated contact that is separating inside the activation band is pushed back:
        the undamped seed lattice dropped flat from 0.3 mm rebounds elastically (p_N u_N- > 0).

    In both, E + gravity potential grows on such steps. With the seed's beta*K damping the growth
    is outweighed (test above), but it is a property of the scheme, not of the damping.
    """
    case = {"model": {"kind": "custom",
                      "nodes": [{"name": "a", "mass": "4 g", "x": "0 m", "y": "0 m"},
                                {"name": "b", "mass": "4 g", "x": "2.5 mm", "y": "0 m"}],
                      "springs": [{"nodes": ["a", "b"], "stiffness": "31900 N/m"}],
                      "damping": {"alpha": "0 1/s", "beta": "0 s"}, "gravity": "9.80665 m/s^2"},
            "contact": {"nodes": ["a", "b"], "mu": 0.5}}
    pair = build_lumped_model(parse_case(case))
    st_ = LumpedState.at_rest(pair)
    st_.v[:] = [-0.1, 0.0, 0.1, 0.0]
    integrator = Integrator(dt="0.1 ms", duration="0.02 s")
    traj_a = simulate(pair, integrator, Solver(), Output(), Guards(), state=st_)

    sc = Scenario(F_T=0.0, F_N=0.0, gravity=G0, lift=3e-4, duration=0.1)
    lattice = build(sc, damping=(0.0, 0.0))
    traj_b = run(lattice, sc, initial_state(lattice, sc.lift, 0.0, 0.0))

    for model, traj, which in ((pair, traj_a, "tangential"), (lattice, traj_b, "normal")):
        T = energy_terms(model, traj, 1e-4)
        E_tot = T["E"] - traj.q @ model.force(0.0)
        assert np.all(np.abs(T["residual"]) <= IDENTITY_RTOL * T["scale"])
        assert np.all(np.abs(T["D"]) <= 1e-30)  # undamped
        k = int(np.argmax(T["W_c"]))
        swing = float(E_tot.max() - E_tot.min())
        assert T["W_c"][k] > 1e-6 * swing, which  # well above round-off (~1e-15 swing)
        # the energy grows on that step, by exactly W_c (no damping, no external work)
        assert np.diff(E_tot)[k] > 0.0
        assert np.diff(E_tot)[k] == pytest.approx(T["W_c"][k], abs=IDENTITY_RTOL * T["scale"][k])
        L = local(model, traj)
        parts = {"normal": L.pN[k + 1] * L.uN[k], "tangential": L.pT[k + 1] * L.uT[k]}
        assert parts[which].max() > 0.0  # the mechanism named above
        assert T["W_c"][k] <= contact_work_bound(model, traj, 0.0)[k] * (1 + 1e-9) + 1e-20


# ---------------------------------------------------------------------------------------------
# the LCP never stops a run: regression for a warm-start bug these property tests found
# ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize("rows, columns, mu, load, dt", [
    (2, 2, 1.0, {"node": "s2", "fy": "-1 N"}, 2e-5),  # z_T- of the cached basis crosses 0 at 1e-12
    (4, 6, 1.5, {"node": "s4", "fx": "3 mN", "fy": "-10 mN"}, 1e-4),  # 1 gf loads, |q_LCP| ~ 1e-3 m/s
    (2, 2, 0.0, {"node": "s2", "fy": "-1 uN"}, 1e-4),  # micronewtons, |q_LCP| ~ 1e-8 m/s
], ids=["2x2-stick-slip", "4x6-1gf", "2x2-1uN"])
def test_lemke_warm_start_never_stops_a_run(rows, columns, mu, load, dt):
    """The cached-basis fast path once accepted a basis whose basic values were
    >= -1e-12 (1 + max|q|) and clipped them to 0: an absolute tolerance, so for small free
    velocities (small loads, or a basic variable just crossing zero) it returned impulses with
    an fc2d residual of 1e-9 .. 0.3 and the kernel stopped the run with "the contact LCP
    failed", although a cold Lemke solves the same step to 1e-17. Since 957c0c2 the kernel's
    fast path (``kernel._cached_basis``) checks the residual and re-pivots when it fails;
    these three cases stopped before it."""
    case = parse_case({"model": {"lattice": {"rows": rows, "columns": columns}}, "contact": {"mu": mu},
                       "loads": [load]})
    model = build_lumped_model(case)
    integrator = Integrator(dt=f"{float(dt)!r} s", duration="0.05 s")
    traj = simulate(model, integrator, Solver(lcp="lemke"), Output(), Guards())
    assert traj.max_residual <= 1e-9
    assert traj.lemke_calls >= 1


# ---------------------------------------------------------------------------------------------
# momentum balance
# ---------------------------------------------------------------------------------------------
def momentum_defect(model: LumpedModel, traj, h: float, theta: float) -> tuple[np.ndarray, np.ndarray]:
    """Per-step defect of sum m (v+ - v) = h sum F_th - h alpha sum m v_th + sum H^T p,
    (n_rec - 1, 2) [N s] for (x, y), and the sum of the terms' magnitudes (same shape)."""
    n_step = len(traj.t) - 1
    md = np.repeat(model.mass, 2)
    alpha = model.info["alpha"]
    t, v, q = traj.t, traj.v, traj.q
    F = np.array([theta * model.force(b) + (1 - theta) * model.force(a) for a, b in zip(t[:-1], t[1:])])
    v_th = theta * v[1:] + (1 - theta) * v[:-1]
    Hp = traj.p[1:] @ model.H()

    def by_dir(x):
        return x.reshape(n_step, -1, 2).sum(1)

    dP = by_dir(md * (v[1:] - v[:-1]))
    defect = dP - h * by_dir(F) + h * alpha * by_dir(md * v_th) - by_dir(Hp)
    # round-off scale: every term before the internal forces cancel (K q, C v per DOF)
    Kabs, Cabs = np.abs(model.K), np.abs(model.C)
    internal = (np.abs(q[:-1]) + h * np.abs(v_th)) @ Kabs.T + np.abs(v_th) @ Cabs.T
    scale = (by_dir(md * (np.abs(v[1:]) + np.abs(v[:-1]))) + h * by_dir(np.abs(F))
             + by_dir(np.abs(Hp)) + h * by_dir(internal))
    return defect, scale


@HYP
@given(scenarios(schemes=("theta_moreau_jean",), thetas=(0.5, 0.75, 1.0)))
@example(SEED_4P6N)
def test_theta_moreau_jean_balances_momentum_exactly(sc):
    model, traj = simulate_scenario(sc)
    d, s = momentum_defect(model, traj, sc.dt, sc.theta)
    assert np.all(np.abs(d) <= IDENTITY_RTOL * s), (float(np.max(np.abs(d) / s)), sc)


@pytest.mark.parametrize("rows, columns, F_T, lift, tilt", [
    (3, 5, 6.9, 0.0, 0.0),   # the literal seed case (340 gf): slides and accelerates
    (3, 5, 4.6, 0.0, 0.0),   # the 4.6 N reading: stick-slips and stops
    (2, 3, 1.0, 2e-4, 0.04),  # a small lattice landing corner-first
], ids=["seed-6.9N", "seed-4.6N", "2x3-landing"])
def test_split_momentum_defect_is_first_order(rows, columns, F_T, lift, tilt):
    """The cumulative momentum defect D(h) = max_t |sum_steps defect| over 0.2 s: round-off for
    theta-Moreau-Jean; for the split it halves with h (measured ratios 1.9 .. 2.3 for these
    cases; D(1e-4) = 1.0e-4, 1.0e-4, 2.4e-4 N s, i.e. 1e-4 .. 3e-4 of the load impulse)."""
    D = {}
    for scheme in ("theta_moreau_jean", "moreau_rk4"):
        for h in (1e-4, 5e-5, 2.5e-5):
            sc = Scenario(rows=rows, columns=columns, F_T=F_T, lift=lift, tilt=tilt, scheme=scheme,
                          dt=h, duration=0.2)
            model, traj = simulate_scenario(sc)
            d, s = momentum_defect(model, traj, h, 0.5)
            D[scheme, h] = float(np.abs(np.cumsum(d, axis=0)).max())
            if scheme == "theta_moreau_jean":
                assert np.all(np.abs(d) <= IDENTITY_RTOL * s)
                assert D[scheme, h] <= 1e-9 * float(s.sum(0).max())
    split = [D["moreau_rk4", h] for h in (1e-4, 5e-5, 2.5e-5)]
    assert split[-1] > 1e3 * D["theta_moreau_jean", 2.5e-5]  # it does leak
    for coarse, fine in zip(split, split[1:]):
        assert 1.6 <= coarse / fine <= 2.6, split

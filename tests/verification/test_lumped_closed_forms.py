r"""The lumped engine against closed-form solutions of point masses on a Coulomb plane.

Every test runs both one-step integrators. For a single free block under constant forces and
no spring they are the same scheme: theta-Moreau-Jean with theta = 1/2 has no K or C to make
implicit, and Moreau's midpoint (q_m = q + h/2 v, v+ = v + h F(t + h/2)/m + p/m,
q+ = q_m + h/2 v+) is then the same trapezoidal update. They differ as soon as a spring acts
(implicit trapezoid vs explicit leapfrog) or the network has non-contact nodes (RK4).

Closed forms (g gravity, mu friction, m mass; plane y = 0; static = kinetic friction):

1. Constant tangential force F: stick for F < mu m g; otherwise x = (F - mu m g) t^2 / (2m).
2. Launched at v0: stops at T = v0 / (mu g) after D = v0^2 / (2 mu g).
3. Pulled through a spring k whose anchor moves at V: stuck until k V t1 = mu m g, then
   v(t) = V (1 - cos(w (t - t1))), w = sqrt(k / m), touching v = 0 at t1 + 2 pi n / w.
4. Dropped from h0 with Newton restitution e: each rebound velocity is -e times the impact
   velocity; the apexes are e^(2n) h0.
5. A chain of 5 blocks joined by springs, pulled at one end by F = Fdot t: quasi-statically
   block j starts slipping when F = j mu m g.
6. The seed's lattice finger sliding under F_T > mu F_N: its mass centre accelerates at
   (F_T - mu F_N) / M_total (global momentum balance with every loaded contact slipping).

The tolerances come from the schemes' known errors, derived next to each assertion.
References: J. J. Moreau (1988), Unilateral contact and dry friction in finite freedom
dynamics, CISM 302; M. Jean (1999), The non-smooth contact dynamics method, CMAME 177;
V. Acary, B. Brogliato (2008), Numerical Methods for Nonsmooth Dynamical Systems, ch. 10.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from fingersim.case import parse_case
from fingersim.case.lumped import Guards, Integrator, Output, Solver
from fingersim.engine.lumped.output import SLIP, STICK
from fingersim.engine.lumped.simulate import LumpedState, simulate
from fingersim.model.lumped import G0, build_lumped_model

SCHEMES = ("theta_moreau_jean", "moreau_rk4")
EPS = np.finfo(float).eps

MASS = 0.01  # [kg]
MU = 0.5  # [-]
GRAV = 9.81  # [m/s^2]
FRICTION = MU * MASS * GRAV  # [N] mu m g = 0.04905 N


# ----------------------------------------------------------------------------------------
# helpers
# ----------------------------------------------------------------------------------------
def block_case(*, loads=(), y=0.0, restitution=0.0, mu=MU, mass=MASS, gravity=GRAV):
    """One block named "b" at (0, y) [m] above the plane y = 0, with gravity along -y."""
    return parse_case({
        "model": {"kind": "custom",
                  "nodes": [{"name": "b", "mass": f"{mass} kg", "x": "0 m", "y": f"{y} m"}],
                  "gravity": f"{gravity} m/s^2", "damping": {"alpha": "0 1/s", "beta": "0 s"}},
        "contact": {"nodes": ["b"], "mu": mu, "restitution": restitution},
        "loads": list(loads),
    })


def chain_case(n: int, *, stiffness: float, fdot: float, duration: float):
    """n blocks b1..bn, b_j at x = -(j - 1) 1 cm, springs b_j-b_{j+1}; b1 pulled along +x by a
    force ramped at fdot [N/s] from t = 0."""
    nodes = [{"name": f"b{j}", "mass": f"{MASS} kg", "x": f"{-(j - 1) * 0.01} m", "y": "0 m"}
             for j in range(1, n + 1)]
    springs = [{"nodes": [f"b{j}", f"b{j + 1}"], "stiffness": f"{stiffness} N/m"} for j in range(1, n)]
    return parse_case({
        "model": {"kind": "custom", "nodes": nodes, "springs": springs,
                  "gravity": f"{GRAV} m/s^2", "damping": {"alpha": "0 1/s", "beta": "0 s"}},
        "contact": {"nodes": [f"b{j}" for j in range(1, n + 1)], "mu": MU},
        "loads": [{"node": "b1", "kind": "ramp", "fx": f"{fdot * duration} N",
                   "start": "0 s", "duration": f"{duration} s"}],
    })


def run(case, scheme: str, dt: float, duration: float, state=None):
    model = build_lumped_model(case)
    integrator = Integrator(scheme=scheme, dt=f"{float(dt)!r} s", duration=f"{float(duration)!r} s")
    traj = simulate(model, integrator, Solver(), Output(), Guards(), state=state)
    return model, traj


def first_time(traj, mask: np.ndarray) -> float:
    """Time [s] of the first record where mask holds (nan if never)."""
    i = int(np.argmax(mask))
    return float(traj.t[i]) if mask[i] else math.nan


# ----------------------------------------------------------------------------------------
# 1. constant tangential force
# ----------------------------------------------------------------------------------------
@pytest.mark.parametrize("scheme", SCHEMES)
@pytest.mark.parametrize("ratio", [0.5, 0.999])
def test_block_sticks_below_friction_limit(scheme, ratio):
    _, traj = run(block_case(loads=[{"node": "b", "fx": f"{ratio * FRICTION} N"}]), scheme, 1e-4, 0.5)
    # Stuck, the tangential impulse is solved exactly (u_T = 0): x moves only by round-off of
    # impulses ~ F h = 5e-6 N s, i.e. ~1e-20 m. A slip of even 1e-9 mu m g would give
    # 1e-9 mu g t^2 / 2 ~ 6e-10 m, five orders above this bound.
    assert np.abs(traj.q[:, 0]).max() < 1e-15
    assert np.all(traj.cstatus[1:, 0] == STICK)


@pytest.mark.parametrize("scheme", SCHEMES)
@pytest.mark.parametrize("ratio", [1.001, 1.2, 2.0])
def test_block_slides_at_constant_acceleration(scheme, ratio):
    force = ratio * FRICTION
    _, traj = run(block_case(loads=[{"node": "b", "fx": f"{force} N"}]), scheme, 1e-4, 0.5)
    exact = (force - FRICTION) / (2 * MASS) * traj.t ** 2
    # v is piecewise constant-acceleration, so the trapezoidal position update is exact: the
    # only error is round-off accumulated over n = 5000 steps, ~ n eps |x|.
    n = len(traj.t)
    assert np.abs(traj.q[:, 0] - exact).max() <= 10 * n * EPS * exact.max()
    assert np.all(traj.cstatus[1:, 0] == SLIP)


# ----------------------------------------------------------------------------------------
# 2. a block launched at v0
# ----------------------------------------------------------------------------------------
@pytest.mark.parametrize("scheme", SCHEMES)
@pytest.mark.parametrize("v0", [0.3, 1.0])
@pytest.mark.parametrize("dt", [1e-3, 1e-4])
def test_launched_block_stopping_time_and_distance(scheme, v0, dt):
    model = build_lumped_model(block_case())
    state = LumpedState.at_rest(model)
    state.v[0] = v0
    integrator = Integrator(scheme=scheme, dt=f"{float(dt)!r} s", duration=f"{float(1.2 * v0 / (MU * GRAV))!r} s")
    traj = simulate(model, integrator, Solver(), Output(), Guards(), state=state)
    a = MU * GRAV
    T, D = v0 / a, v0 ** 2 / (2 * a)
    # While sliding, each step removes exactly a h from v (impulse mu m g h), so v_k is the exact
    # v(t_k) until the step in which the exact v crosses zero; that step ends stuck. Hence the
    # first stuck record is at t in [T, T + h): the stopping time is first order in h.
    t_stop = first_time(traj, traj.cstatus[:, 0] == STICK)
    assert T - 1e-9 * dt <= t_stop < T + dt * (1 + 1e-9)
    # Distance: the trapezoidal rule is exact on every full sliding step; the last step starts
    # at r = v(t_N) in (0, a h] and adds h r / 2 instead of r^2 / (2a), an excess
    # r (a h - r) / (2a) in [0, a h^2 / 8]: the distance error is O(h^2).
    x_end = traj.q[-1, 0]
    assert -1e-12 * D <= x_end - D <= a * dt ** 2 / 8 + 1e-12 * D
    # ... and it stays stopped: no creep, no backward slip.
    after = traj.t >= t_stop
    assert np.ptp(traj.q[after, 0]) <= 1e-12 * D
    assert np.all(traj.cstatus[after, 0] == STICK)


# ----------------------------------------------------------------------------------------
# 3. a spring-pulled block: degenerate stick-slip (mu_s = mu_k)
# ----------------------------------------------------------------------------------------
SPRING_K = 100.0  # [N/m]
SPRING_V = 0.01  # [m/s]
OMEGA = math.sqrt(SPRING_K / MASS)  # [rad/s], 100 rad/s: period 62.8 ms
T1 = FRICTION / (SPRING_K * SPRING_V)  # [s], 49.05 ms


def spring_pull(scheme: str, dt: float, periods: float = 2.25):
    case = block_case(loads=[{"node": "b", "kind": "spring", "stiffness": f"{SPRING_K} N/m",
                              "anchor_velocity": f"{SPRING_V} m/s"}])
    return run(case, scheme, dt, T1 + periods * 2 * math.pi / OMEGA)[1]


def spring_pull_velocity(t: np.ndarray) -> np.ndarray:
    tau = np.maximum(t - T1, 0.0)
    return SPRING_V * (1.0 - np.cos(OMEGA * tau))


@pytest.mark.parametrize("scheme", SCHEMES)
def test_spring_pull_onset_and_velocity_history(scheme):
    dt = 1e-4
    traj = spring_pull(scheme, dt)
    # Onset: while stuck u = 0, so the spring force is k V t; both schemes apply the load of a
    # step at its midpoint (theta = 1/2 averages the affine load; the split evaluates it at
    # t + h/2), so the first slipping step is the first whose midpoint is past t1: it ends in
    # [t1 + h/2, t1 + 3h/2].
    t_on = first_time(traj, traj.cstatus[:, 0] == SLIP)
    assert T1 + 0.5 * dt * (1 - 1e-6) <= t_on <= T1 + 1.5 * dt * (1 + 1e-6)
    assert np.all(traj.cstatus[1:, 0][traj.t[1:] < T1] == STICK)

    # Velocity: the excess force k V (t - t1) starts continuously from zero, so the onset only
    # costs an O((w h)^2) local error; then the trapezoidal rule (theta-MJ) lags in phase by
    # w tau (w h)^2 / 12, leapfrog (Moreau midpoint) by half that. Bound, both schemes:
    # |v - v_exact| <= V (w h)^2 (w tau_max / 12 + 1).
    tau_max = traj.t[-1] - T1
    err = np.abs(traj.v[:, 0] - spring_pull_velocity(traj.t)).max()
    assert err <= SPRING_V * (OMEGA * dt) ** 2 * (OMEGA * tau_max / 12 + 1)

    # ... and that error is second order in h (the stick-slip transitions are C^1 here).
    half = spring_pull(scheme, dt / 2)
    err2 = np.abs(half.v[:, 0] - spring_pull_velocity(half.t)).max()
    order = math.log2(err / err2)
    assert 1.9 <= order <= 2.1, f"velocity errors {err:.3g}, {err2:.3g} m/s: order {order:.3f}"


@pytest.mark.parametrize("scheme", SCHEMES)
def test_spring_pull_stops_and_restarts_at_closed_form_times(scheme):
    dt = 1e-4
    traj = spring_pull(scheme, dt)
    t, v, s = traj.t, traj.v[:, 0], traj.cstatus[:, 0]
    touch = T1 + 2 * math.pi / OMEGA * np.arange(1, 3)  # [s] where v = 0 (and v' = 0) again
    # The block never slides backward: v >= 0 up to round-off of v ~ V.
    assert v.min() >= -1e-12 * SPRING_V
    for tn in touch:
        # The discrete velocity minimum near t_n: it lies within one step of t_n (the phase lag
        # is tau (w h)^2 / 12 ~ 1e-6 s << h) and it is zero up to the bound of the history test.
        win = np.flatnonzero(np.abs(t - tn) <= 0.25 * math.pi / OMEGA)
        k = win[np.argmin(v[win])]
        assert abs(t[k] - tn) <= dt * (1 + 1e-6) + (tn - T1) * (OMEGA * dt) ** 2 / 12
        assert v[k] <= SPRING_V * (OMEGA * dt) ** 2 * (OMEGA * (tn - T1) / 12 + 1)
    # Stop/restart: at t_n the spring force is exactly mu m g again, so the block may stick for
    # a step there (degenerate stick-slip), and nowhere else after the onset.
    stuck = np.flatnonzero((s == STICK) & (t > T1 + 2 * dt))
    if stuck.size:
        dist = np.abs(t[stuck][:, None] - touch[None, :]).min(axis=1)
        assert dist.max() <= 2 * dt, f"stuck at t = {t[stuck][dist > 2 * dt]} s, away from {touch} s"


# ----------------------------------------------------------------------------------------
# 4. a bouncing ball with Newton restitution
# ----------------------------------------------------------------------------------------
DROP = 0.05  # [m]


@pytest.mark.parametrize("scheme", SCHEMES)
@pytest.mark.parametrize("e, n_bounce", [(0.8, 4), (0.5, 3)])
@pytest.mark.parametrize("dt", [1e-4, 1e-5])
def test_bouncing_ball_restitution_and_apexes(scheme, e, n_bounce, dt):
    _, traj = run(block_case(y=DROP, restitution=e), scheme, dt, 0.6)
    y = DROP + traj.q[:, 1]
    v = traj.v[:, 1]
    impacts = np.flatnonzero((v[:-1] < 0) & (v[1:] > 0))[:n_bounce + 1]
    assert len(impacts) == n_bounce + 1
    # Newton's law is imposed at the velocity level in the impact step, u+ = -e u-, with
    # u- the velocity at the start of the step: exact up to round-off.
    ratio = v[impacts + 1] / v[impacts]
    assert np.abs(ratio + e).max() <= 1e-12
    assert np.all(traj.cstatus[impacts + 1, 0] == STICK)  # normal impulse > 0, no slip

    # Apexes. Free flight under constant g conserves y + v^2/(2g) exactly (trapezoidal rule),
    # so the error comes from the impacts only. The impact step k starts at y_k in
    # (-h|v|/2, h|v|/2] (it is the first step whose mid-step gap is <= 0), and it moves the ball
    # by h (1 - e) v_k / 2. With H_n the apex before impact n+1:
    #   H_{n+1} - e^2 H_n = (1 - e^2) y_k - (1 - e) h |v_k| / 2  in  [-(1-e)(2+e), (1-e)e] h|v_k|/2
    # so |H_n - e^(2n) h0| <= sum_i e^(2(n-1-i)) (1-e)(2+e) h |v_i| / 2, plus g h^2 / 8 for
    # reading the apex off the sampled y. |v_i| <= 1.01 e^i sqrt(2 g h0) covers its own O(h).
    segments = np.split(np.arange(len(y)), impacts + 1)[1:n_bounce + 1]
    for n, seg in enumerate(segments, start=1):
        apex = y[seg].max()
        v_imp = 1.01 * np.sqrt(2 * GRAV * DROP) * e ** np.arange(n)
        bound = sum(e ** (2 * (n - 1 - i)) * (1 - e) * (2 + e) / 2 * dt * v_imp[i] for i in range(n))
        bound += GRAV * dt ** 2 / 8
        assert abs(apex - e ** (2 * n) * DROP) <= bound, f"apex {n}: {apex:.6g} m"


# ----------------------------------------------------------------------------------------
# 5. the slip front along a chain of 5 blocks
# ----------------------------------------------------------------------------------------
CHAIN_K = 1000.0  # [N/m]
CHAIN_W = math.sqrt(CHAIN_K / MASS)  # [rad/s] 316 rad/s


@pytest.mark.parametrize("scheme", SCHEMES)
@pytest.mark.parametrize("fdot", [0.4, 0.1])
def test_chain_slip_front_onsets(scheme, fdot):
    """Quasi-statically block j starts slipping at F = j mu m g, i.e. t_j = j mu m g / Fdot."""
    n, dt = 5, 1e-4
    duration = (n + 0.5) * FRICTION / fdot
    _, traj = run(chain_case(n, stiffness=CHAIN_K, fdot=fdot, duration=duration), scheme, dt, duration)
    onset = np.array([first_time(traj, traj.cstatus[:, j] == SLIP) for j in range(n)])
    quasi_static = np.arange(1, n + 1) * FRICTION / fdot
    assert np.all(np.isfinite(onset))
    assert np.all(np.diff(onset) > 0), f"onsets out of order: {onset} s"

    # Block 1: everything is at rest until F(t_mid) > mu m g (midpoint load, as for the spring
    # pull): it starts in the step ending in [t_1 + h/2, t_1 + 3h/2].
    assert quasi_static[0] + 0.5 * dt * (1 - 1e-6) <= onset[0] <= quasi_static[0] + 1.5 * dt * (1 + 1e-6)

    # Block 2, exactly: block 1 alone slides under F - mu m g = Fdot tau against the spring to
    # the stuck block 2, x1 = (Fdot/k)(tau - sin(w tau)/w) (v1 >= 0: it never sticks again), and
    # block 2 goes when k x1 = mu m g. Discretely: the same step granularity [h/2, 3h/2] plus
    # the trapezoidal phase lag tau (w h)^2 / 12 (leapfrog: half of it).
    tau = brentq(lambda s: s - math.sin(CHAIN_W * s) / CHAIN_W - FRICTION / fdot,
                 0.0, 2 * FRICTION / fdot + 2 / CHAIN_W)
    t2 = quasi_static[0] + tau
    lag = tau * (CHAIN_W * dt) ** 2 / 12
    assert t2 + 0.5 * dt - lag <= onset[1] <= t2 + 1.5 * dt + lag + 1.5 * dt * 1e-6, \
        f"block 2 at {onset[1]:.6f} s, exact {t2:.6f} s"

    # Blocks j >= 2 against the quasi-static times. Between onsets, the quasi-static motion is
    # affine in t and the deviation from it obeys the free, undamped chain (friction forces are
    # constant while the slip set is fixed), so its energy is constant; at the onset of block i
    # the quasi-static velocities of blocks 1..i jump by Fdot/k, which adds at most
    # sqrt(i m) Fdot/k to the deviation's energy norm (sticking only removes energy). A spring's
    # force deviation is at most sqrt(k) times that norm, so at block j's onset the force in
    # spring j-1 is off by <= (Fdot / w) sum_{i<j} sqrt(i): a time error
    # <= sum_{i<j} sqrt(i) / w (tight for j = 2, where it is |sin(w tau)| / w), plus 2h for
    # the discrete onsets. With w = 316 rad/s: 3.2, 7.6, 13.1, 19.4 ms, against onset spacings
    # of 123 ms (Fdot = 0.4 N/s) and 490 ms (0.1 N/s).
    bound = np.array([sum(math.sqrt(i) for i in range(1, j)) for j in range(1, n + 1)]) / CHAIN_W + 2 * dt
    dev = onset - quasi_static
    assert np.all(np.abs(dev) <= bound), f"onset - quasi-static = {dev} s, bound {bound} s"


# ----------------------------------------------------------------------------------------
# 6. the finger's own sliding acceleration
# ----------------------------------------------------------------------------------------
F_T = 6.9  # [N]
SEED_MU = 1.5
SEED_ALPHA = 1e-7  # [1/s]


@pytest.mark.parametrize("scheme", SCHEMES)
@pytest.mark.parametrize("grams", [340, 280])
def test_seed_lattice_sliding_acceleration(scheme, grams):
    """Seed 000 literally: mu F_N < F_T, so the finger slides and accelerates at
    (F_T - mu F_N) / M_total = 31.64 (340 gf) and 46.35 m/s^2 (280 gf)."""
    case = parse_case({"loads": [{"node": "s3", "fx": f"{F_T} N", "fy": f"-{grams} gf"}]})
    model = build_lumped_model(case)
    F_N = grams * 1e-3 * G0
    M = 15 * 4.0e-3  # [kg] the seed's 15 masses of 4 g, independent of the model
    a_exact = (F_T - SEED_MU * F_N) / M
    assert a_exact == pytest.approx({340: 31.64, 280: 46.35}[grams], abs=0.01)

    # Expected value of the split's acceleration. In steady sliding every node moves with the
    # same q(t) = q0 + v t + a t^2 / 2. The Moreau half (contact row) is exact for that, but
    # the RK4 half sees the contact nodes through x_c(s) interpolated linearly between steps,
    # which overshoots the exact q_c by a h^2 s (1 - s) / 2: by a h^2 / 8 at the RK4 mid
    # stages (weight 4/6). Each spring joining a contact node to an RK4 node with x-stiffness
    # k d_x^2 therefore pushes the RK4 side by an extra k d_x^2 a h^2 / 12 that its contact
    # side does not feel: momentum grows by a h^2 sum(k d_x^2) / 12 per unit time, i.e.
    #   a_split = a (1 + h^2 sum(k d_x^2) / (12 M)).
    # Between the rows e and s of the lattice, the vertical links have d_x = 0 and the eight
    # diagonals d_x^2 = 1/2: sum(k d_x^2) = 8 * 5000 / 2 = 20000 N/m (bias 2.8e-4 at 0.1 ms).
    for dt in (1e-4, 5e-5):
        integrator = Integrator(scheme=scheme, dt=f"{float(dt)!r} s", duration="1.0 s")
        traj = simulate(model, integrator, Solver(), Output(), Guards())
        sel = traj.t >= traj.t[-1] - 0.5
        # every loaded contact slides over the window (the rear lifts: open contacts are fine)
        assert np.all(traj.cstatus[sel] != STICK)
        assert np.any(traj.cstatus[sel] == SLIP)
        vx_cm = traj.v[:, 0::2] @ model.mass / model.mass.sum()
        a_cm = np.polyfit(traj.t[sel], vx_cm[sel], 1)[0]
        a_bone = np.polyfit(traj.t[sel], traj.v[sel, 2 * model.bone], 1)[0]
        bias = dt ** 2 * 8 * 5000 / 2 / (12 * M) if scheme == "moreau_rk4" else 0.0
        # Besides the bias, the only force not in the balance is the damping alpha M v
        # (beta K v vanishes on a rigid translation): it lowers the slope by a relative
        # alpha t ~ 1e-7 over the window; 2 alpha t_end bounds it. For the split we also allow
        # 1% of the bias for its next-order terms.
        rtol = 2 * SEED_ALPHA * traj.t[-1] + 0.01 * bias
        expected = a_exact * (1 + bias)
        assert abs(a_cm - expected) <= rtol * a_exact, \
            f"dt={dt}: a_cm = {a_cm:.8g} m/s^2, expected {expected:.8g} (closed form {a_exact:.8g})"
        assert abs(a_bone - expected) <= rtol * a_exact

r"""fingersim's theta-Moreau-Jean against Siconos 4.4 on the seed lattice (peer comparison).

Both codes integrate the same discrete equations (theta = 1/2, h = 1e-4 s, 30 DOF, 5 contacts)::

    W_hat (v_{k+1} - v_k) = h (F - C v_k - K q_k - h theta K v_k) + H^T p,
    W_hat = M + h theta C + h^2 theta^2 K,       q_{k+1} = q_k + h (theta v_{k+1} + (1 - theta) v_k),

with p from the 2D Coulomb / Signorini LCP of the contacts in the index set (Siconos:
LagrangianLinearTIDS + NewtonImpactFrictionNSL + MoreauJeanOSI + FrictionContact 2D Lemke, run
by ``benchmarks/peers/siconos_lumped.py`` under /usr/bin/python3; fingersim never imports it).
The only modelling choice that differs by default is the activation rule of a contact:
Siconos takes y + gamma h ydot <= 0 (gamma = 1/2), fingersim gap + h/2 u_N <= 1e-9 m. With
Siconos' threshold 0 a loaded resting contact whose gap comes out as +1e-19 m by round-off is
dropped for a step, and the two runs part at step 2 by ~3e-7 m (see the pitfalls in the
lumped-finger brief). Here the peer gets fingersim's rule (gamma = 1/2, threshold =
contact.activation_tolerance), so every contact decision is the same and the trajectories may
only differ by round-off.

Tolerance. With identical index sets the per-step maps are the same affine map up to round-off:
fingersim applies a precomputed W_hat^-1 (fastmath reassociated sums), Siconos an LU solve; the
iteration matrix is well conditioned (W_hat ~ M + h^2/4 K, cond ~ 1.1) and the step map is
stable, so the relative difference grows at most like n eps (n = 3000 steps, eps = 2.2e-16:
7e-13), doubled at most by integrating v into q. RTOL = 1e-10 relative to the largest value of
each quantity over the run is ~100x that bound (measured: 1.0e-12 for q in the literal case,
which slides 1.45 m; 3e-14 in the 4.6 N reading), and ~1000x below what one different contact
decision produces (one step of free flight: a h^2 ~ 1e-7 m). Contact statuses (open / stick /
slip, from the impulses by the kernel's rule) must agree at every step.

The physically determined quantities are checked too: in the literal case (F_T = 6.9 N >
mu F_N = 5.00 N) the mass centre slides at (F_T - mu F_N) / M_total = 31.64 m/s^2; in the
4.6 N reading (r = 0.92) the finger stick-slips and is at rest by 0.3 s.

Not marked ``validate``: it takes ~2 s (plus a one-time JIT compile of the kernel if the numba
cache is cold, ~10 s), so the default suite runs it.
"""
from __future__ import annotations

import subprocess
from pathlib import Path

import numpy as np
import pytest

from fingersim.api import shipped_case
from fingersim.case.lumped import Integrator, Output
from fingersim.engine.lumped.simulate import simulate
from fingersim.model.lumped import build_lumped_model

SYSTEM_PYTHON = "/usr/bin/python3"
PEER = Path(__file__).resolve().parents[2] / "benchmarks" / "peers" / "siconos_lumped.py"
DURATION = 0.3  # [s]
RTOL = 1e-10  # [-] see the module docstring
CASES = {"literal_340gf": "slide_340gf", "reading_4p6N_340gf": "slide_reading_4p6N_340gf"}


def _siconos_missing() -> str | None:
    """Why the peer cannot run here, or None."""
    if not PEER.exists():
        return f"the peer script {PEER} is missing"
    if not Path(SYSTEM_PYTHON).exists():
        return f"{SYSTEM_PYTHON} does not exist"
    try:
        out = subprocess.run([SYSTEM_PYTHON, "-c", "import siconos"], capture_output=True,
                             text=True, timeout=60)
    except (OSError, subprocess.TimeoutExpired) as err:
        return f"{SYSTEM_PYTHON} -c 'import siconos' could not run: {err}"
    if out.returncode != 0:
        last = (out.stderr.strip().splitlines() or ["(no message)"])[-1]
        return f"{SYSTEM_PYTHON} cannot import siconos ({last}); install the Debian package python3-siconos"
    return None


@pytest.fixture(scope="module")
def siconos():
    why = _siconos_missing()
    if why is not None:
        pytest.skip(why)


def _status(model, pN, pT, v):
    """(n_rec, nc) int8 status from per-step impulses by the kernel's rule: 0 open, 1 stick, 2 slip."""
    c = model.contact_nodes
    ut = v[:, 2 * c] * model.plane_tangent[0] + v[:, 2 * c + 1] * model.plane_tangent[1]  # [m/s]
    slip = (np.abs(pT) >= model.mu * pN * (1.0 - 1e-9)) & (np.abs(ut) > 0.0)
    return np.where(pN <= 0.0, 0, np.where(slip, 2, 1)).astype(np.int8)


@pytest.fixture(scope="module", params=list(CASES), ids=list(CASES))
def runs(request, siconos, tmp_path_factory):
    """(model, fingersim trajectory, peer output dict) for one shipped case over DURATION."""
    case = shipped_case(CASES[request.param])
    model = build_lumped_model(case)
    settings = Integrator(scheme="theta_moreau_jean", theta=0.5, dt=f"{float(case.integrator.dt)!r} s",
                          duration=f"{float(DURATION)!r} s")
    traj = simulate(model, settings, case.solver, Output(every=1), case.guards)
    tmp = tmp_path_factory.mktemp(f"siconos_{request.param}")
    fin, fout = tmp / "in.npz", tmp / "out.npz"
    np.savez(fin, M=model.M, K=model.K, C=model.C, q0=np.zeros(model.n_dof), v0=np.zeros(model.n_dof),
             X0=model.X0, contact_nodes=model.contact_nodes, plane_height=model.plane_point[1],
             mu=model.mu, e=model.restitution, F=model.force(0.0), dt=settings.dt, n_steps=traj.steps,
             theta=settings.theta, record_every=1,
             gamma=0.5, activation_threshold=model.activation_tolerance)
    out = subprocess.run([SYSTEM_PYTHON, str(PEER), str(fin), str(fout)], capture_output=True,
                         text=True, timeout=300)
    assert out.returncode == 0, f"the Siconos peer failed:\n{out.stderr}"
    with np.load(fout) as f:
        peer = {k: f[k] for k in f.files}
    return request.param, model, traj, peer


def _first(mask):
    idx = np.flatnonzero(mask)
    return int(idx[0]) if idx.size else None


def test_peer_took_fingersim_activation_rule(runs):
    _, model, traj, peer = runs
    assert float(peer["gamma"]) == 0.5
    assert float(peer["activation_threshold"]) == model.activation_tolerance
    assert peer["q"].shape == traj.q.shape
    np.testing.assert_allclose(peer["t"], traj.t, rtol=0, atol=1e-12)


def test_contact_decisions_agree_at_every_step(runs):
    name, model, traj, peer = runs
    st_peer = _status(model, peer["pN"], peer["pT"], peer["v"])
    diff = np.any(st_peer[1:] != traj.cstatus[1:], axis=1)
    k = _first(diff)
    assert k is None, (f"{name}: contact status differs first at step {k + 1} (t = {traj.t[k + 1]:.4f} s): "
                       f"fingersim {traj.cstatus[k + 1]}, Siconos {st_peer[k + 1]}")
    # the runs are not trivial: contacts lift off, stick and slip
    changes = np.count_nonzero(np.any(traj.cstatus[2:] != traj.cstatus[1:-1], axis=1))
    assert changes >= 5
    assert set(np.unique(traj.cstatus[1:]).tolist()) == {0, 1, 2}


@pytest.mark.parametrize("what", ["q", "v", "p"])
def test_trajectories_agree_to_round_off(runs, what):
    name, model, traj, peer = runs
    if what == "p":
        ours = traj.p
        theirs = np.stack([peer["pN"], peer["pT"]], axis=-1).reshape(ours.shape)
    else:
        ours, theirs = getattr(traj, what), peer[what]
    scale = float(np.abs(ours).max())
    err = np.abs(ours - theirs).max(axis=1)  # (n_rec,)
    tol = RTOL * scale
    k = _first(err > tol)
    assert k is None, (f"{name}: {what} differs by {err.max():.3g} (max over the run, tolerance "
                       f"{tol:.3g} = {RTOL:g} x {scale:.3g}); first above tolerance at step {k}, "
                       f"t = {traj.t[k]:.4f} s")


def test_physically_determined_quantities(runs):
    name, model, traj, peer = runs
    F = model.force(0.0)  # (n_dof,) [N]
    FT, FN = F[0::2].sum(), -F[1::2].sum()
    t = traj.t
    for who, q, v in (("fingersim", traj.q, traj.v), ("siconos", peer["q"], peer["v"])):
        x_cm = q[:, 0::2] @ model.mass / model.total_mass  # (n_rec,) [m]
        v_cm = v[:, 0::2] @ model.mass / model.total_mass  # (n_rec,) [m/s]
        if name.startswith("literal"):
            # gross slip: the plane supplies mu sum(p_N)/h = mu F_N on average, the rest accelerates
            sel = t >= 0.2
            a = 2.0 * np.polyfit(t[sel], x_cm[sel], 2)[0]
            assert a == pytest.approx((FT - model.mu[0] * FN) / model.total_mass, rel=1e-4), who
        else:
            assert FT < model.mu[0] * FN
            assert abs(v_cm[-1]) < 1e-3, who  # at rest (classify.velocity_tolerance)
            assert np.abs(v[-1]).max() < 5e-3, who

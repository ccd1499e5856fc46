#!/usr/bin/python3
"""Siconos peer for fingersim: a lumped (point-mass) finger on a rigid plane.

Standalone script for the *system* interpreter (it needs numpy and siconos,
both from Debian's python3-siconos; fingersim itself never imports siconos)::

    /usr/bin/python3 benchmarks/peers/siconos_lumped.py IN.npz OUT.npz

Model (Siconos vocabulary)
--------------------------
* one ``LagrangianLinearTIDS(q0, v0, M, K, C)`` for the whole finger, ``q``
  the displacement from the reference configuration, ``fExt = F``::

      M dv = (F - K q - C v) dt + dP

* per contact node i one ``Interaction(NewtonImpactFrictionNSL(e, 0., mu_i, 2),
  LagrangianLinearTIR(H_i, b_i))`` with ``y = H_i q + b_i``:
  row 0 (normal, +y):  gap = X0[i,1] + q[2i+1] - plane_height,
  row 1 (tangent, +x): q[2i]  (only its velocity matters).
* ``MoreauJeanOSI(theta)`` (gamma left at its default), ``FrictionContact(2,
  SICONOS_FRICTION_2D_LEMKE)``, ``TimeDiscretisation(0, dt)``,
  ``TimeStepping(nsds, td, osi, osnspb)``.

What Siconos 4.4 does with this set-up (read from MoreauJeanOSI /
TimeStepping sources and checked on the installed build):
* iteration matrix W = M + h*theta*C + (h*theta)^2*K (constant here);
* one solve per step (the NSDS is linear, so no Newton loop);
* activation of contact i for step k -> k+1 ("index set 1"):
  y_k + gamma*h*ydot_k <= constraintActivationThreshold, gamma = 0.5 (default,
  useGamma False) and threshold 0.0, evaluated with the state at the end of
  step k; deactivated otherwise (lambda reset to 0).  With threshold 0 a
  resting contact whose gap/velocity come out as +1e-17 by round-off is
  dropped for one step (one free step, penetration ~ a*h^2); Moreau-Jean has
  no position correction, so such penetrations stay;
* Newton restitution on the normal velocity only: the LCP is posed on
  u_N(k+1) + e*u_N(k) (e = 0: u_N(k+1) >= 0 complementary to the impulse);
* lambda(1) of each interaction is the contact impulse over the step [N s]
  (percussion, p(1) = H^T lambda(1)), in the local frame (normal, tangent).

Input keys (SI units; node i has DOFs 2i (x), 2i+1 (y)):
    M, K, C (n_dof, n_dof); q0, v0, F (n_dof,); X0 (n_node, 2);
    contact_nodes (nc,) int; mu (nc,) or a scalar (every contact);
    plane_height, e, dt, theta scalars;
    n_steps int; record_every int (optional, default 1).
    Optional, normally absent: gamma (MoreauJeanOSI.setGamma) and
    activation_threshold (setConstraintActivationThreshold), to override the
    Siconos defaults of the activation rule.

Output keys:
    t (n_rec,), q (n_rec, n_dof), v (n_rec, n_dof), pN (n_rec, nc),
    pT (n_rec, nc), impulse_note, wall_time_loop [s], us_per_step [us],
    n_steps, record_every, siconos_version, siconos_module_version,
    gamma, use_gamma, activation_threshold, solver, openblas_num_threads.
    Record 0 is the initial state (pN = pT = 0); record j >= 1 is the state
    after step j*record_every, with the impulses *of that step* only (the
    impulses of the unrecorded steps in between are not accumulated).
"""

import os
import subprocess
import sys
import time

# The systems here are tiny (tens of DOFs): with a multi-threaded OpenBLAS
# ~20-30 % of each step goes into thread hand-off (sched_yield) in the tiny
# dgetrs/dtrsm calls, so BLAS is pinned to one thread by default.
# Must be set before numpy/siconos load the BLAS; an explicit setting wins.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402

import siconos  # noqa: E402
import siconos.kernel as sk  # noqa: E402
import siconos.numerics as sn  # noqa: E402


IMPULSE_NOTE = (
    "pN, pT = Siconos Interaction.lambda(1) (normal, tangent) of the recorded "
    "step: the contact impulse over that single step [N s] (Moreau-Jean "
    "percussion, p = H^T lambda(1)); tangent positive along +x; 0 when the "
    "contact is not in index set 1"
)


def _debian_version():
    try:
        out = subprocess.run(
            ["dpkg-query", "-W", "-f=${Version}", "python3-siconos"],
            capture_output=True, text=True, timeout=10,
        )
        if out.returncode == 0 and out.stdout.strip():
            return out.stdout.strip()
    except Exception:
        pass
    return ""


def _scalar(d, key, default=None, cast=float):
    if key not in d:
        if default is None:
            raise KeyError(f"missing key {key!r} in input npz")
        return default
    return cast(np.asarray(d[key]).reshape(()))


def build(d):
    M = np.ascontiguousarray(d["M"], dtype=float)
    K = np.ascontiguousarray(d["K"], dtype=float)
    C = np.ascontiguousarray(d["C"], dtype=float)
    q0 = np.ascontiguousarray(d["q0"], dtype=float).ravel()
    v0 = np.ascontiguousarray(d["v0"], dtype=float).ravel()
    F = np.ascontiguousarray(d["F"], dtype=float).ravel()
    X0 = np.asarray(d["X0"], dtype=float).reshape(-1, 2)
    nodes = np.asarray(d["contact_nodes"], dtype=int).ravel()
    plane = _scalar(d, "plane_height")
    mu = np.broadcast_to(np.asarray(d["mu"], dtype=float), nodes.shape)  # (nc,) [-]
    e = _scalar(d, "e")
    dt = _scalar(d, "dt")
    theta = _scalar(d, "theta", 0.5)
    n_steps = _scalar(d, "n_steps", cast=int)
    n_dof = M.shape[0]
    assert M.shape == K.shape == C.shape == (n_dof, n_dof)
    assert q0.shape == v0.shape == F.shape == (n_dof,)
    assert X0.shape[0] * 2 == n_dof

    t0 = 0.0
    T = t0 + (n_steps + 1) * dt  # a bit beyond the last step
    ds = sk.LagrangianLinearTIDS(q0, v0, M, K, C)
    ds.setFExtPtr(F)

    nsds = sk.NonSmoothDynamicalSystem(t0, T)
    nsds.insertDynamicalSystem(ds)

    inters = []
    for i, mu_i in zip(nodes, mu):
        H = np.zeros((2, n_dof))
        H[0, 2 * i + 1] = 1.0  # normal: y dof
        H[1, 2 * i] = 1.0      # tangent: x dof
        b = np.array([X0[i, 1] - plane, 0.0])
        rel = sk.LagrangianLinearTIR(H, b)
        nsl = sk.NewtonImpactFrictionNSL(e, 0.0, float(mu_i), 2)
        inter = sk.Interaction(nsl, rel)
        nsds.link(inter, ds)
        inters.append(inter)

    osi = sk.MoreauJeanOSI(theta)
    # Optional overrides; by default Siconos' own values are kept
    # (gamma = 0.5, useGamma False, threshold 0.0 in 4.4).
    if "gamma" in d:
        osi.setGamma(_scalar(d, "gamma"))
    if "activation_threshold" in d:
        osi.setConstraintActivationThreshold(_scalar(d, "activation_threshold"))
    td = sk.TimeDiscretisation(t0, dt)
    osnspb = sk.FrictionContact(2, sn.SICONOS_FRICTION_2D_LEMKE)
    sim = sk.TimeStepping(nsds, td, osi, osnspb)
    sim.initialize()
    return dict(ds=ds, inters=inters, sim=sim, osi=osi, osnspb=osnspb, dt=dt,
                n_steps=n_steps, n_dof=n_dof, nc=len(nodes))


def run(d):
    m = build(d)
    ds, inters, sim = m["ds"], m["inters"], m["sim"]
    n_steps, n_dof, nc, dt = m["n_steps"], m["n_dof"], m["nc"], m["dt"]
    rec = _scalar(d, "record_every", 1, cast=int)
    if rec < 1:
        raise ValueError("record_every must be >= 1")
    n_rec = n_steps // rec + 1

    t = np.empty(n_rec)
    Q = np.empty((n_rec, n_dof))
    V = np.empty((n_rec, n_dof))
    P = np.zeros((n_rec, nc, 2))

    # numpy views on the Siconos state/multiplier storage (no copy); the
    # buffers are allocated once by Siconos, so the views stay valid.
    qv = ds.q()
    vv = ds.velocity()
    lv = [inter.lambda_(1) for inter in inters]

    t[0] = 0.0
    Q[0] = qv
    V[0] = vv

    # Record between computeOneStep() (which updates q, v and lambda) and
    # nextStep(): nextStep() updates the index sets for the next step and
    # zeroes lambda(1) of every contact it deactivates, so reading lambda
    # after it would lose the impulse of a step that ends in a separation.
    step = sim.computeOneStep
    nxt = sim.nextStep
    j = 1
    tic = time.perf_counter()
    if rec == 1:
        for k in range(1, n_steps + 1):
            step()
            Q[k] = qv
            V[k] = vv
            Pk = P[k]
            for c in range(nc):
                Pk[c] = lv[c]
            nxt()
    else:
        for k in range(1, n_steps + 1):
            step()
            if k % rec == 0:
                Q[j] = qv
                V[j] = vv
                Pj = P[j]
                for c in range(nc):
                    Pj[c] = lv[c]
                j += 1
            nxt()
    wall = time.perf_counter() - tic

    t[:] = np.arange(n_rec) * rec * dt
    osi = m["osi"]
    return dict(
        t=t, q=Q, v=V, pN=P[:, :, 0].copy(), pT=P[:, :, 1].copy(),
        impulse_note=np.array(IMPULSE_NOTE),
        wall_time_loop=np.array(wall),
        us_per_step=np.array(1e6 * wall / max(n_steps, 1)),
        n_steps=np.array(n_steps), record_every=np.array(rec),
        siconos_version=np.array(_debian_version() or str(siconos.version)),
        siconos_module_version=np.array(str(getattr(siconos, "version", ""))),
        gamma=np.array(osi.gamma()), use_gamma=np.array(bool(osi.useGamma())),
        activation_threshold=np.array(osi.constraintActivationThreshold()),
        solver=np.array("FrictionContact(2, SICONOS_FRICTION_2D_LEMKE)"),
        openblas_num_threads=np.array(os.environ.get("OPENBLAS_NUM_THREADS", "")),
    )


def main(argv):
    if len(argv) != 3:
        sys.stderr.write(f"usage: /usr/bin/python3 {argv[0]} IN.npz OUT.npz\n")
        return 2
    with np.load(argv[1], allow_pickle=False) as f:
        d = {k: f[k] for k in f.files}
    out = run(d)
    np.savez(argv[2], **out)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))

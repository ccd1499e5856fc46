r"""FE procedure verification: homogeneous creep and recovery through the whole VISCO step.

A rectangular block ``LX x LY`` (CPE8 and CPE6, structured), roller base (u_y = 0 on y = 0),
symmetry u_x = 0 on x = 0, free right side, its whole flat top the contact candidate set, pressed
by the rigid frictionless plate under the seed's force history F(t) (ramp 0 -> F over 0-1 s, hold
to 6 s, ramp down over 6-7 s, free to 17 s) with the Poly 74-45 Prony material. Every top node is
in contact while F > 0 and the supports are all frictionless, so the state is homogeneous
plane-strain uniaxial compression, ``F = diag(l2, l1, 1)`` (l1 along y, the loaded direction)::

    P(t) = F(t) / (LX T) = l1 S_yy,    S_xx = 0      (nominal stress, T the out-of-plane thickness)

which is what ``test_material_creep.Reference`` integrates as rate equations (scalar-Python
stresses, DOP853 at rtol 1e-10, restarted at the kinks) -- independent of the kernels and of the
FE. The FE outputs follow exactly: plate U2 = (l1 - 1) LY, LE22 = ln l1, U1 at x = LX is
(l2 - 1) LX, CPRESS = P on every top node (the consistent nodal forces over the tributary areas).

Asserted:

* force control: relative error of U2 and LE22 <= 1e-4 on a fine time grid with CETOL-driven
  increments (tight cetol, small max_increment), RF2 = F(t), all top nodes in contact;
* the time-convergence order of the step at fixed increments h: 2 (the linear-in-time stress
  update of the Prony terms), measured 2.00;
* release: after 7 s the plate is released (control code 2), RF2 = 0 and U2 is the top surface's
  displacement; COPEN = 0 on the top at the frames;
* displacement control with the U2 history of the force-controlled run prescribed: RF2 = F(t);
* contact invariants on a crowned block (partial contact, growing by creep during the hold):
  penetration of inactive nodes <= GAP_TOL, active nodes exactly on the plate, reactions >= 0;
* a Drucker-unstable Ogden material file is refused with a CaseError naming ``material.name``.
"""
from __future__ import annotations

import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from fingersim.api import run
from fingersim.case import parse_case
from fingersim.case.fe import Procedure
from fingersim.engine.fe.contact import GAP_TOL
from fingersim.engine.fe import run as run_fe
from fingersim.engine.fe.newton import Solver
from fingersim.engine.fe.output import FEOutput
from fingersim.engine.fe.procedure import run_procedure
from fingersim.errors import CaseError, SimulationError
from fingersim.materials import load_material
from fingersim.model.fe.build import build_fe_model
from fingersim.model.fe.io import with_sensors
from fingersim.model.fe.mesh import Mesh
from fingersim.model.fe.model import RELEASED, FEModel
from fingersim.model.fe.geometry import rectangle_mesh as rect_mesh  # noqa: E402

sys.path.insert(0, str(Path(__file__).parent))
from test_material_creep import Reference  # noqa: E402  (the independent rate-equation reference)

MPa = 1e6
LX, LY, T = 2e-3, 1e-3, 0.01  # block width, height, out-of-plane thickness [m]
P0 = 0.5 * MPa  # nominal pressure at the hold [Pa]: LE22 = -12.5 % at 1 s, -14.6 % at 6 s, -0.4 % at 17 s
F0 = P0 * LX * T  # plate force [N]
SEED_T = np.array([0.0, 1.0, 6.0, 7.0, 17.0])  # [s]
SEED_F = np.array([0.0, F0, F0, 0.0, 0.0])  # [N]
FRAMES = [1.0, 6.0, 7.0, 8.0, 17.0]
LAW = load_material("poly74_45_polyurethane")




def nodes_at(X, axis, value):
    return np.flatnonzero(np.abs(X[:, axis] - value) <= 1e-12 * max(1.0, abs(value)) + 1e-15)


def block_model(kind, *, control="force", amp=(SEED_T, SEED_F), duration=17.0, crown=0.0, nx=2, ny=2,
                material=LAW):
    """The block on rollers with its top as the contact candidates; ``crown`` [m] lowers the top
    parabolically towards x = LX (partial contact)."""
    mesh = rect_mesh(kind, nx, ny, LX, LY)
    X = mesh.nodes
    left, bottom, top, right = nodes_at(X, 0, 0.0), nodes_at(X, 1, 0.0), nodes_at(X, 1, LY), nodes_at(X, 0, LX)
    if crown:
        X = X.copy()
        X[:, 1] -= crown * (X[:, 0] / LX) ** 2 * (X[:, 1] / LY)
        mesh = replace(mesh, nodes=X)
    mesh = replace(mesh, node_sets={"surface": top, "base": bottom, "symmetry": left, "right": right})
    mesh = with_sensors(mesh, {"top": (0.0, LY), "corner": (LX, LY), "centre": (0.5 * LX, 0.5 * LY)})
    fixed = np.unique(np.concatenate([2 * left, 2 * bottom + 1]))
    return FEModel(mesh=mesh, material=material, thickness=T, formulation="standard", fixed=fixed,
                   surface=top, h0=float(X[top, 1].max()), control=control,
                   amp_time=np.asarray(amp[0], dtype=float), amp_value=np.asarray(amp[1], dtype=float),
                   duration=duration, sensors=dict(mesh.sensors))


_REF_CACHE: dict = {}


def reference(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(l1, l2) of the rate-equation reference at the times t [s] (l1 loaded, l2 lateral)."""
    key = tuple(np.round(t, 12))
    if key not in _REF_CACHE:
        out = Reference(LAW, -P0).history(np.asarray(t, dtype=float))
        _REF_CACHE[key] = (out[:, 0], out[:, 1])
    return _REF_CACHE[key]


def fixed_steps(h: float) -> Procedure:
    """Every increment h [s] (CETOL off): the step lands on 1, 6, 7 s and the frames on the way."""
    return Procedure(initial_increment=f"{h!r} s", max_increment=f"{h!r} s", min_increment="1e-6 s", cetol=1e9,
                     tolerance=1e-10)


def rel_err(fe, ref):
    return float(np.abs(fe - ref).max() / np.abs(ref).max())


# ----------------------------------------------------------------------------------------------
# Force control, creep and recovery against the ODE reference
# ----------------------------------------------------------------------------------------------


@pytest.mark.parametrize("kind", ["CPE8", "CPE6"])
def test_force_controlled_creep_and_recovery_matches_the_rate_equations(kind):
    model = block_model(kind)
    procedure = Procedure(initial_increment="0.01 s", max_increment="0.02 s", min_increment="1e-6 s", cetol=2e-5,
                          tolerance=1e-10)
    out = run_fe(model, procedure, FRAMES)
    hist, frames = out.history, out.frames
    t = hist.t
    l1, l2 = reference(t)
    u2_ref = (l1 - 1.0) * LY
    F_t = np.interp(t, SEED_T, SEED_F)
    # CETOL (not max_increment) shaped the grid somewhere: the increments are not uniform
    dts = np.diff(t)
    assert dts.min() < 0.5 * dts.max() and out.increments == len(t) - 1
    # plate U2 and the strain at three nodes (surface corner points and the centre)
    assert rel_err(hist.plate_U2, u2_ref) <= 1e-4, rel_err(hist.plate_U2, u2_ref)
    for name in ("top", "corner", "centre"):
        assert rel_err(hist.sensors[name]["LE22"], np.log(l1)) <= 1e-4, name
    # the history is the seed's: creep during the hold, recovery after the release
    i1, i6, i7, i17 = (int(np.argmin(np.abs(t - x))) for x in (1.0, 6.0, 7.0, 17.0))
    assert hist.plate_U2[i6] < 1.03 * hist.plate_U2[i1] < 0.0            # > 3 % creep from 1 to 6 s
    assert -0.25 < np.log(l1[i6]) < -0.10                              # 10-25 % strain
    assert abs(hist.plate_U2[i7]) < 0.25 * abs(hist.plate_U2[i6])        # fast recovery at release
    assert 0.0 < abs(hist.plate_U2[i17]) < 0.2 * abs(hist.plate_U2[i7])  # slow terms still creep back
    # force control: RF2 = F while the plate pushes
    loaded = F_t > 0
    assert np.all(hist.plate_control[loaded] == 0)
    np.testing.assert_allclose(hist.plate_RF2[loaded], F_t[loaded], rtol=1e-8, atol=1e-10 * F0)
    # every top node in contact, the same nominal pressure on each, the state homogeneous
    top = model.surface
    for fr in frames:
        k = int(np.argmin(np.abs(t - fr.t)))
        if fr.t <= 6.0 + 1e-9:
            np.testing.assert_allclose(fr.CPRESS[top], P0 * min(fr.t, 1.0), rtol=1e-7)
            assert hist.contact_half_width[k] == pytest.approx(l2[k] * LX, rel=1e-4)
        np.testing.assert_allclose(fr.LE[:, 1], np.log(l1[k]), rtol=1e-4, atol=1e-7)
        right = model.mesh.node_sets["right"]
        np.testing.assert_allclose(fr.u[right, 0], (l2[k] - 1.0) * LX, rtol=1e-4, atol=1e-4 * abs(l2[k] - 1) * LX + 1e-15)
    # release: after 7 s zero force, the plate on the top surface (U2 of the top nodes)
    released = t >= 7.0 - 1e-12
    assert np.all(hist.plate_control[released] == RELEASED)
    assert np.all(hist.plate_RF2[released] == 0.0)
    np.testing.assert_allclose(hist.plate_U2[released], hist.sensors["top"]["U2"][released], rtol=0, atol=1e-12 * LY)
    np.testing.assert_allclose(hist.plate_U2[released], hist.sensors["corner"]["U2"][released], rtol=0,
                               atol=1e-9 * LY)
    for fr in frames:
        if fr.t > 7.0:
            assert np.abs(fr.COPEN[top]).max() <= 1e-9 * LY


def test_time_convergence_order_two():
    """Fixed increments h = 0.1, 0.05, 0.025 s: the error at common times falls as h^2."""
    hs = (0.1, 0.05, 0.025)
    t_check = np.round(np.arange(0.0, 17.0 + 1e-9, 0.1), 10)
    l1, _ = reference(t_check)
    u2_ref = (l1 - 1.0) * LY
    errs = []
    for h in hs:
        hist = run_fe(block_model("CPE8"), fixed_steps(h), []).history
        idx = np.searchsorted(hist.t, t_check - 1e-9)
        np.testing.assert_allclose(hist.t[idx], t_check, atol=1e-9)
        errs.append(np.abs(hist.plate_U2[idx] - u2_ref).max() / np.abs(u2_ref).max())
    orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    # measured: errors 4.06e-5, 1.01e-5, 2.54e-6; orders 2.00, 2.00
    assert np.all(np.abs(orders - 2.0) < 0.1), (errs, orders)
    assert errs[0] < 1e-4


# ----------------------------------------------------------------------------------------------
# Displacement control against the same reference
# ----------------------------------------------------------------------------------------------


def test_displacement_control_reproduces_the_force():
    h = 0.05
    force_run = run_fe(block_model("CPE8"), fixed_steps(h), []).history
    disp = block_model("CPE8", control="displacement", amp=(force_run.t, force_run.plate_U2))
    hist = run_fe(disp, fixed_steps(h), []).history
    np.testing.assert_allclose(hist.t, force_run.t, atol=1e-12)
    assert np.all(hist.plate_control == 1)
    F_t = np.interp(hist.t, SEED_T, SEED_F)
    # the prescribed U2 gives back the force (same time grid: the same discrete problem)
    np.testing.assert_allclose(hist.plate_RF2, F_t, rtol=0, atol=1e-7 * F0)
    # the plate row d - d(t) = 0 is met to the Newton tolerance only (measured: 3.8e-12 m, 3e-8
    # relative): the residual norm counts that row in metres beside the forces in newtons
    np.testing.assert_allclose(hist.plate_U2, force_run.plate_U2, rtol=0, atol=1e-7 * np.abs(force_run.plate_U2).max())
    # and the strain of the reference
    l1, _ = reference(hist.t)
    assert rel_err(hist.sensors["centre"]["LE22"], np.log(l1)) <= 2e-5


def test_displacement_control_lifted_clear_holds_no_node():
    """A displacement-controlled plate pulled back faster than the skin recovers: once clear, no
    node is held, no contact force acts, and each increment converges as the free creep it is
    (at most 2 Newton iterations: no node pinned to the plate and released again)."""
    h = 0.05
    u_peak = -0.1 * LY
    amp = (np.array([0.0, 1.0, 6.0, 6.5, 17.0]), np.array([0.0, u_peak, u_peak, 0.0, 0.0]))
    model = block_model("CPE8", control="displacement", amp=amp)
    seen = []

    def check(inc):
        state, rec = inc.state, inc.record
        if state.t > 6.5 + 1e-9:
            top = model.surface
            gap = model.h0 + state.d - (model.mesh.nodes[top, 1] + state.u[2 * top + 1])
            seen.append((rec.iterations, int(state.active.sum()), float(gap.min())))

    run_procedure(Solver(model, fixed_steps(h)), [], on_increment=check)
    its, held, gaps = map(np.array, zip(*seen))
    assert len(seen) > 100 and np.all(gaps > 0.0)  # the skin never catches up with the plate
    assert np.all(held == 0)
    assert its.max() <= 2


# ----------------------------------------------------------------------------------------------
# Contact invariants with partial contact
# ----------------------------------------------------------------------------------------------


def test_partial_contact_invariants_at_every_increment():
    """A crowned top (0.15 LY lower at x = LX): the contact grows by creep during the hold.
    At every converged increment: inactive nodes penetrate by <= GAP_TOL, active ones sit on the
    plate, their reactions are >= 0 and sum to F."""
    model = block_model("CPE8", crown=0.15 * LY, nx=8, ny=2, amp=(SEED_T, 0.4 * SEED_F))
    surf = model.surface
    seen = {"n": 0, "active": [], "worst_pen": 0.0}

    def check(inc):
        state, f, mode = inc.state, inc.f_int, inc.mode
        y = model.mesh.nodes[surf, 1] + state.u[2 * surf + 1]
        gap = model.h0 + state.d - y
        lam = -f[2 * surf + 1]
        act = state.active
        seen["worst_pen"] = max(seen["worst_pen"], float(-gap[~act].min(initial=0.0)))
        assert np.all(gap[~act] >= -GAP_TOL)
        if mode != RELEASED and state.t > 0:
            assert np.abs(gap[act]).max() <= 1e-12 * LY
            assert lam[act].min() >= -1e-9 * F0
            assert lam[act].sum() == pytest.approx(model.plate_target(state.t), rel=1e-8)
            seen["active"].append((state.t, int(act.sum())))
        seen["n"] += 1

    procedure = Procedure(initial_increment="0.05 s", max_increment="0.25 s", tolerance=1e-10)
    run_procedure(Solver(model, procedure), FRAMES, on_increment=check)
    n_act = dict(seen["active"])
    t_act = np.array(sorted(n_act))
    counts = np.array([n_act[x] for x in t_act])
    # partial contact, growing with the load and by creep during the hold
    assert 1 < counts.max() < len(surf)
    c1 = counts[np.argmin(np.abs(t_act - 1.0))]
    c6 = counts[np.argmin(np.abs(t_act - 6.0))]
    assert counts[0] < c1 < c6
    assert seen["n"] > 20


# ----------------------------------------------------------------------------------------------
# Refusal of a Drucker-unstable material
# ----------------------------------------------------------------------------------------------

MATERIAL_FILE = """
name = "{name}"
title = "test material"
grade = "substitute"
source = "written by test_fe_procedure.py"

[hyperelastic]
model = "ogden"
mu = {mu}
alpha = {alpha}
nu = 0.45

[viscoelastic]
moduli = "long_term"
g = [0.1]
tau = ["0.5 s"]
"""


def test_drucker_unstable_material_is_refused(tmp_path):
    unstable = tmp_path / "unstable_ogden.toml"
    # mu0 = 0.4 MPa > 0 (a valid Ogden), but the alpha = 8 term with mu < 0 softens: unstable
    # from about -6 % equibiaxial compression (drucker_stability)
    unstable.write_text(MATERIAL_FILE.format(name="unstable_ogden", mu='["1.0 MPa", "-0.6 MPa"]', alpha="[2.0, 8.0]"))
    stable = tmp_path / "stable_ogden.toml"
    stable.write_text(MATERIAL_FILE.format(name="stable_ogden", mu='["1.0 MPa", "0.06 MPa"]', alpha="[2.0, 5.0]"))
    assert load_material(unstable).instantaneous.mu0 > 0  # the file itself is well-formed
    mesh = block_model("CPE8").mesh
    ok = build_fe_model(parse_case({"engine": "fe", "material": {"name": str(stable)}}), mesh=mesh)
    assert ok.material.n_terms == 1
    case = parse_case({"engine": "fe", "material": {"name": str(unstable)}})
    with pytest.raises(CaseError) as err:
        build_fe_model(case, mesh=mesh)
    assert err.value.field == "material.name"
    assert err.value.value == str(unstable)
    assert "Drucker" in str(err.value)
    # the whole run refuses it too, before any increment
    with pytest.raises(CaseError) as err2:
        run(case)
    assert err2.value.field == "material.name"


def test_newton_failure_names_the_time_the_increment_and_the_worst_place():
    """A Newton failure at the minimum increment stops with a diagnosis and keeps the last state."""
    case = parse_case({"engine": "fe", "name": "fail",
                       "geometry": {"refinement": 0.5, "n_through": 2},
                       "procedure": {"duration": "2 s", "max_iterations": 2, "min_increment": "0.05 s",
                                     "initial_increment": "0.05 s", "max_increment": "0.05 s"},
                       "plate": {"time": ["0 s", "1 s", "2 s"], "force": ["0 N", "60 N", "60 N"]}})
    with pytest.raises(SimulationError) as ei:
        run(case)
    msg = str(ei.value)
    assert "Newton failed at t =" in msg and "minimum increment" in msg
    assert "worst: node" in msg and "element" in msg
    partial = ei.value.partial
    assert partial is not None and partial.history.t[-1] < 2.0


def test_the_engine_hands_over_the_run_up_to_the_last_converged_increment_on_failure():
    """fingersim.engine.fe.run on the failing case above: SimulationError with the time of the
    failed increment and, as ``partial``, the FEOutput of the converged increments (status
    "failed", the message, the statistics), the same shape as a finished run's output."""
    case = parse_case({"engine": "fe", "name": "fail",
                       "geometry": {"refinement": 0.5, "n_through": 2},
                       "procedure": {"duration": "2 s", "max_iterations": 2, "min_increment": "0.05 s",
                                     "initial_increment": "0.05 s", "max_increment": "0.05 s"},
                       "plate": {"time": ["0 s", "1 s", "2 s"], "force": ["0 N", "60 N", "60 N"]}})
    model = build_fe_model(case)
    with pytest.raises(SimulationError) as ei:
        run_fe(model, case.procedure, [0.0, 1.0, 2.0])
    err = ei.value
    out = err.partial
    assert isinstance(out, FEOutput)
    assert out.status == "failed" and out.message == str(err)
    h = out.history
    assert h.t[0] == 0.0 and h.n == out.increments + 1 >= 2  # t = 0 and the converged increments
    assert h.t[-1] < err.time <= h.t[-1] + 0.05 + 1e-12  # failed on the increment after the last row
    assert np.all(np.diff(h.plate_RF2) > 0) and h.plate_RF2[-1] == pytest.approx(60.0 * h.t[-1], rel=1e-6)
    assert [fr.t for fr in out.frames] == [0.0]  # the frame at 1 s was not reached
    assert out.n_dof == model.mesh.n_dof and out.newton_iterations == int(h.newton_iterations.sum())
    assert out.factorizations >= 1 and 0.0 < out.assembly_time < out.wall_time


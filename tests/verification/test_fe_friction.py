"""Frictional contact of the FE skin with rigid indenters, against references that do not come
from the frictional code itself.

* mu = 0 on a flat is the frictionless plate to round-off: a different solver (the plate's
  constraint rows and active set) on the same discrete problem. The dual-weighted gap of a flat
  is the nodal gap exactly (``engine/fe/mortar.py``), so the two discrete problems are the same.
* Gross slip of a block under a flat: |RF1| = mu RF2 to the solver tolerance, and in steady
  sliding the drive's work goes into friction (an elastic block stores nothing more).
* A pressure-dependent coefficient: in gross slip under a uniform pressure, RF1 = mu(p) RF2.
* Mirror symmetry: a cylinder slid to the left is the slide to the right mirrored.
* Under a held tangential displacement the stuck block's RF1 relaxes as the Prony shear modulus:
  for an incompressible linear viscoelastic body under displacement and zero-traction
  conditions the displacement field does not depend on the shear modulus, so every force scales
  with G(t) (the correspondence principle); a ramp of duration t_r gives the convolution
  ``R(t) / R_el = (1/t_r) int_ramp G(t - s) / G0 ds``, in closed form for a Prony series.
* Semi-smooth Newton converges quadratically once the states are settled (observed order).
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from fingersim.case import parse_case
from fingersim.engine.fe import run
from fingersim.engine.fe.frictional import FrictionalSolver
from fingersim.engine.fe.friction import SLIP, STICK
from fingersim.engine.fe.procedure import run_frictional_procedure
from fingersim.model.fe.build import build_fe_model

COARSE = {"contact_size": "0.5 mm", "n_through": 3}
ROUND_OFF = 1e-10  # [-] relative, two solvers of one discrete problem at tolerance 1e-12

ELASTIC = """name = "test_elastic"
title = "near-incompressible neo-Hookean test material"
grade = "substitute"
source = "a test material"
[hyperelastic]
model = "ogden"
mu = ["0.1 MPa"]
alpha = [2.0]
nu = {nu}
"""
VISCOUS = ELASTIC + """[viscoelastic]
moduli = "instantaneous"
g = [0.3, 0.2]
k = [0.0, 0.0]
tau = ["0.1 s", "0.5 s"]
"""


@pytest.fixture(scope="module")
def materials(tmp_path_factory):
    d = tmp_path_factory.mktemp("materials")
    (d / "elastic.toml").write_text(ELASTIC.format(nu=0.45))
    (d / "viscous.toml").write_text(VISCOUS.format(nu=0.4999))
    return {"elastic": str(d / "elastic.toml"), "viscous": str(d / "viscous.toml")}


def block(material: str, indenter: dict, duration: float, *, width="6 mm", height="3 mm", size="0.5 mm",
          tolerance=1e-10, max_increment="0.1 s", initial="0.05 s"):
    return parse_case({"engine": "fe", "name": "block_slide",
                       "geometry": {"variant": "block", "block_width": width, "block_height": height,
                                    "element_size": size},
                       "material": {"name": material, "formulation": "fbar"}, "indenter": indenter,
                       "procedure": {"duration": f"{duration} s", "initial_increment": initial,
                                     "max_increment": max_increment, "tolerance": tolerance}})


def simulate(case):
    return run(build_fe_model(case), case.procedure, [case.procedure.duration])


# ---- mu = 0 is the frictionless plate ---------------------------------------------------------

@pytest.mark.parametrize("control", ["force", "displacement"])
def test_a_frictionless_flat_indenter_is_the_plate(control):
    """The half fingertip (Prony silicone, F-bar) pressed, released and recovering: the flat
    indenter with mu = 0 and the plate agree to round-off in every history."""
    if control == "force":
        table = {"control": "force", "time": ["0 s", "1 s", "1.5 s", "2 s", "3 s"],
                 "force": ["0 N", "4 N", "4 N", "0 N", "0 N"]}
    else:
        table = {"control": "displacement", "time": ["0 s", "0.5 s", "1 s"],
                 "displacement": ["0 m", "-0.3 mm", "-0.5 mm"]}
    common = {"engine": "fe", "geometry": COARSE, "material": {"name": "gls40_silicone", "formulation": "fbar"},
              "procedure": {"duration": f"{float(table['time'][-1].split()[0])} s", "tolerance": 1e-12,
                            "initial_increment": "0.1 s", "max_increment": "0.25 s"}}
    plate = parse_case({**common, "plate": {**table, **({"force": None} if control != "force" else {})}})
    flat = parse_case({**common, "indenter": {"shape": "flat", "mu": 0.0, "normal": table}})
    P, F = simulate(plate), simulate(flat)
    hp, hf = P.history, F.history
    assert F.increments == P.increments and np.abs(hf.t - hp.t).max() <= 1e-12

    def rel(a, b):
        return float(np.abs(a - b).max() / max(np.abs(b).max(), 1e-300))

    assert rel(hf.plate_RF2, hp.plate_RF2) <= ROUND_OFF
    assert rel(hf.contact.scalars["U2"], hp.plate_U2) <= ROUND_OFF
    for sensor in ("surface", "above_bone"):
        for q in ("U2", "LE22"):
            assert rel(hf.sensors[sensor][q], hp.sensors[sensor][q]) <= ROUND_OFF, (sensor, q)
    assert np.abs(hf.contact.scalars["RF1"]).max() <= 1e-12 * hp.plate_RF2.max()
    assert rel(F.frames[-1].u, P.frames[-1].u) <= ROUND_OFF
    assert hp.plate_RF2.max() > 1.0  # a real press


# ---- gross slip ---------------------------------------------------------------------------------

def slide_on_flat(material, mu, *, n=1.0, p0=None, slide="1.2 mm", width="6 mm"):
    ind = {"shape": "flat", "mu": mu, "n": n,
           "normal": {"control": "force", "time": ["0 s", "1 s", "3 s"], "force": ["0 N", "2 N", "2 N"]},
           "tangential": {"control": "displacement", "time": ["0 s", "1 s", "3 s"],
                          "displacement": ["0 m", "0 m", slide]}}
    if p0 is not None:
        ind["p0"] = p0
    return simulate(block(material, ind, 3.0, width=width, max_increment="0.1 s"))


def test_a_block_in_gross_slip_under_a_flat_has_RF1_equal_to_mu_RF2(materials):
    mu = 0.4
    out = slide_on_flat(materials["elastic"], mu)
    c = out.history.contact.scalars
    t = out.history.t
    sliding = (c["stick_ratio"] == 0.0) & (c["contact_width"] > 0.0)
    assert sliding.sum() >= 5 and t[sliding].min() < 2.5  # gross slip reached and held
    N, Q = c["normal_force"], c["RF1"]
    assert np.all(np.abs(N[t >= 1.0] - 2.0) <= 1e-9)  # the normal force is held
    # friction on the skin opposes its slip relative to the object: the drive pulls along +x
    assert np.all(Q[sliding] > 0.0)
    assert np.abs(Q[sliding] - mu * N[sliding]).max() <= 1e-8 * 2.0
    # before gross slip the force was below the cone and some node stuck
    pre = (t > 1.0) & ~sliding
    assert pre.any() and np.all(np.abs(Q[pre]) < mu * N[pre] * (1 + 1e-9))
    # steady sliding of an elastic block: the drive's work increment is the friction dissipation's
    idx = np.flatnonzero(sliding)
    a, b = idx[len(idx) // 2], idx[-1]
    dW = c["external_work"][b] - c["external_work"][a]
    dD = c["friction_dissipation"][b] - c["friction_dissipation"][a]
    assert dW > 0 and abs(dD - dW) <= 1e-6 * dW, (dW, dD)
    assert dW == pytest.approx(mu * 2.0 * (c["U1"][b] - c["U1"][a]), rel=1e-6)


def test_a_pressure_dependent_coefficient_in_gross_slip(materials):
    """mu = mu0 (p/p0)^(n-1): on a block as wide as the flat the pressure is not uniform (the
    corners), so RF1 is the integral of mu(p) p over the contact; with the block's own pressure
    field from CPRESS, RF1 = sum_j mu0 (p_j/p0)^(n-1) p_j A_j to the solver tolerance, and it
    differs from mu0 RF2 (the law is really used)."""
    mu0, n, p0 = 0.5, 0.8, 20e3
    out = slide_on_flat(materials["elastic"], mu0, n=n, p0="20 kPa")
    h = out.history.contact
    c = h.scalars
    last = -1
    assert c["stick_ratio"][last] == 0.0
    p = h.fields["CPRESS"][last]
    # the nodes' reference areas from the weights: A_j = lam_N,j / p_j, and sum lam_N = RF2
    closed = h.fields["CSTATUS"][last] == SLIP
    model = build_fe_model(block(materials["elastic"], {"shape": "flat"}, 1.0))
    solver = FrictionalSolver(model, block(materials["elastic"], {"shape": "flat"}, 1.0).procedure)
    order = np.searchsorted(solver.contact.nodes, h.nodes)
    A = solver.area[order]
    assert (p * A).sum() == pytest.approx(c["normal_force"][last], rel=1e-9)
    pc, Ac = p[closed], A[closed]
    expected = float(np.sum(mu0 * (pc / p0) ** (n - 1.0) * pc * Ac))
    assert abs(c["RF1"][last] - expected) <= 1e-8 * c["normal_force"][last]
    assert abs(c["RF1"][last] - mu0 * c["normal_force"][last]) > 1e-3 * c["normal_force"][last]


# ---- mirror symmetry ----------------------------------------------------------------------------

def test_sliding_left_mirrors_sliding_right(materials):
    def case(direction):
        ind = {"shape": "cylinder", "radius": "10 mm", "mu": 0.3,
               "normal": {"control": "force", "time": ["0 s", "1 s", "2 s"], "force": ["0 N", "1 N", "1 N"]},
               "tangential": {"control": "displacement", "time": ["0 s", "1 s", "2 s"],
                              "displacement": ["0 m", "0 m", f"{direction * 0.1} mm"]}}
        return simulate(block(materials["elastic"], ind, 2.0, width="8 mm", height="4 mm", max_increment="0.1 s"))

    right, left = case(+1), case(-1)
    r, l_ = right.history.contact, left.history.contact
    assert np.array_equal(right.history.t, left.history.t)
    assert np.abs(r.scalars["RF1"] + l_.scalars["RF1"]).max() <= 1e-9 * np.abs(r.scalars["RF1"]).max()
    assert np.abs(r.scalars["RF2"] - l_.scalars["RF2"]).max() <= 1e-9 * np.abs(r.scalars["RF2"]).max()
    # the surface nodes mirrored about the block's centre line x = 4 mm
    xr = r.x
    mirror = np.array([int(np.argmin(np.abs(xr - (8e-3 - x)) + 10 * np.abs(r.y - y))) for x, y in zip(xr, r.y)])
    assert np.allclose(xr[mirror], 8e-3 - xr, atol=1e-12)
    pr, pl = r.fields["CPRESS"][-1], l_.fields["CPRESS"][-1]
    assert np.abs(pl[mirror] - pr).max() <= 1e-8 * pr.max()
    sr, sl = r.fields["CSHEAR"][-1], l_.fields["CSHEAR"][-1]
    assert np.abs(sl[mirror] + sr).max() <= 1e-8 * np.abs(sr).max()
    assert np.array_equal(l_.fields["CSTATUS"][-1][mirror], r.fields["CSTATUS"][-1])
    assert (r.fields["CSTATUS"][-1] == STICK).any() and (r.fields["CSTATUS"][-1] == SLIP).any()  # partial slip


# ---- viscous relaxation under a held tangential displacement -----------------------------------

def test_a_held_tangential_displacement_relaxes_with_the_prony_shear_modulus(materials):
    """A stuck block (mu = 10), pressed by 1 um, sheared by 0.1 um over [0.2, 0.25] s and held:
    RF1(t) / RF1(0.25 s) is the closed-form ramp convolution of G(t)/G0 (module docstring).
    The residual differences are the compressibility, G/K = 3 (1 - 2 nu) / (2 (1 + nu)) = 1e-4,
    and the finite strain, 3e-4: measured 1.1e-4."""
    t1, tr, T = 0.2, 0.05, 2.0
    ind = {"shape": "flat", "mu": 10.0,
           "normal": {"control": "displacement", "time": ["0 s", "0.1 s", f"{T} s"],
                      "displacement": ["0 m", "-1 um", "-1 um"]},
           "tangential": {"control": "displacement", "time": ["0 s", f"{t1} s", f"{t1 + tr} s", f"{T} s"],
                          "displacement": ["0 m", "0 m", "0.1 um", "0.1 um"]}}
    out = simulate(block(materials["viscous"], ind, T, max_increment="0.02 s", initial="0.01 s"))
    h = out.history
    t, RF1 = h.t, h.contact.scalars["RF1"]
    assert np.all(h.contact.fields["CSTATUS"][t > 0.1] == STICK)
    g, tau = np.array([0.3, 0.2]), np.array([0.1, 0.5])

    def response(times):
        a = np.clip(np.asarray(times)[:, None] - t1, 0.0, None)
        b = np.clip(np.asarray(times)[:, None] - t1 - tr, 0.0, None)
        return ((1.0 - g.sum()) * (a - b)[:, 0] + (g * tau * (np.exp(-b / tau) - np.exp(-a / tau))).sum(axis=1)) / tr

    k = int(np.argmin(np.abs(t - (t1 + tr))))
    sel = t >= t[k]
    ratio = RF1[sel] / RF1[k]
    ref = response(t[sel]) / response(t[k:k + 1])[0]
    assert ref[-1] < 0.6  # a strong relaxation: the check has something to see
    assert np.abs(ratio - ref).max() <= 1e-3
    assert np.abs(RF1[t < t1]).max() <= 1e-9 * RF1[k]  # the symmetric press pulls nowhere


# ---- Newton converges quadratically ------------------------------------------------------------

def test_semi_smooth_newton_converges_quadratically(materials):
    """The observed order log(r_k+1 / r_k) / log(r_k / r_k-1) of the last Newton steps of every
    increment that took three or more, above round-off: >= 1.8 in the median, and every
    increment within max_iterations."""
    ind = {"shape": "cylinder", "radius": "10 mm", "mu": 0.5,
           "normal": {"control": "force", "time": ["0 s", "1 s", "2 s"], "force": ["0 N", "1 N", "1 N"]},
           "tangential": {"control": "force", "time": ["0 s", "1 s", "2 s"], "force": ["0 N", "0 N", "0.4 N"]}}
    case = block(materials["elastic"], ind, 2.0, width="8 mm", height="4 mm", tolerance=1e-12)
    solver = FrictionalSolver(build_fe_model(case), case.procedure)
    orders, iterations = [], []

    def watch(inc):
        r = solver.trace.norms if inc.state.t > 0 else []
        iterations.append(inc.record.iterations)
        r = [x for x in r if x > 1e-13]
        if len(r) >= 3:
            orders.append(math.log(r[-1] / r[-2]) / math.log(r[-2] / r[-3]))

    run_frictional_procedure(solver, [2.0], on_increment=watch)
    assert len(orders) >= 10
    assert float(np.median(orders)) >= 1.8, orders
    assert max(iterations) < case.procedure.max_iterations


# ---- the work balance ---------------------------------------------------------------------------

def work_balance_error(material, dt: float) -> float:
    """The largest |work_balance| over a press and drag of an elastic block (standard
    formulation), relative to the drive's final work, at increments ``dt`` [s]."""
    ind = {"shape": "cylinder", "radius": "10 mm", "mu": 0.3,
           "normal": {"control": "force", "time": ["0 s", "1 s", "2 s"], "force": ["0 N", "1 N", "1 N"]},
           "tangential": {"control": "displacement", "time": ["0 s", "1 s", "2 s"],
                          "displacement": ["0 m", "0 m", "0.4 mm"]}}
    case = block(material, ind, 2.0, width="8 mm", height="4 mm", tolerance=1e-12, max_increment=f"{dt} s",
                 initial=f"{dt} s").replace({"material.formulation": "standard"})
    c = simulate(case).history.contact.scalars
    assert c["stick_ratio"][-1] == 0.0 and c["friction_dissipation"][-1] > 0.2 * c["external_work"][-1]
    return float(np.abs(c["work_balance"]).max() / c["external_work"][-1])


def test_the_work_balance_closes_at_second_order_in_the_increment(materials):
    """An elastic block pressed by a cylinder and dragged from stick through partial slip into
    gross slip: the drive's work = the strain energy + the friction dissipation. The discrete
    solution gives the states at the increments' ends only, so the path integrals (the drive's
    work and the friction work, both by the trapezoidal rule) close the balance to the rule's
    second order: the largest |work_balance| over the run, relative to the final work, falls by
    about 4 per halving of the increment (measured 5.3e-4, 1.8e-4, 4.2e-5, 1.0e-5, 1.3e-6 at 0.05,
    0.025, 0.0125, 0.00625, 0.003125 s). The standard formulation: the F-bar internal force is not the
    gradient of the strain energy of F-bar (its stress is F-bar's, its virtual strain is F's), so
    with F-bar the balance keeps a residue of ~8e-5 of the work that no increment removes."""
    errors = [work_balance_error(materials["elastic"], dt) for dt in (0.025, 0.0125, 0.00625)]
    orders = [math.log2(a / b) for a, b in zip(errors, errors[1:])]
    assert min(orders) >= 1.7, (errors, orders)
    assert errors[-1] <= 2e-5, errors


@pytest.mark.validate
def test_the_work_balance_closes_to_1e_6(materials):
    """The same run at 0.0015 s increments (1334 of them): the balance to 1e-6 of the work
    (measured 1.3e-6 at 0.0025 s and 1.0e-6 at 0.002 s, where the nodes that close or open within
    an increment, whose force and gap the trapezoidal rule pairs across the change, leave a
    first-order remainder)."""
    assert work_balance_error(materials["elastic"], 0.0015) <= 1e-6


# ---- ironing --------------------------------------------------------------------------------

def test_ironing_a_block_is_steady_at_coulomb_and_converges_without_chattering(materials):
    """A cylinder pressed 0.1 mm into an elastic block (displacement control) and slid 6 mm
    across it. In steady sliding the stored energy is constant, so the drive's work goes into
    friction: RF1 ΔU1 = mu sum lam_N |slip|, and with the skin under the contact stationary in the
    cylinder's frame on average, RF1/RF2 = mu (the reference, to 2 %). The ripple is the contact
    moving over the nodes (measured 1.8 % of mu peak to peak at 0.5 mm elements). No increment is
    cut back (no chattering), and Newton takes at most 4 iterations on average (measured 2.7)."""
    mu = 0.3
    ind = {"shape": "cylinder", "radius": "10 mm", "mu": mu,
           "normal": {"control": "displacement", "time": ["0 s", "1 s", "4 s"],
                      "displacement": ["0 m", "-0.1 mm", "-0.1 mm"]},
           "tangential": {"control": "displacement", "time": ["0 s", "1 s", "4 s"],
                          "displacement": ["0 m", "0 m", "6 mm"]}}
    out = simulate(block(materials["elastic"], ind, 4.0, width="16 mm", height="4 mm", max_increment="0.05 s",
                         initial="0.05 s"))
    h = out.history
    c = h.contact.scalars
    steady = (h.t > 2.0) & (h.t < 3.5)  # from 1.5 mm of slide to 1.5 mm before the block's edge
    ratio = c["RF1"][steady] / c["normal_force"][steady]
    assert np.all(c["stick_ratio"][steady] == 0.0)
    assert abs(ratio.mean() / mu - 1.0) <= 0.02, ratio.mean()
    assert np.ptp(ratio) <= 0.05 * mu, np.ptp(ratio)
    assert h.cutbacks.sum() == 0
    assert h.newton_iterations[1:].mean() <= 4.0
    dW = np.diff(c["external_work"])[steady[1:]]
    dD = np.diff(c["friction_dissipation"])[steady[1:]]
    assert abs(dD.sum() / dW.sum() - 1.0) <= 0.01  # steady: the drive's work is dissipated


# ---- an object on either side -------------------------------------------------------------------

def test_an_object_below_a_mirrored_block_is_the_object_above_mirrored(materials):
    """The block mirrored about y = 0 (its skin facing -y) pressed and dragged by the object from
    below (side = "below") is the original pressed from above, mirrored: the same RF1, the
    opposite RF2 and U2, the same pressing force, contact pressures, shears (positive towards +x
    in both) and states at every node."""
    from dataclasses import replace as dc_replace

    from fingersim.engine.fe import run as run_engine

    def case(side):
        ind = {"shape": "cylinder", "radius": "10 mm", "mu": 0.3, "side": side,
               "normal": {"control": "force", "time": ["0 s", "1 s", "2 s"], "force": ["0 N", "1 N", "1 N"]},
               "tangential": {"control": "displacement", "time": ["0 s", "1 s", "2 s"],
                              "displacement": ["0 m", "0 m", "0.1 mm"]}}
        return block(materials["elastic"], ind, 2.0, width="8 mm", height="4 mm", max_increment="0.1 s")

    above = case("above")
    mesh = build_fe_model(above).mesh
    nodes = mesh.nodes * np.array([1.0, -1.0])
    elems = mesh.elements[:, [0, 3, 2, 1, 7, 6, 5, 4]]  # counter-clockwise again (CPE8)
    mirrored = dc_replace(mesh, nodes=nodes, elements=elems)
    below = case("below")
    a = run_engine(build_fe_model(above), above.procedure, [2.0]).history
    b = run_engine(build_fe_model(below, mesh=mirrored), below.procedure, [2.0]).history
    ca, cb = a.contact, b.contact
    assert np.array_equal(a.t, b.t)
    scale = float(np.abs(ca.scalars["RF2"]).max())
    assert np.abs(cb.scalars["RF1"] - ca.scalars["RF1"]).max() <= 1e-9 * scale
    assert np.abs(cb.scalars["RF2"] + ca.scalars["RF2"]).max() <= 1e-9 * scale
    assert np.abs(cb.scalars["U2"] + ca.scalars["U2"]).max() <= 1e-9 * np.abs(ca.scalars["U2"]).max()
    assert np.abs(cb.scalars["normal_force"] - ca.scalars["normal_force"]).max() <= 1e-9 * scale
    ia, ib = np.argsort(ca.nodes), np.argsort(cb.nodes)
    assert np.array_equal(ca.nodes[ia], cb.nodes[ib])
    for k in ("CPRESS", "CSHEAR"):
        fa, fb = ca.fields[k][:, ia], cb.fields[k][:, ib]
        assert np.abs(fa - fb).max() <= 1e-8 * np.abs(ca.fields["CPRESS"]).max(), k
    assert np.array_equal(ca.fields["CSTATUS"][:, ia], cb.fields["CSTATUS"][:, ib])
    assert (ca.fields["CSTATUS"][-1] == SLIP).any() and ca.scalars["RF1"][-1] > 0.0


def test_the_viscous_dissipation_of_a_stuck_press_is_the_prony_branches_closed_form(materials):
    """A stuck block (mu = 10) pressed by U = 1 um over [0, 0.1] s and held to 2 s. Incompressible
    and linear, the body's strain field has one shape (the correspondence principle), so it is a
    1D standard solid: RF2 = K0 (U g_inf + sum_i F_i / (g_i K0)), branch i's force
    F_i(t) = g_i K0 (U / t_r) tau_i (exp(-(t - min(t, t_r)) / tau_i) - exp(-t / tau_i)), and its
    dashpot dissipates F_i^2 / (g_i K0 tau_i). K0 from the FE's RF2 at the end of the ramp; the
    dissipation integrated by quadrature. The FE's viscous_dissipation (the Prony terms' branch
    stresses at every integration point, trapezoidal in time) agrees to 5e-3 (measured 9e-4: the
    compressibility, the finite strain and the time steps); it is 45 % of the drive's work at 2 s,
    the rest stored."""
    from scipy.integrate import quad

    tr, T, U = 0.1, 2.0, 1e-6
    ind = {"shape": "flat", "mu": 10.0,
           "normal": {"control": "displacement", "time": ["0 s", f"{tr} s", f"{T} s"],
                      "displacement": ["0 m", "-1 um", "-1 um"]}}
    out = simulate(block(materials["viscous"], ind, T, max_increment="0.01 s", initial="0.005 s"))
    h = out.history
    c = h.contact.scalars
    g, tau = np.array([0.3, 0.2]), np.array([0.1, 0.5])
    k = int(np.argmin(np.abs(h.t - tr)))
    R_tr = ((1.0 - g.sum()) * tr + np.sum(g * tau * (1.0 - np.exp(-tr / tau)))) / tr
    K0 = abs(c["RF2"][k]) / (U * R_tr)

    def branch(t, i):
        return g[i] * K0 * (U / tr) * tau[i] * (np.exp(-(t - min(t, tr)) / tau[i]) - np.exp(-t / tau[i]))

    def dissipated(t_end):
        return sum(quad(lambda t: branch(t, i) ** 2 / (g[i] * K0 * tau[i]), 0.0, t_end, points=[tr], limit=200)[0]
                   for i in range(2))

    D = c["viscous_dissipation"]
    assert np.all(np.diff(D) >= -1e-30) and D[0] == 0.0
    for t_check in (tr, 0.5, T):
        j = int(np.argmin(np.abs(h.t - t_check)))
        ref = dissipated(h.t[j])
        assert abs(D[j] / ref - 1.0) <= 5e-3, (h.t[j], D[j], ref, D[j] / ref - 1.0)
    assert 0.1 < D[-1] / c["external_work"][-1] < 0.9

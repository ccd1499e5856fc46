r"""Frictional contact against closed forms: 2D Hertz and 2D Cattaneo-Mindlin partial slip.

Problem. An elastic near-incompressible block (neo-Hooke: Ogden N = 1, alpha = 2, shear modulus
G = 1 MPa, nu = 0.499, F-bar) occupying ``|x| <= L``, ``-L <= y <= 0`` with L = 400 a_H, its
bottom fixed, is pressed by a rigid cylinder (R = 10 mm) with the normal force F = 0.03 N on the
slice T = 10 mm, held; then, with the normal force held, the tangential force Q is ramped under
force control to 0.9 mu F (mu = 0.5). Plane strain; loads per unit out-of-plane length are
``P = F / T``, ``Q / T``. The case is posed as a user would: a gmsh mesh file
(:func:`meshes.graded_block`: squares of side h = a_H / 60 over ``|x| <= 1.15 a_H``, growing to
a_H L / 8 far away), ``[[boundary]]`` fixed on ``bottom``, ``[indenter]`` force-controlled on both
axes, run through :func:`fingersim.run`; everything is read off ``history.contact``.

Closed forms (Johnson, Contact Mechanics, 1985: ch. 4, Hertz's line contact of cylinders; ch. 7,
partial slip of cylinders, the 2D Cattaneo-Mindlin problem), for a rigid cylinder on an elastic
half-space, E* = E / (1 - nu^2) = 2 G / (1 - nu)::

    a^2 = 4 P R / (pi E*),   p(x) = p0 sqrt(1 - x^2/a^2),   p0 = 2 P / (pi a)
    c / a = sqrt(1 - Q / (mu P))
    q(x) = mu p0 sqrt(1 - x^2/a^2) - mu p0 (c/a) sqrt(1 - x^2/c^2)     |x| < c   (stick)
    q(x) = mu p(x)                                                     c < |x| < a (slip)

Cattaneo's solution needs the normal and tangential problems uncoupled: Dundurs' |beta| =
(1 - 2 nu) / (2 (1 - nu)) = 0.002 here (rigid indenter), so pressing with friction causes no
shear and Q leaves p unchanged; a/R = 0.0098 and the strain p0/E* = a/(2R) = 0.5 % keep the
linear theory valid.

Why the block is 400 a wide and deep. The closed forms are for a half-space. A finite
incompressible body bonded to a rigid base is squeezed sideways under the press: the surface
under the indenter moves outward and friction locks in a shear the half-space does not have.
Measured at the end of the press (a/30 mesh, 10 increments), max |q| = 0.136, 0.105, 0.059,
0.034, 0.031 mu p0 for L = 12, 25, 50, 100, 400 a (falling as ~L^-0.8 until the discretisation's
own share is reached). On the a/60 mesh with L = 12 a the stick zone is shifted by 0.03-0.08 a
towards the leading edge (+x, the way Q pulls) and the shear profile is off by up to 0.21 mu p0 (its tolerance here
is 0.014-0.045 mu p0); c/a, a half-difference of the two edges, still passes (errors <= 1.3 %).
At L = 50 a: 0.107 mu p0 after the press, a shift <= 0.018 a, shear errors <= 0.081 mu p0. The
grading makes the size almost free (the far field costs a few hundred elements).

Estimators (the node spacing on the surface is Delta = h/2 = a_H/120; a node's CPRESS and
CSHEAR are its multipliers over its reference area, CSTATUS its state):

* contact edges (a): near a square-root edge p^2 is locally linear in x^2 (exactly linear for
  Hertz); on each side the root of the least-squares line p^2(x^2) through the 4 outermost
  closed nodes, a = (x_right - x_left) / 2 (reference positions; the indenter moves under Q).
* stick/slip edges (c): on a slipping node |q| = mu p, on a stuck one |q| < mu p. The deficit
  D = 1 - |q| / (mu p) of the stuck nodes vanishes at the stick edge as a square root; Cattaneo's
  S = D^2 (1 - x^2/a^2) = (c^2 - x^2) / a^2 is linear in x^2, and so is S locally near any
  square-root transition. On each side the root of the least-squares line S(x^2) through the
  stuck nodes of the outer half of the stick zone (|x - x0| >= 1/2 of the outermost stuck node's,
  x0 the contact's centre), c = (c_right - c_left) / 2. Unlike the outermost stuck node (which
  moves node by node: one Delta is 2.6 % of c at Q/(mu P) = 0.9) it is not quantised.

Tolerances, from the closed forms:

* the finite deformation: a - a_H = -0.19 a/R in the Hertz verification (test_fe_hertz.py,
  nu = 0.3), bounded there by 0.3 a/R; the same budget eps_fd = 0.3 a/R here;
* the discretisation of an edge: a node-based contact zone ends between the last closed and the
  first open node, so the midpoint between them is within Delta/2 of the edge; the interpolated
  edge is held to that: ``|a / a_H - 1| <= eps_a = eps_fd + Delta / (2 a_H)``;
* the profile: with P fixed p0 a = 2P/pi, and ``d(p/p0)/d(ln a) = (2 xi^2 - 1)/sqrt(1 - xi^2)``
  (xi = x/a) is at most 1.42 over |xi| <= 0.9, so ``|p - p_H| <= 1.42 eps_a p0`` there (the last
  10 % of the half-width, where the sensitivity diverges, is covered by the edge check);
* corner/mid-side oscillation: a smooth deviation from the curve, sampled at the interleaved
  corner and mid-side nodes, has the same mean on both; a sawtooth separates them. Their mean
  deviations over |x| <= 0.9 a must agree within the discretisation share Delta/(2 a_H) p0;
* c/a within 2 % of sqrt(1 - Q/(mu P)) (the accuracy asked of the model);
* the shear profile: the largest change of the closed form itself when a moves within eps_a and
  c within 2 % (the four corners of that box), over the nodes compared: the stick interior
  |x| <= 0.8 c and the slip zone 1.2 c <= |x| <= 0.9 a (near c the closed form's slope jumps and
  near a it diverges: the edge checks cover them); at the end of the press (Q = 0, c = a) the closed form is
  q = 0 and the same bound applies;
* full slip: in gross slip every node is on the friction cone, so Q = mu P to the solver's
  tolerance; asked: 1 %, with every increment before it below the cone (Q < mu P).

Measured (a/60 mesh, the fast tests, about 15 s on the shared 2-core machine): a/a_H - 1 =
+1.2e-4 (frictionless) and +1.6e-4 (with friction), tolerance 7.1e-3; max |p - p_H| = 3.0e-4 p0
(frictionless) and 1.4e-3 p0 (with friction) over |x| <= 0.9 a, tolerance 1.0e-2; the corner and
mid-side mean deviations +1.0e-4 and +2.5e-5 p0 (rms 1.1e-4, 9.1e-5), tolerance of their
difference 4.2e-3; after the press with friction max |q| = 0.021 mu p0 (tolerance 0.045);
c/a - sqrt(1 - Q/(mu P)) = -0.00, +0.17, +0.03, +0.12 % at Q/(mu P) = 0.25, 0.5, 0.75, 0.9, with
a/a_H - 1 = +1.3e-4, -8.0e-4, -1.2e-3, -1.4e-3 (the contact narrows slightly under Q); max
|q - q_CM| = 0.020, 0.021, 0.006, 0.007 mu p0 (tolerances 0.036, 0.026, 0.018, 0.014); in gross
slip |Q/(mu P) - 1| = 1.7e-5. Mesh convergence (``-m validate``, 60 s): rms over the four
Q/(mu P) of the c/a error 2.00, 0.96, 0.10, 0.10 % on meshes a/15, a/30, a/60, a/120 (largest
2.98, 1.92, 0.17, 0.14 %): observed order 2.2 from a/15 to a/60, then the floor of the closed
form itself (finite deformation, ~0.1 a/R).
"""
from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest

import fingersim as fs
from fingersim.case import parse_case
from fingersim.engine.fe.friction import SLIP, STICK

sys.path.insert(0, str(Path(__file__).parent))
from meshes import graded_block  # noqa: E402

G, NU = 1.0e6, 0.499  # [Pa] shear modulus, [-] Poisson's ratio
R, T = 10e-3, 10e-3  # [m] cylinder radius, out-of-plane slice
F, MU = 0.03, 0.5  # [N] normal force on the slice, [-] friction coefficient
E_STAR = 2.0 * G / (1.0 - NU)  # [Pa] E / (1 - nu^2)
P = F / T  # [N/m]
A_H = math.sqrt(4.0 * P * R / (math.pi * E_STAR))  # [m] Hertz half-width (0.0978 mm)
P0_H = 2.0 * P / (math.pi * A_H)  # [Pa] Hertz peak pressure (19.5 kPa)
RATIOS = (0.25, 0.5, 0.75, 0.9)  # [-] Q / (mu P) where the stick zone is measured
SIZE = 400.0  # [-] block half-width and depth over a_H
DIV = 60  # [-] a_H over the element size under the contact
EPS_FD = 0.3 * A_H / R  # [-] finite-deformation budget of a (test_fe_hertz.py)
C_TOL = 0.02  # [-] relative, c/a against sqrt(1 - Q/(mu P))
SLIP_TOL = 0.01  # [-] relative, Q/(mu P) in gross slip

MATERIAL = """name = "near_incompressible_neo_hooke"
title = "neo-Hookean G = 1 MPa, nu = 0.499"
grade = "substitute"
source = "a verification material: the closed forms need only G and nu"
[hyperelastic]
model = "ogden"
mu = ["1 MPa"]
alpha = [2.0]
nu = 0.499
"""


# ---- the runs ---------------------------------------------------------------------------------

def write_mesh(directory: Path, div: float) -> tuple[str, float]:
    """The graded block for element size a_H / div; returns (its path, its surface node spacing [m])."""
    path = directory / f"block_{div:g}.msh"
    h = A_H / div
    graded_block(path, half_width=SIZE * A_H, depth=SIZE * A_H, h=h, fine_half_width=1.15 * A_H,
                 fine_depth=0.1 * A_H, h_far=SIZE / 8 * A_H)
    return str(path), 0.5 * h


def press_then_pull(mesh_file: str, material: str, mu: float, tangential: dict | None, duration: float,
                    frames: list[float], increment: float = 0.25):
    """Run the block under the cylinder: F ramped over 1 s and held, the tangential axis as given
    (None: held at U1 = 0). Returns the contact history."""
    indenter = {"shape": "cylinder", "radius": f"{R * 1e3:g} mm", "side": "above", "mu": mu,
                "position": ["0 m", "0 m"],
                "normal": {"control": "force", "time": ["0 s", "1 s", "2 s"], "force": ["0 N", f"{F} N", f"{F} N"]}}
    if tangential is not None:
        indenter["tangential"] = tangential
    case = parse_case({
        "engine": "fe", "name": "cattaneo_mindlin",
        "geometry": {"mesh_file": mesh_file, "out_of_plane_thickness": f"{T * 1e3:g} mm"},
        "material": {"name": material, "formulation": "fbar"},
        "boundary": [{"set": "bottom", "kind": "fixed"}],
        "indenter": indenter,
        # the loading is monotone, so the increments only set where the press's growing edge
        # locks in its small shear (0.25 s: four increments of the press, four of the pull)
        "procedure": {"duration": f"{duration} s", "initial_increment": f"{increment} s",
                      "max_increment": f"{increment} s"},
        "output": {"frames": [f"{t} s" for t in frames]},
    })
    return fs.run(case).history


def pull_by_force(mesh_file: str, material: str):
    """Q ramped from 0 at 1 s at mu F per second: Q/(mu P) = t - 1, recorded at RATIOS."""
    tangential = {"control": "force", "time": ["0 s", "1 s", "2 s"], "force": ["0 N", "0 N", f"{MU * F} N"]}
    return press_then_pull(mesh_file, material, MU, tangential, 1.0 + RATIOS[-1], [1.0] + [1.0 + r for r in RATIOS])


@pytest.fixture(scope="module")
def material(tmp_path_factory) -> str:
    path = tmp_path_factory.mktemp("material") / "neo_hooke_0499.toml"
    path.write_text(MATERIAL)
    return str(path)


@pytest.fixture(scope="module")
def mesh(tmp_path_factory) -> tuple[str, float]:
    return write_mesh(tmp_path_factory.mktemp("mesh"), DIV)


@pytest.fixture(scope="module")
def frictionless(mesh, material):
    return press_then_pull(mesh[0], material, 0.0, None, 1.0, [1.0])


@pytest.fixture(scope="module")
def cattaneo(mesh, material):
    return pull_by_force(mesh[0], material)


# ---- reading the contact ----------------------------------------------------------------------

def row(history, t: float) -> int:
    k = int(np.argmin(np.abs(history.t - t)))
    assert abs(history.t[k] - t) <= 1e-9, (t, history.t)
    return k


def at(history, t: float) -> dict:
    """The contact at time t: x [m] (reference), status, p [Pa], q [Pa] (CSHEAR: the shear on the
    skin along its surface, positive towards +x, the way the drive pulls), sorted along x; P, Q
    [N/m] per unit length."""
    c, k = history.contact, row(history, t)
    o = np.argsort(c.x)
    return {"x": c.x[o], "status": c.fields["CSTATUS"][k][o], "p": c.fields["CPRESS"][k][o],
            "q": c.fields["CSHEAR"][k][o], "P": c.scalars["normal_force"][k] / T,
            "Q": c.scalars["tangential_force"][k] / T}


def _root_in_x2(x: np.ndarray, f: np.ndarray) -> float:
    """|x| [m] where the least-squares line f(x^2) vanishes."""
    slope, icpt = np.polyfit(x * x, f, 1)
    return math.sqrt(max(-icpt / slope, 0.0))


def contact_edges(s: dict, n: int = 4) -> tuple[float, float, float]:
    """(left, right, half-width) [m] of the contact (module docstring)."""
    closed = s["status"] != 0
    x, p = s["x"][closed], s["p"][closed]
    left = -_root_in_x2(x[:n], p[:n] ** 2)
    right = _root_in_x2(x[-n:], p[-n:] ** 2)
    return left, right, 0.5 * (right - left)


def stick_edges(s: dict, a: float, x0: float, inner: float = 0.5) -> tuple[float, float, float]:
    """(left, right, half-width) [m] of the stick zone (module docstring); a [m] the contact's
    half-width, x0 [m] its centre."""
    out = []
    for side in (-1.0, 1.0):
        k = (s["status"] == STICK) & (side * (s["x"] - x0) > 0.0)
        r = np.abs(s["x"][k] - x0)
        D = 1.0 - np.abs(s["q"][k]) / (MU * s["p"][k])
        w = r >= inner * r.max()
        out.append(side * _root_in_x2(r[w], D[w] ** 2 * (1.0 - r[w] ** 2 / a ** 2)))
    return out[0], out[1], 0.5 * (out[1] - out[0])


def q_closed_form(x: np.ndarray, a: float, c: float) -> np.ndarray:
    """[Pa] Cattaneo-Mindlin's shear with P held (p0 = 2P/(pi a)), stick zone |x| < c <= a."""
    p0 = 2.0 * P / (math.pi * a)
    full = MU * p0 * np.sqrt(np.clip(1.0 - (x / a) ** 2, 0.0, None))
    deficit = MU * p0 * (c / a) * np.sqrt(np.clip(1.0 - (x / c) ** 2, 0.0, None))
    return full - deficit


def eps_a(spacing: float) -> float:
    """[-] the tolerance on a / a_H: finite deformation and half a node spacing."""
    return EPS_FD + spacing / (2.0 * A_H)


def hertz_checks(s: dict, spacing: float) -> dict:
    """The Hertz checks of one state at the end of the press; returns the measured numbers."""
    assert s["P"] == pytest.approx(P, rel=1e-9)
    left, right, a = contact_edges(s)
    tol_a = eps_a(spacing)
    assert abs(a / A_H - 1.0) <= tol_a, (a / A_H, tol_a)
    assert abs(right + left) <= 2.0 * tol_a * A_H  # centred (the indenter did not move sideways)
    # the node-based contact zone ends within one node spacing of the interpolated edges
    closed = s["status"] != 0
    assert abs(s["x"][closed].min() - left) <= spacing and abs(s["x"][closed].max() - right) <= spacing
    x, p = s["x"], s["p"]
    p_h = P0_H * np.sqrt(np.clip(1.0 - (x / A_H) ** 2, 0.0, None))
    inner = np.abs(x) <= 0.9 * A_H
    assert np.all(closed[inner])
    dev = (p - p_h) / P0_H
    xi = 0.9
    tol_p = (2 * xi * xi - 1) / math.sqrt(1 - xi * xi) * tol_a
    assert np.abs(dev[inner]).max() <= tol_p, (np.abs(dev[inner]).max(), tol_p)
    # corner / mid-side: the surface nodes alternate, a corner at x = 0 (the mesh's box is an
    # even number of elements wide, centred)
    corner = np.round(x / spacing).astype(np.int64) % 2 == 0
    m_c, m_m = dev[inner & corner].mean(), dev[inner & ~corner].mean()
    assert abs(m_c - m_m) <= spacing / (2.0 * A_H), (m_c, m_m)
    return {"a": a / A_H - 1.0, "p": float(np.abs(dev[inner]).max()), "tol_p": tol_p, "corner": m_c,
            "midside": m_m, "rms_corner": float(np.sqrt(np.mean(dev[inner & corner] ** 2))),
            "rms_midside": float(np.sqrt(np.mean(dev[inner & ~corner] ** 2)))}


def shear_check(s: dict, c: float, spacing: float) -> tuple[float, float]:
    """(max |q - q_CM|, its tolerance) [-] over mu p0, over the stick interior |x| <= 0.8 c and the
    slip zone 1.2 c <= |x| <= 0.9 a (module docstring); c [m] the closed form's stick half-width."""
    x = s["x"]
    q_ref = q_closed_form(x, A_H, c)
    r = np.abs(x)
    where = (r <= 0.8 * c) | ((r >= 1.2 * c) & (r <= 0.9 * A_H))
    tol_a = eps_a(spacing)
    tol = 0.0
    for fa in (1 - tol_a, 1 + tol_a):
        for fc in (1 - C_TOL, 1 + C_TOL):
            a_, c_ = fa * A_H, min(fc * c, fa * A_H)
            tol = max(tol, float(np.abs(q_closed_form(x, a_, c_) - q_ref)[where].max()))
    err = float(np.abs(s["q"] - q_ref)[where].max())
    return err / (MU * P0_H), tol / (MU * P0_H)


# ---- Hertz --------------------------------------------------------------------------------------

def test_hertz_frictionless_half_width_and_pressure(frictionless, mesh):
    s = at(frictionless, 1.0)
    assert np.all(s["status"][s["status"] != 0] == SLIP)  # mu = 0: the closed nodes slip freely
    m = hertz_checks(s, mesh[1])
    print(f"\nHertz mu = 0: a/a_H - 1 = {m['a']:+.2e}, max |p - p_H| / p0 = {m['p']:.2e} "
          f"(tol {m['tol_p']:.2e}), corner / mid-side mean {m['corner']:+.1e} / {m['midside']:+.1e}, "
          f"rms {m['rms_corner']:.1e} / {m['rms_midside']:.1e}")


def test_hertz_with_friction_is_frictionless_hertz_and_shear_free(cattaneo, mesh):
    """beta ~ 0: the press with mu = 0.5 gives Hertz's pressure and (the Q = 0 member of the
    Cattaneo-Mindlin family, c = a) no shear."""
    s = at(cattaneo, 1.0)
    assert s["Q"] == pytest.approx(0.0, abs=1e-9 * P)
    m = hertz_checks(s, mesh[1])
    err, tol = shear_check(s, A_H, mesh[1])
    assert err <= tol, (err, tol)
    print(f"\nHertz mu = {MU}: a/a_H - 1 = {m['a']:+.2e}, max |p - p_H| / p0 = {m['p']:.2e}, "
          f"max |q| / (mu p0) = {err:.3f} (tolerance {tol:.3f})")


# ---- Cattaneo-Mindlin ---------------------------------------------------------------------------

def stick_zone_errors(history) -> list[dict]:
    """Per Q/(mu P) of RATIOS: the measured a, c and their errors."""
    out = []
    for ratio in RATIOS:
        s = at(history, 1.0 + ratio)
        assert s["P"] == pytest.approx(P, rel=1e-9)
        assert s["Q"] / (MU * s["P"]) == pytest.approx(ratio, rel=1e-9)
        left, right, a = contact_edges(s)
        cl, cr, c = stick_edges(s, a, 0.5 * (left + right))
        exact = math.sqrt(1.0 - ratio)
        out.append({"ratio": ratio, "a": a, "c": c, "c_over_a": c / a, "err": (c / a) / exact - 1.0,
                    "err_c": c / (A_H * exact) - 1.0, "edges": (cl, cr), "shift": 0.5 * (cl + cr) / A_H,
                    "state": s})
    return out


def test_stick_zone_half_width_follows_cattaneo_mindlin(cattaneo, mesh):
    rows = stick_zone_errors(cattaneo)
    for r in rows:
        print(f"\nQ/(mu P) = {r['ratio']:.2f}: c/a = {r['c_over_a']:.4f} (closed form "
              f"{math.sqrt(1 - r['ratio']):.4f}, error {r['err']:+.2%}); c/c_H - 1 = {r['err_c']:+.2%}; "
              f"a/a_H - 1 = {r['a'] / A_H - 1:+.2e}; stick zone centre {r['shift']:+.4f} a_H", end="")
        assert abs(r["err"]) <= C_TOL, r["err"]
        assert abs(r["a"] / A_H - 1.0) <= eps_a(mesh[1])
        # one stick zone, and the nodes' states agree with the interpolated edges: each edge lies
        # between the outermost stuck node and the first slipping one, within the tolerance of c
        s = r["state"]
        x, st = s["x"], s["status"]
        stuck = x[st == STICK]
        assert np.all(st[(x >= stuck.min()) & (x <= stuck.max())] == STICK)
        cl, cr = r["edges"]
        slack = C_TOL * r["c"]
        assert x[(st == SLIP) & (x < stuck.min())].max() - slack <= cl <= stuck.min() + slack
        assert stuck.max() - slack <= cr <= x[(st == SLIP) & (x > stuck.max())].min() + slack


def test_shear_traction_follows_cattaneo_mindlin(cattaneo, mesh):
    for ratio in RATIOS:
        s = at(cattaneo, 1.0 + ratio)
        c = A_H * math.sqrt(1.0 - ratio)
        err, tol = shear_check(s, c, mesh[1])
        print(f"\nQ/(mu P) = {ratio:.2f}: max |q - q_CM| / (mu p0) = {err:.3f} (tolerance {tol:.3f})", end="")
        assert err <= tol, (ratio, err, tol)
        # the slip zone is on the cone and its shear points the way of Q
        slip = s["status"] == SLIP
        assert np.all(s["q"][slip] > 0.0)
        assert np.abs(s["q"][slip] - MU * s["p"][slip]).max() <= 1e-6 * MU * P0_H


def test_full_slip_at_Q_equal_mu_P(tmp_path, material):
    """Displacement-controlled pull past gross slip (a coarse a/15 mesh: the check is global)."""
    mesh_file, _ = write_mesh(tmp_path, 15)
    u_max = 0.08 * A_H  # [m] full slip sets in near 0.02 a (the force-controlled run's U1 at 0.9 mu P)
    tangential = {"control": "displacement", "time": ["0 s", "1 s", "2 s"],
                  "displacement": ["0 m", "0 m", f"{u_max} m"]}
    h = press_then_pull(mesh_file, material, MU, tangential, 2.0, [1.0, 2.0], increment=0.1)
    c = h.contact
    ratio = c.scalars["tangential_force"] / (MU * np.maximum(c.scalars["normal_force"], 1e-300))
    stuck = (c.fields["CSTATUS"] == STICK).sum(axis=1)
    closed = (c.fields["CSTATUS"] != 0).sum(axis=1)
    pulled = h.t > 1.0 + 1e-9
    gross = pulled & (stuck == 0) & (closed > 0)
    assert gross.sum() >= 5  # full slip reached and held
    err = np.abs(ratio[gross] - 1.0).max()
    assert err <= SLIP_TOL, err
    # before gross slip: partial slip, below the cone
    partial = pulled & ~gross
    assert partial.any() and np.all(ratio[partial] < 1.0)
    print(f"\nfull slip: max |Q/(mu P) - 1| = {err:.1e}; last partial slip at Q/(mu P) = {ratio[partial].max():.3f}")


# ---- mesh convergence -------------------------------------------------------------------------

@pytest.mark.validate
def test_stick_zone_converges_with_the_mesh(tmp_path, material):
    """c/a at the four Q/(mu P) on meshes a_H/15, /30, /60, /120. The stick edge is a square-root
    transition, like a contact edge: first order in h is what quadratic elements are owed. The rms
    error must fall by a clear factor (1.5) per halving down to a/60 at an observed order >= 1;
    at a/120 it may only sit at the closed form's own floor, the finite deformation (EPS_FD)."""
    levels = (15, 30, 60, 120)
    rms = []
    for div in levels:
        mesh_file, spacing = write_mesh(tmp_path, div)
        rows = stick_zone_errors(pull_by_force(mesh_file, material))
        errs = np.array([r["err"] for r in rows])
        rms.append(float(np.sqrt(np.mean(errs ** 2))))
        print(f"\na_H/{div}: c/a errors " + ", ".join(f"{e:+.2%}" for e in errs) + f", rms {rms[-1]:.2%}; "
              + "a/a_H - 1 " + ", ".join(f"{r['a'] / A_H - 1:+.1e}" for r in rows), end="")
    assert rms[1] <= rms[0] / 1.5 and rms[2] <= rms[1] / 1.5, rms
    order = math.log2(rms[0] / rms[2]) / 2.0
    assert order >= 1.0, (order, rms)
    assert rms[3] <= EPS_FD, rms

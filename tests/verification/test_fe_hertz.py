r"""FE contact verification: 2D Hertz line contact of a crowned elastic layer and the flat plate.

Problem: a layer ``0 <= x <= W``, ``0 <= y <= y_top(x)`` whose top is a circular arc of radius R,
``y_top = H - (R - sqrt(R^2 - x^2))``, on a frictionless rigid base (u_y = 0 on y = 0), symmetry
u_x = 0 on x = 0, pressed by the rigid frictionless flat plate with a force F on the half model
(full load per unit out-of-plane length ``P = 2 F / T``). Elastic compressible neo-Hooke (Ogden
N = 1, alpha = 2) with mu = 1 MPa, nu = 0.3, at small strain (p0/E* = a/(2R) <= 2 %).

Reference (Hertz; Johnson, Contact Mechanics, 1985, sec. 4.3 and 5.6), rigid plate, plane strain::

    a = sqrt(4 P R / (pi E*)),   p(x) = p0 sqrt(1 - x^2/a^2),   p0 = 2 P / (pi a),
    E* = E / (1 - nu^2) = 2 mu / (1 - nu)

Measuring a. The active set is node based, so the largest x of an active node is quantised by
the node spacing (asserted: within one node spacing of the Hertz a). The half-width used for the
exponent and the magnitude comes from the second moment of the contact reactions instead::

    int_0^a p x^2 dx / int_0^a p dx = a^2 / 4     ->     a_mom = 2 sqrt(sum lam_i x_i^2 / sum lam_i)

(lam_i the nodal reactions, x_i the deformed positions), an integral of the pressure, not of
where it stops: it does not see the quantisation (measured: a_mom changes by <= 5e-4 of a from
contact element size 0.03 mm to 0.01 mm, while the active-node edge jumps by up to 5 %). The peak
pressure is the CPRESS of the node at x = 0 (its reaction over its tributary area).

Tolerances. The deviations left once the mesh is fine (measured: contact element size 0.03,
0.02, 0.01 mm agree to 5e-4) grow linearly with a/R: a_mom/a - 1 = -0.19 a/R (-0.3 % at
a/R = 0.015, -0.8 % at 0.042), the first correction of finite deformation to the small-strain
Hertz theory, of the order of the strain p0/E* = a/(2R); the finite layer adds O((a/H)^2)
(a/H <= 0.085; doubling W and H changes a_mom by < 1e-3, see the report). Hence the bounds
``|a_mom/a - 1| <= 0.3 a/R + 2e-3`` (2e-3 for the discretisation at ~7-14 elements across a), the
same for p0, and for the fitted exponent of a ~ P^n: with a = a_H (1 + c a/R),
``n - 1/2 = (c/2) a/R`` at most, so ``|n - 1/2| <= 0.15 a_max/R + 2e-3``.
Also asserted at every increment: inactive surface nodes penetrate the plate by <= GAP_TOL,
active ones sit on it, reactions are >= 0.
"""
from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from fingersim.case.fe import Procedure
from fingersim.engine.fe.contact import GAP_TOL
from fingersim.engine.fe.newton import Solver
from fingersim.engine.fe.procedure import run_procedure
from fingersim.materials import Ogden
from fingersim.model.fe.geometry import tributary_lengths
from fingersim.model.fe.mesh import Mesh
from fingersim.model.fe.model import FEModel

R, W, H, T = 10e-3, 5e-3, 5e-3, 0.01  # crown radius, layer width and height, slice [m]
MU, NU = 1e6, 0.3
MATERIAL = Ogden.from_poisson((MU,), (2.0,), NU)
E_STAR = 2.0 * MU / (1.0 - NU)  # [Pa] plane strain, rigid plate
FORCES = (0.05, 0.1, 0.2)  # [N] on the half model: a = 0.21, 0.30, 0.42 mm, a/R = 0.021-0.042
H_CONTACT = 0.03e-3  # [m] element size under the plate (7-14 elements across a)
FINE = 0.45e-3  # [m] extent of the uniform fine zone along x and in depth


def structured_quads(nx: int, ny: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """CPE8 connectivity of an (2nx+1) x (2ny+1) node grid, with each node's grid indices (I, J)."""
    gy = 2 * ny + 1

    def n(i, j):
        return i * gy + j

    els = []
    for i in range(nx):
        for j in range(ny):
            a, b = 2 * i, 2 * j
            els.append([n(a, b), n(a + 2, b), n(a + 2, b + 2), n(a, b + 2),
                        n(a + 1, b), n(a + 2, b + 1), n(a + 1, b + 2), n(a, b + 1)])
    els = np.array(els, dtype=np.int64)
    I, J = np.meshgrid(np.arange(2 * nx + 1), np.arange(gy), indexing="ij")
    I, J = I.ravel(), J.ravel()
    used = np.unique(els)   # the serendipity element has no centre node
    remap = np.full(len(I), -1, dtype=np.int64)
    remap[used] = np.arange(len(used))
    return remap[els], I[used], J[used]


def graded(h: float, fine: float, length: float, growth: float = 1.25) -> np.ndarray:
    """Corner coordinates from 0: uniform h up to ``fine``, then growing by ``growth`` to ``length``."""
    xs = list(np.arange(0.0, fine * (1 + 1e-12), h))
    dx = h
    while xs[-1] < length * (1 - 1e-12):
        dx *= growth
        xs.append(xs[-1] + dx)
    xs = np.array(xs)
    far = xs > fine
    xs[far] = fine + (xs[far] - fine) * (length - fine) / (xs[-1] - fine)
    return xs


def crowned_layer(h: float = H_CONTACT) -> Mesh:
    """The layer, fine (h) under the contact, the top nodes (mid-side ones too) on the circle."""
    xc, dc = graded(h, FINE, W), graded(h, FINE, H)  # x from the symmetry line, depth from the top

    def with_mid(c):
        f = np.empty(2 * len(c) - 1)
        f[::2], f[1::2] = c, 0.5 * (c[:-1] + c[1:])
        return f

    xf, df = with_mid(xc), with_mid(dc)
    els, I, J = structured_quads(len(xc) - 1, len(dc) - 1)
    ny2 = 2 * (len(dc) - 1)
    x = xf[I]
    y_top = H - (R - np.sqrt(R * R - x * x))
    y = (1.0 - df[ny2 - J] / H) * y_top
    mesh = Mesh(nodes=np.column_stack([x, y]), elements=els, kind="CPE8")
    return replace(mesh, node_sets={"surface": np.flatnonzero(J == ny2), "base": np.flatnonzero(J == 0),
                                    "symmetry": np.flatnonzero(I == 0)})


def hertz(F: float) -> tuple[float, float]:
    """(a [m], p0 [Pa]) for the force F [N] on the half model."""
    P = 2.0 * F / T
    a = np.sqrt(4.0 * P * R / (np.pi * E_STAR))
    return a, 2.0 * P / (np.pi * a)


@pytest.fixture(scope="module")
def hertz_run():
    mesh = crowned_layer()
    top = mesh.node_sets["surface"]
    fixed = np.unique(np.concatenate([2 * mesh.node_sets["symmetry"], 2 * mesh.node_sets["base"] + 1]))
    n = len(FORCES)
    amp_t = np.arange(n + 1, dtype=float)  # one load level per second, one increment each
    model = FEModel(mesh=mesh, material=MATERIAL, thickness=T, formulation="standard", fixed=fixed, surface=top,
                    h0=H, control="force", amp_time=amp_t, amp_value=np.concatenate([[0.0], FORCES]),
                    duration=float(n), sensors={})
    area = tributary_lengths(mesh, top) * T
    levels, checks = [], {"n": 0}

    def on_increment(inc):
        state, f = inc.state, inc.f_int
        y = mesh.nodes[top, 1] + state.u[2 * top + 1]
        gap = (model.h0 + state.d) - y
        lam = np.where(state.active, -f[2 * top + 1], 0.0)
        assert np.all(gap[~state.active] >= -GAP_TOL)
        if state.t > 0:
            assert np.abs(gap[state.active]).max() <= 1e-12 * H
            assert lam.min() >= -1e-9 * max(FORCES)
            checks["n"] += 1
        if state.t > 0 and abs(state.t - round(state.t)) < 1e-9:
            x = mesh.nodes[top, 0] + state.u[2 * top]
            levels.append({"F": model.plate_target(state.t), "lam": lam, "x": x, "active": state.active.copy(),
                           "cpress": lam / area})

    procedure = Procedure(initial_increment="1 s", max_increment="1 s", cetol=1e9, tolerance=1e-9)
    run_procedure(Solver(model, procedure), list(amp_t), on_increment=on_increment)
    assert checks["n"] >= n and len(levels) == n
    return mesh, levels


def test_contact_half_width_follows_hertz(hertz_run):
    mesh, levels = hertz_run
    a_h = np.array([hertz(lv["F"])[0] for lv in levels])
    a_mom = np.array([2.0 * np.sqrt((lv["lam"] * lv["x"] ** 2).sum() / lv["lam"].sum()) for lv in levels])
    for lv in levels:
        assert lv["lam"].sum() == pytest.approx(lv["F"], rel=1e-8)  # RF2 = F
    # magnitude: measured a_mom / a = 0.9960, 0.9941, 0.9920
    ratio = a_mom / a_h
    bound = 0.3 * a_h / R + 2e-3
    assert np.all(np.abs(ratio - 1.0) <= bound), (ratio, bound)
    # exponent of a ~ P^n by least squares in log-log: measured n = 0.4971
    P = 2.0 * np.array([lv["F"] for lv in levels]) / T
    n_fit = np.polyfit(np.log(P), np.log(a_mom), 1)[0]
    assert abs(n_fit - 0.5) <= 0.15 * a_h.max() / R + 2e-3, n_fit
    # the active-node edge is quantised: within one node spacing (h/2) of a
    spacing = 0.5 * H_CONTACT
    for lv, a in zip(levels, a_h):
        edge = lv["x"][lv["active"]].max()
        assert abs(edge - a) <= spacing * 1.05 + 0.3 * a * a / R, (edge, a)
    # the contact is a small part of the layer: a << H, W
    assert a_h.max() < 0.1 * min(H, W)


def test_peak_pressure_follows_hertz(hertz_run):
    mesh, levels = hertz_run
    for lv in levels:
        a, p0 = hertz(lv["F"])
        centre = int(np.argmin(lv["x"]))
        assert lv["x"][centre] == 0.0
        # measured p(0) / p0 = 0.9994, 0.9984, 0.9975
        assert abs(lv["cpress"][centre] / p0 - 1.0) <= 0.3 * a / R + 2e-3, (lv["F"], lv["cpress"][centre] / p0)
        # the pressure is elliptical: at x = a/2 it is p0 sqrt(3)/2 (nodes near a/2, interpolated)
        order = np.argsort(lv["x"])
        p_half = np.interp(0.5 * a, lv["x"][order], lv["cpress"][order])
        assert p_half / p0 == pytest.approx(np.sqrt(0.75), abs=0.3 * a / R + 1e-2)

r"""The rectangular test block (``geometry.variant = "block"``), posed from a case file alone: a
frictionless flat plate presses it in displacement control, its bottom on rollers (``roller_y``,
Abaqus YSYMM) and its left side on rollers (``roller_x``, XSYMM) against the rigid-body drift.
Every top node is in contact and the supports are frictionless, so the state is homogeneous
plane-strain uniaxial compression ``F = diag(l1, l2, 1)`` with ``l2 = 1 + d / H`` (d the plate
U2, H the height) and the lateral stretch l1 from ``sigma_11 = 0``; quadratic elements represent
it exactly, so the FE answers are the closed form's to round-off (the Newton tolerance is set to
1e-12 of the force scale)::

    sigma_a = (1/J) sum_i 2 mu_i/alpha_i (lb_a^alpha_i - (1/3) sum_b lb_b^alpha_i) + 2 (J - 1)/D1
    RF2 = -P22 W T,   P22 = J sigma_22 / l2 = l1 sigma_22      (nominal stress, W the width)

(the compressible Ogden law in Abaqus' form, written out here, independent of the kernels).
Outputs: RF2, LE22 = ln l2 at the sensors, U1 = (l1 - 1) W on the right side, CPRESS = -P22.
"""
from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import brentq

from fingersim.api import run
from fingersim.case import parse_case
from fingersim.case.paths import to_document
from fingersim.materials import load_material
from fingersim.model.fe.build import build_fe_model

W, H, T = 6e-3, 4e-3, 0.01  # block width, height, out-of-plane thickness [m]
D = -0.4e-3  # plate U2 at the end [m]: 10 % compression
LAW = load_material("human_fingertip_oprisan2016_upper")  # neo-Hooke, C10 = 33.784 kPa, nu = 0.48
ROUND_OFF = 1e-10  # [-] relative


def principal_cauchy(stretches, mu, alpha, D1):
    lam = np.asarray(stretches, dtype=float)
    J = lam.prod()
    lb = J ** (-1.0 / 3.0) * lam
    dev = np.zeros(3)
    for m, al in zip(mu, alpha):
        p = lb ** al
        dev += 2.0 * m / al * (p - p.mean())
    return dev / J + 2.0 * (J - 1.0) / D1


def uniaxial_plane_strain(l2: float) -> tuple[float, float]:
    """(l1, P22 [Pa]) of plane-strain uniaxial stress along y at the stretch l2."""
    def s11(l1):
        return principal_cauchy((l1, l2, 1.0), LAW.mu, LAW.alpha, LAW.D[0])[0]
    l1 = brentq(s11, 0.5, 2.0, xtol=1e-15, rtol=1e-15)
    return l1, l1 * principal_cauchy((l1, l2, 1.0), LAW.mu, LAW.alpha, LAW.D[0])[1]


def block_case(element: str, formulation: str):
    return parse_case({
        "engine": "fe", "name": "block_press",
        "geometry": {"variant": "block", "block_width": f"{W * 1e3} mm", "block_height": f"{H * 1e3} mm",
                     "element_size": "1 mm", "element": element, "out_of_plane_thickness": f"{T * 1e3} mm"},
        "material": {"name": "human_fingertip_oprisan2016_upper", "formulation": formulation},
        "boundary": [{"set": "bottom", "kind": "roller_y"}, {"set": "left", "kind": "roller_x"}],
        "plate": {"control": "displacement", "time": ["0 s", "1 s"], "displacement": ["0 m", f"{D} m"],
                  "force": None},
        "procedure": {"duration": "1 s", "initial_increment": "0.25 s", "max_increment": "0.25 s",
                      "tolerance": 1e-12},
        "output": {"sensors": {"corner": ["6 mm", "4 mm"], "low": ["3 mm", "1 mm"]}},
    })


@pytest.mark.parametrize("element, formulation", [("CPE8", "standard"), ("CPE8", "fbar"), ("CPE6", "standard"),
                                                  ("CPE6", "fbar")])
def test_a_block_pressed_by_a_flat_plate_is_in_homogeneous_uniaxial_plane_strain(element, formulation):
    result = run(block_case(element, formulation))
    h = result.history
    assert np.allclose(h.t, [0.0, 0.25, 0.5, 0.75, 1.0], rtol=0, atol=1e-12)
    l2 = 1.0 + h.plate_U2 / H
    ref = np.array([uniaxial_plane_strain(x) for x in l2[1:]])
    l1, p22 = ref[:, 0], ref[:, 1]
    np.testing.assert_allclose(h.plate_RF2[1:], -p22 * W * T, rtol=ROUND_OFF)
    for sensor in ("surface", "centre", "corner", "low"):
        np.testing.assert_allclose(h.sensors[sensor]["LE22"][1:], np.log(l2[1:]), rtol=ROUND_OFF, err_msg=sensor)
    frame = result.frames[-1]
    mesh = result.mesh
    right = mesh.node_sets["right"]
    np.testing.assert_allclose(frame.u[right, 0], (l1[-1] - 1.0) * W, rtol=ROUND_OFF)
    np.testing.assert_allclose(frame.u[mesh.node_sets["top"], 1], D, rtol=ROUND_OFF)
    np.testing.assert_allclose(frame.CPRESS[mesh.node_sets["top"]], -p22[-1], rtol=1e-9)
    assert abs(l2[-1] - 0.9) < 1e-12 and l1[-1] > 1.04, l1[-1]  # a real compression, the block bulges


def test_the_block_mesh_and_its_sets():
    case = block_case("CPE8", "standard")
    model = build_fe_model(case)
    mesh = model.mesh
    X = mesh.nodes
    for name, axis, value in (("bottom", 1, 0.0), ("top", 1, H), ("left", 0, 0.0), ("right", 0, W)):
        ids = mesh.node_sets[name]
        assert np.array_equal(ids, np.flatnonzero(np.abs(X[:, axis] - value) < 1e-15)), name
    assert np.array_equal(mesh.node_sets["surface"], mesh.node_sets["top"])
    assert mesh.n_elem == 6 * 4 and np.array_equal(mesh.element_sets["block"], np.arange(24))
    # the contact candidates are the top nodes (their u_y is free); the plate starts on the top
    assert np.array_equal(model.surface, mesh.node_sets["top"]) and model.h0 == H
    assert np.array_equal(X[mesh.sensors["surface"]], [W / 2, H])
    assert np.array_equal(X[mesh.sensors["centre"]], [W / 2, H / 2])


# ---- prescribed displacement tables on node sets --------------------------------------------

def test_a_prescribed_top_displacement_is_the_plate_in_displacement_control():
    """The same discrete problem posed twice: the plate's constraint rows (frictionless, in
    displacement control) or a ``[[boundary]]`` table u_y(t) on the top set with a flat indenter
    moved clear above (U2 up, touching nothing). Every node on top is at the plate's U2 in both,
    so the solutions agree to round-off and the top's reaction is the plate's RF2; both are the
    plane-strain uniaxial closed form."""
    plate = block_case("CPE8", "fbar")
    table = parse_case({**to_document(plate),
        "boundary": [{"set": "bottom", "kind": "roller_y"}, {"set": "left", "kind": "roller_x"},
                     {"set": "top", "kind": "displacement", "component": "y", "time": ["0 s", "1 s"],
                      "displacement": ["0 m", f"{D} m"]}],
        "indenter": {"shape": "flat", "normal": {"control": "displacement", "time": ["0 s", "1 s"],
                                                 "displacement": ["0 m", "1 mm"]}}})  # noqa: E128
    a, b = run(plate), run(table)
    ha, hb = a.history, b.history
    assert np.array_equal(ha.t, hb.t)
    assert np.abs(hb.contact.scalars["RF2"]).max() == 0.0  # the indenter moved clear
    rf = -hb.boundary["top_y"]["RF"]  # the reaction holding the top down: the force pushing it
    assert np.abs(rf - ha.plate_RF2).max() <= ROUND_OFF * ha.plate_RF2.max()
    assert np.array_equal(hb.boundary["top_y"]["U"], np.interp(hb.t, [0.0, 1.0], [0.0, D]))
    assert np.abs(b.frames[-1].u - a.frames[-1].u).max() <= ROUND_OFF * abs(D)
    l1, p22 = uniaxial_plane_strain(1.0 + D / H)
    assert rf[-1] == pytest.approx(-p22 * W * T, rel=1e-10)


def test_a_sheared_top_is_held_where_its_table_says():
    """u_x of the top follows its table, u_y of the top is free, the reaction is along x and
    changes sign with the shear."""
    base = block_case("CPE8", "fbar")

    def sheared(sign):
        return run(parse_case({**to_document(base),
            "boundary": [{"set": "bottom", "kind": "fixed"},
                         {"set": "top", "kind": "displacement", "component": "x", "time": ["0 s", "1 s"],
                          "displacement": ["0 m", f"{sign * 0.2} mm"]}],
            "indenter": {"shape": "flat", "normal": {"control": "displacement", "time": ["0 s", "1 s"],
                                                     "displacement": ["0 m", "1 mm"]}}}))

    right, left = sheared(+1), sheared(-1)
    top = build_fe_model(base).mesh.node_sets["top"]
    u = right.frames[-1].u
    assert np.allclose(u[top, 0], 0.2e-3, rtol=0, atol=1e-15)
    assert np.ptp(u[top, 1]) > 1e-7  # the top's u_y is free (it tilts and bulges)
    rf_r, rf_l = right.history.boundary["top_x"]["RF"], left.history.boundary["top_x"]["RF"]
    assert rf_r[-1] > 0.0 and rf_l[-1] == pytest.approx(-rf_r[-1], rel=1e-9)

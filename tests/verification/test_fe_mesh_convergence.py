r"""FE mesh convergence on the seed fingertip, and nu = 0.499 without volumetric locking.

Mesh convergence. The seed fingertip (uniform skin, t = 3 mm, CPE8, GLS 40 silicone with its
Prony terms, 10 mm slice), a shortened protocol: ramp to 10 N over 1 s, hold 1 s, fixed
increments of 0.2 s (CETOL off), so every mesh solves the same time-discrete problem and the
differences between meshes are spatial only. Refinements ``rho`` = 1, 2, 4 (``refinement``
divides every element size and multiplies the elements through the thickness: 4, 8, 16). LE22
is read at sensors fixed in space on the symmetry line, 0.75, 1.5 and 2.25 mm below the surface
(nodes of every mesh: depths are multiples of t/8), plus the plate U2. Richardson: with the
differences d_k = q(rho_k) - q(rho_{k+1}) the observed order is ``p = log2(d_1 / d_2)``.
Asserted: p > 1 for every quantity and consistent across the sensors (spread < 1). Measured
(rho = 1, 2, 4): LE22 p = 2.0, 2.2, 2.2 (0.75, 1.5, 2.25 mm), U2 p = 2.7. The contact edge
(a non-smooth pressure) limits the rate below the h^3 of smooth fields for quadratic elements.
``rho`` = 8 (48k DOF) as a second order estimate is ``@pytest.mark.validate``.

Locking. The same fingertip, elastic Ogden (the GLS 40 mu, alpha) with nu = 0.499, 10 N: the
standard CPE8 (full 3 x 3 integration) is too stiff on a coarse mesh (plate U2 7 % short), F-bar
(linear J0, the CPE8 default) matches the fine F-bar reference to 0.24 %.
"""
from __future__ import annotations

import numpy as np
import pytest

from fingersim.case import parse_case
from fingersim.engine.fe import run as run_fe
from fingersim.materials import Ogden
from fingersim.model.fe.build import build_fe_model
from fingersim.model.fe.geometry import fingertip_mesh, surface_top
from fingersim.model.fe.io import with_sensors

SKIN = 3e-3  # [m]
DEPTHS = (0.75e-3, 1.5e-3, 2.25e-3)  # [m] below the surface on x = 0
SENSORS = {f"d{round(d * 1e5):03d}": d for d in DEPTHS}  # d075, d150, d225


def fingertip_run(rho: float, *, formulation="standard", material=None, force="10 N", hold=True, dt=0.2):
    times = ["0 s", "1 s", "2 s"] if hold else ["0 s", "1 s"]
    forces = ["0 N", force, force] if hold else ["0 N", force]
    case = parse_case({
        "engine": "fe", "material": {"name": "gls40_silicone", "formulation": formulation},
        "geometry": {"skin_thickness": f"{SKIN * 1e3} mm", "refinement": rho, "n_through": 4},
        "plate": {"time": times, "force": forces},
        "procedure": {"duration": times[-1], "initial_increment": f"{dt} s", "max_increment": f"{dt} s",
                      "cetol": 1e9, "tolerance": 1e-9}})
    mesh = fingertip_mesh(case.geometry)
    top = surface_top(case.geometry)
    mesh = with_sensors(mesh, {name: (0.0, top - d) for name, d in SENSORS.items()})
    for name, d in SENSORS.items():  # the same material point in every mesh
        np.testing.assert_allclose(mesh.nodes[mesh.sensors[name]], (0.0, top - d), atol=1e-9 * SKIN)
    model = build_fe_model(case, mesh=mesh, material=material)
    run = run_fe(model, case.procedure, [])
    hist = run.history
    out = {name: hist.sensors[name]["LE22"][-1] for name in SENSORS}
    out["U2"] = hist.plate_U2[-1]
    out["RF2"] = hist.plate_RF2[-1]
    out["hw"] = hist.contact_half_width[-1]
    out["n_dof"] = run.n_dof
    return out


def observed_orders(values: list[float]) -> np.ndarray:
    """Richardson orders log2(d_k / d_{k+1}) of the differences of a sequence halving h."""
    d = np.abs(np.diff(np.asarray(values, dtype=float)))
    return np.log2(d[:-1] / d[1:])


def check_orders(runs):
    quantities = list(SENSORS) + ["U2"]
    orders = {q: observed_orders([r[q] for r in runs]) for q in quantities}
    for q, p in orders.items():
        assert np.all(p > 1.0), (q, p)
        diffs = np.abs(np.diff([r[q] for r in runs]))
        assert np.all(diffs[1:] < diffs[:-1]), (q, diffs)  # the differences shrink
    le_orders = np.concatenate([orders[q] for q in SENSORS])
    assert le_orders.max() - le_orders.min() < 1.0, orders
    return orders


def test_le22_converges_at_fixed_sensor_points():
    runs = [fingertip_run(rho) for rho in (1, 2, 4)]
    for r in runs:
        assert r["RF2"] == pytest.approx(10.0, rel=1e-8)
        assert -0.25 < r["d150"] < -0.1  # 10-25 % compression under the plate
    orders = check_orders(runs)
    # measured: d075 2.0, d150 2.2, d225 2.2, U2 2.7
    assert all(1.5 < p[0] < 3.5 for p in orders.values()), orders


@pytest.mark.validate
def test_le22_converges_at_fixed_sensor_points_four_meshes():
    runs = [fingertip_run(rho) for rho in (1, 2, 4, 8)]
    orders = check_orders(runs)
    # LE22 inside the skin: consistent from one refinement to the next (measured 2.0-2.2 twice)
    for q in SENSORS:
        assert abs(orders[q][1] - orders[q][0]) < 0.5, orders
    # The plate U2 integrates the contact pressure, whose edge moves node by node: its
    # pre-asymptotic rate is erratic (measured 2.7 then 1.6). Contact problems have solutions of
    # limited regularity at the contact edge (u in H^(5/2 - eps)), so quadratic elements are
    # expected to give at least h^1.5; that bound is what is asserted.
    assert np.all(orders["U2"] >= 1.5), orders


# ----------------------------------------------------------------------------------------------
# nu = 0.499
# ----------------------------------------------------------------------------------------------

NEARLY_INCOMPRESSIBLE = Ogden.from_poisson((0.50e6, 0.06e6), (1.8, 5.0), 0.499)


def test_nu_0499_fbar_does_not_lock():
    """Coarse mesh (rho = 0.5: 2 elements through the skin, 0.5 mm under the plate) against the
    F-bar reference at rho = 2 (F-bar rho = 4 differs from it by 4e-5 in U2). Measured: standard
    U2 7.0 % short of the reference, F-bar 0.24 %; contact half-width 2.22 vs 2.45 (ref 2.57) mm."""
    assert NEARLY_INCOMPRESSIBLE.nu0 == pytest.approx(0.499)
    kw = dict(material=NEARLY_INCOMPRESSIBLE, hold=False, dt=0.25)
    ref = fingertip_run(2, formulation="fbar", **kw)
    fbar = fingertip_run(0.5, formulation="fbar", **kw)
    std = fingertip_run(0.5, formulation="standard", **kw)
    err_fbar = abs(fbar["U2"] / ref["U2"] - 1.0)
    err_std = abs(std["U2"] / ref["U2"] - 1.0)
    # the standard element is too stiff: less plate travel, a narrower contact
    assert abs(std["U2"]) < abs(fbar["U2"]) < abs(ref["U2"]) * 1.01
    assert std["hw"] < fbar["hw"]
    assert err_std > 0.04, err_std
    assert err_fbar < 0.01, err_fbar
    assert err_std > 10 * err_fbar, (err_std, err_fbar)

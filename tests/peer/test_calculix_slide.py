r"""fingersim's frictional contact against CalculiX (peer comparison): a block pressed and slid by a
rigid cylinder.

Problem (the same in both codes). A neo-Hookean block, W x H = 14 x 4 mm, out-of-plane
thickness 10 mm, plane strain, bottom fixed; C10 = 50 kPa, D1 = 1e-6 1/Pa (mu0 = 100 kPa, K0 =
2 MPa, nu0 = 0.475; a material file in ``tmp_path``, ``[material] name = "<path>.toml"``). A
rigid cylinder, R = 20 mm, Coulomb mu = 0.3, starts just touching the top at x = W/2; both axes
of its reference point are displacement-controlled: U2 0 -> -0.25 mm over 0-1 s (the press),
then U1 0 -> 0.5 mm over 1-2 s with U2 held (the slide; gross slip from U1 = 0.3 mm on, when
fingersim's last stuck node lets go). Mesh: fingersim's ``variant = "block"`` CPE8 mesh at 0.5 mm
(28 x 8 elements), written node for node into the deck (``tests/peer/calculix_deck.py``): CPE8
in CalculiX too (expanded to one layer of C3D20, 3x3x3 Gauss points: fingersim's 3x3 in-plane
rule), the thickness on ``*SOLID SECTION``. ``*HYPERELASTIC, NEO HOOKE`` is fingersim's Ogden
N = 1, alpha = 2, mu = 2 C10, with the same volumetric term (J - 1)^2 / D1.

What differs (the peer's modelling, not the problem):

* the cylinder is a ring of CPE8 elements whose every node is driven (an exact rigid
  translation); its contact face is quadratic, facets of 0.5 mm (mid-side nodes on the circle).
  Facets of 0.25 mm change RF2 and the gross-slip RF1 by <= 0.03 % and the partial-slip RF1 by
  <= 0.2 % (measured on a 20 x 5 mm block);
* contact: CalculiX' face-to-face penalty (``TYPE=SURFACE TO SURFACE``), pressure-overclosure
  LINEAR with K = 1e11 Pa/m. The largest overclosure of a top node is 0.45-0.57 um, 0.2 % of
  the 0.25 mm press. fingersim has none: its contact is exact, Lagrange multipliers on the dual
  mortar gaps. The stick slope lambda = 1e10 Pa/m is a tangential penalty: an elastic slip
  tau / lambda (~1.5 um) before slipping, where fingersim's stick is exact. lambda = K / 10 is
  stiffer than the CalculiX manual's "about 100 times smaller than the spring constant". Stiffer
  did not converge here (spooles: "matrix found to be singular"): K = 1e12 with lambda = 1e11
  failed in the press, lambda = 3e10 in the slide;
* CalculiX freezes the slave-master pairing and the master normals over an increment. In the
  slide, each integration point is then pushed along the normal of the point it faced at the
  start of the increment, which makes RF1 too large by about P delta / R (P the normal force,
  delta the U1 increment). Measured, the mean gross-slip RF1 difference is +0.23 % at delta =
  0.025 mm and +0.01 % at 0.0125 mm. That is a slope of 17 %/mm, against P / (R RF1) = 16 %/mm
  (and +0.9 % at 0.05 mm on a 20 x 5 mm block). The test runs 0.025 mm increments, 20 over the
  slide; 0.05 mm increments with lambda = 1e10 did not converge;
* CalculiX' Newton stops at its default tolerances (residual 0.5 % of the time-averaged nodal
  force, correction 1 % of the increment's largest displacement); fingersim's at 1e-8 of the
  force scale.

Compared: the outputs of both at the same 25 times, 5 in the press and 20 in the slide. RF is
the force of the drive on the indenter: the sum of the ring's RF in CalculiX, and fingersim's
``history.contact`` RF1, RF2. The sign convention is the same: RF2 < 0 pressing down, RF1 > 0
sliding +x.

* the press: RF2 at each output, 2 %. Measured 0.05-0.30 %; the peer's |RF2| is the lower at 4
  of the 5 outputs, and RF2 reaches 2.02 N at the end;
* the partial-slip transition (t > 1 s, some node stuck in fingersim): RF1 and RF2, 2 %.
  Measured: RF1 -0.55 to -1.6 %, the peer softer (the stick slope's elastic slip; -3 to -5 % at
  lambda = 1e9 on the 20 x 5 mm block), and RF2 <= 0.23 %;
* gross slip (every contact node slipping in fingersim, t >= 1.6 s): RF1 and RF2, 2 %.
  Measured: RF1 +0.06 to +0.31 %, RF2 0.17-0.32 %. RF1 / |RF2| = 0.307 > mu in both codes
  (ploughing).

The tolerances are the task's 2 %, not fitted. Skipped when ``ccx`` is not on PATH (fingersim
never depends on CalculiX). Runtime (shared 2-core machine, load average ~2.7): ccx 37-45 s on
one thread (the whole test 37-52 s), about 150 Newton iterations at 0.3 s each, most of it CalculiX' C3D20 hyperelastic
element loop (2 threads: no faster under that load). fingersim takes 1-2 s. That is under the
60 s a default test may take, so the test is not marked ``validate``.
``benchmarks/peers/calculix_slide.py`` prints the table of both.
"""
from __future__ import annotations

import importlib.util
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from fingersim.api import run
from fingersim.case import parse_case

_spec = importlib.util.spec_from_file_location("calculix_deck", Path(__file__).with_name("calculix_deck.py"))
deck = importlib.util.module_from_spec(_spec)
sys.modules.setdefault("calculix_deck", deck)
_spec.loader.exec_module(deck)

W, H, T = 14e-3, 4e-3, 10e-3  # block width, height, out-of-plane thickness [m]
ELEMENT_SIZE = 0.5e-3  # [m]
R, MU = 20e-3, 0.3  # cylinder radius [m], Coulomb coefficient [-]
C10, D1 = 50e3, 1e-6  # neo-Hooke [Pa], [1/Pa]
DEPTH, SLIDE = 0.25e-3, 0.5e-3  # [m] the press (U2 = -DEPTH) and the slide (U1)
N_PRESS, N_SLIDE = 5, 20  # outputs (CalculiX' fixed increments) in the press and in the slide
PENALTY, STICK = 1e11, 1e10  # [Pa/m] CalculiX' pressure-overclosure slope and stick slope
FACET = 0.5e-3  # [m] arc length of the cylinder's quadratic facets
RING = 1e-3  # [m] radial thickness of the driven ring
SPAN = (-0.25, 0.3)  # [rad] the ring from -y: x - W/2 from -4.9 to +5.9 mm (the contact: -2.9..+3.3 mm)
RTOL = 0.02  # [-] the task's tolerance on RF1 and RF2
CCX_TIMEOUT = 600.0  # [s]

MATERIAL = f"""name = "calculix_peer_neo_hooke"
grade = "substitute"
source = "a test material of the CalculiX peer comparison (tests/peer/test_calculix_slide.py)"
[hyperelastic]
model = "neo_hooke"
C10 = "{C10:g} Pa"
D1 = "{D1:g} 1/Pa"
"""


def output_times() -> np.ndarray:
    """[s] the comparison times: CalculiX' increments (press in 0-1 s, slide in 1-2 s)."""
    press = [(i + 1) / N_PRESS for i in range(N_PRESS)]
    slide = [1.0 + (i + 1) / N_SLIDE for i in range(N_SLIDE)]
    return np.round(np.array(press + slide), 12)


def slide_case(material_path):
    mm = lambda v: f"{v * 1e3!r} mm"  # noqa: E731
    return parse_case({
        "engine": "fe", "name": "calculix_slide",
        "geometry": {"variant": "block", "block_width": mm(W), "block_height": mm(H),
                     "element_size": mm(ELEMENT_SIZE), "element": "CPE8", "out_of_plane_thickness": mm(T)},
        "material": {"name": str(material_path)},
        "indenter": {"shape": "cylinder", "radius": mm(R), "mu": MU,
                     "normal": {"control": "displacement", "time": ["0 s", "1 s", "2 s"],
                                "displacement": ["0 m", f"{-DEPTH!r} m", f"{-DEPTH!r} m"]},
                     "tangential": {"control": "displacement", "time": ["0 s", "1 s", "2 s"],
                                    "displacement": ["0 m", "0 m", f"{SLIDE!r} m"]}},
        "procedure": {"duration": "2 s", "initial_increment": "0.05 s", "max_increment": "0.1 s",
                      "min_increment": "1e-5 s"},
        "output": {"frames": [f"{float(t)!r} s" for t in output_times()]},
    })


@pytest.fixture(scope="module")
def ccx():
    if deck.ccx_path() is None:
        pytest.skip("CalculiX (ccx) is not on PATH: install the Debian package calculix-ccx")


def run_both(tmp: Path, ccx_threads: int = 1) -> dict:
    """Run fingersim and CalculiX on the problem (module docstring) in the folder ``tmp``; the
    outputs of both at :func:`output_times` and the wall times [s]."""
    material = tmp / "neo_hooke_peer.toml"
    material.write_text(MATERIAL)
    case = slide_case(material)
    t0 = time.perf_counter()
    result = run(case)
    fs_time = time.perf_counter() - t0
    h = result.history
    c = h.contact
    times = output_times()
    rows = np.array([int(np.argmin(np.abs(h.t - t))) for t in times])
    assert np.allclose(h.t[rows], times, rtol=0, atol=1e-12), "fingersim did not land on the output times"
    fs = {k: c.scalars[k][rows] for k in ("RF1", "RF2", "U1", "U2", "stick_ratio", "contact_width")}
    status = c.fields["CSTATUS"][rows]  # (k, m) 0 open, 1 stick, 2 slip
    fs["n_stuck"] = np.sum(status == 1, axis=1)
    fs["n_closed"] = np.sum(status != 0, axis=1)

    mesh = result.mesh
    top_x = mesh.nodes[mesh.node_sets["top"], 0]
    centre = (0.5 * (top_x.min() + top_x.max()), H + R)  # touching the top at x = W/2 (fingersim's default)
    load = deck.Slide(depth=DEPTH, slide=SLIDE, mu=MU, penalty=PENALTY, stick=STICK,
                      press_increments=N_PRESS, slide_increments=N_SLIDE)
    inp = tmp / "slide.inp"
    info = deck.write_deck(inp, mesh, T, C10, D1, centre, R, load, ring=RING, facet=FACET, span=SPAN)
    t0 = time.perf_counter()
    out = deck.run_ccx(inp, timeout=CCX_TIMEOUT, threads=ccx_threads)
    ccx_time = time.perf_counter() - t0
    (tmp / "ccx.stdout").write_text(out.stdout)
    assert out.returncode == 0, f"ccx failed ({out.returncode}):\n{out.stdout[-3000:]}\n{out.stderr[-2000:]}"
    t_cx, F = deck.read_totals(inp.with_suffix(".dat"))
    assert np.allclose(t_cx, times, rtol=0, atol=1e-9), f"ccx output times {t_cx}"
    return {"t": times, "fs": fs, "RF1": F[:, 0], "RF2": F[:, 1], "info": info, "stdout": out.stdout,
            "frd": inp.with_suffix(".frd"), "mesh": mesh, "centre": np.array(centre),
            "fs_time": fs_time, "ccx_time": ccx_time}


@pytest.fixture(scope="module")
def runs(ccx, tmp_path_factory):
    return run_both(tmp_path_factory.mktemp("calculix_slide"))


def test_the_peer_ran_the_set_up_it_was_given(runs):
    assert runs["info"]["n_slave_faces"] == round(W / ELEMENT_SIZE)
    # CalculiX may lower the penalty and stick slope on divergence; it says so
    assert "reducing the constant stiffnesses" not in runs["stdout"]
    # the drive's displacement is the prescribed one (its ring nodes), and the block's top
    # overclosure under the penalty is small against the press
    frames = deck.read_frd_displacements(runs["frd"])
    assert len(frames) == len(runs["t"])
    mesh = runs["mesh"]
    top = mesh.node_sets["top"]
    ring = runs["info"]["ring_nodes"]
    worst = 0.0
    for (t, u), U1, U2 in zip(frames, runs["fs"]["U1"], runs["fs"]["U2"]):
        d = u[int(ring[0])][:2]
        np.testing.assert_allclose(d, [U1, U2], rtol=0, atol=1e-9)
        x = mesh.nodes[top] + np.array([u[int(i) + 1][:2] for i in top])
        worst = max(worst, float(np.max(R - np.hypot(*(x - runs["centre"] - d).T))))
    assert 0.0 < worst < 5e-3 * DEPTH, worst  # measured 5.7e-7 m, 0.23 % of the press


def test_press_RF2(runs):
    press = runs["t"] <= 1.0
    fs = runs["fs"]
    assert np.all(fs["RF2"][press] < 0) and np.all(runs["RF2"][press] < 0)
    np.testing.assert_allclose(runs["RF2"][press], fs["RF2"][press], rtol=RTOL)
    assert np.all(np.abs(runs["RF1"][press]) < 1e-6) and np.all(np.abs(fs["RF1"][press]) < 1e-6)
    assert abs(fs["RF2"][press][-1]) > 1.5  # a real press (2.02 N)


def test_partial_slip_RF1_RF2(runs):
    fs = runs["fs"]
    partial = (runs["t"] > 1.0) & (fs["n_stuck"] > 0)
    assert partial.sum() >= 8, partial.sum()
    assert np.all(runs["RF1"][partial] > 0)
    np.testing.assert_allclose(runs["RF1"][partial], fs["RF1"][partial], rtol=RTOL)
    np.testing.assert_allclose(runs["RF2"][partial], fs["RF2"][partial], rtol=RTOL)


def test_gross_slip_RF1_RF2(runs):
    fs = runs["fs"]
    gross = (runs["t"] > 1.0) & (fs["n_stuck"] == 0) & (fs["n_closed"] > 0)
    assert gross.sum() >= 6, gross.sum()
    assert np.all(runs["t"][gross] >= 1.6 - 1e-9)
    np.testing.assert_allclose(runs["RF1"][gross], fs["RF1"][gross], rtol=RTOL)
    np.testing.assert_allclose(runs["RF2"][gross], fs["RF2"][gross], rtol=RTOL)
    # sliding friction on a deformable block: above mu (ploughing), in both codes
    for rf1, rf2 in ((fs["RF1"], fs["RF2"]), (runs["RF1"], runs["RF2"])):
        ratio = rf1[gross] / np.abs(rf2[gross])
        assert np.all((ratio > MU) & (ratio < 1.1 * MU)), ratio

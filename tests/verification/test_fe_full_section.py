"""The full fingertip section (``geometry.section = "full"``): the half section's mesh and its mirror
image, and a symmetric frictionless press on it that is the half section's to round-off.

The full mesh is the half mesh mirrored about x = 0 (shared nodes on the symmetry line), so the
discrete full problem under a symmetric load has the mirror-symmetric solution whose right half
solves the discrete half problem with u_x = 0 on x = 0: the same equations, each symmetry-line
node's rows the sum of both halves' (twice the half's y rows, the x rows zero by symmetry). The
plate force of the full section is twice the half's for the same plate U2 (and the same U2 for
twice the force); strains are the same. The two runs differ only by round-off and by the Newton
error left at the exit test, which the tight ``procedure.tolerance = 1e-12`` (relative to the force
scale) puts below round-off: measured 1.6e-14 (RF2), 7e-15 (U2) and 1.6e-14 (LE22) relative over
50 Newton iterations (2e-10 at the default 1e-8, where the exit tests of the two problems, whose
residual rows differ, stop at different iterates).
"""
from __future__ import annotations

import numpy as np
import pytest

from fingersim.case import parse_case
from fingersim.case.fe import Geometry
from fingersim.engine.fe import run
from fingersim.model.fe.build import build_fe_model
from fingersim.model.fe.geometry import element_areas, fingertip_mesh, jacobian_determinants, mesh_dof, skin_area

COARSE = {"contact_size": "0.5 mm", "n_through": 3}
ROUND_OFF = 1e-12  # [-] relative: the measured agreement is 1.6e-14 (module docstring)


@pytest.fixture(scope="module", params=["CPE8", "CPE6"])
def pair(request):
    half = Geometry(**COARSE, element=request.param)
    full = Geometry(**COARSE, element=request.param, section="full")
    return half, fingertip_mesh(half), full, fingertip_mesh(full)


def test_the_full_mesh_is_the_half_and_its_mirror_image(pair):
    gh, half, gf, full = pair
    sym = half.node_sets["symmetry"]
    assert np.all(half.nodes[sym, 0] == 0.0)
    assert full.n_elem == 2 * half.n_elem
    assert full.n_node == 2 * half.n_node - len(sym) and full.n_dof == mesh_dof(gf)
    # every node has its exact mirror image, and the right half is the half mesh's nodes
    points = {tuple(p) for p in full.nodes}
    assert all((-x, y) in points for x, y in full.nodes)
    right = full.nodes[full.nodes[:, 0] >= 0.0]
    assert {tuple(p) for p in right} == {tuple(p) for p in half.nodes}
    assert jacobian_determinants(full).min() > 0.0
    assert element_areas(full).sum() == pytest.approx(2.0 * element_areas(half).sum(), rel=1e-13)
    assert skin_area(gf) == pytest.approx(2.0 * skin_area(gh), rel=1e-15)
    # the same set names but the symmetry line's; the sets shared with the line hold it once
    assert sorted(full.node_sets) == sorted(set(half.node_sets) - {"symmetry"})
    for name, ids in half.node_sets.items():
        if name != "symmetry":
            on_line = np.intersect1d(ids, sym).size
            assert len(full.node_sets[name]) == 2 * len(ids) - on_line, name
    assert np.array_equal(full.element_sets["skin"], np.arange(full.n_elem))
    for name, node in half.sensors.items():
        assert np.array_equal(full.nodes[full.sensors[name]], half.nodes[node]), name


def press(section: str, control: str):
    """A frictionless press of the silicone fingertip (F-bar, Prony): plate U2 to -0.5 mm, or 4 N
    on the half section (8 N on the full one)."""
    if control == "displacement":
        plate = {"control": "displacement", "time": ["0 s", "0.5 s", "1 s"],
                 "displacement": ["0 m", "-0.3 mm", "-0.5 mm"], "force": None}
    else:
        plate = {"control": "force", "time": ["0 s", "1 s"], "force": ["0 N", "8 N" if section == "full" else "4 N"]}
    case = parse_case({"engine": "fe", "geometry": {**COARSE, "section": section},
                       "material": {"name": "gls40_silicone", "formulation": "fbar"}, "plate": plate,
                       "procedure": {"duration": "1 s", "tolerance": 1e-12, "initial_increment": "0.1 s",
                                     "max_increment": "0.25 s"}})
    return run(build_fe_model(case), case.procedure, [1.0])


@pytest.mark.parametrize("control", ["displacement", "force"])
def test_a_symmetric_press_on_the_full_section_is_the_half_sections(control):
    h, f = press("half", control), press("full", control)
    H, F = h.history, f.history
    # the same increments (CETOL picks them from the same viscous strain rates, to round-off)
    assert f.increments == h.increments and np.abs(F.t - H.t).max() <= ROUND_OFF

    def rel(a, b):
        return float(np.abs(a - b).max() / np.abs(b).max())

    assert rel(F.plate_RF2, 2.0 * H.plate_RF2) <= ROUND_OFF
    assert rel(F.plate_U2, H.plate_U2) <= ROUND_OFF
    for sensor in ("surface", "above_bone"):
        assert rel(F.sensors[sensor]["LE22"], H.sensors[sensor]["LE22"]) <= ROUND_OFF, sensor
    assert np.abs(F.contact_half_width - H.contact_half_width).max() <= ROUND_OFF * H.contact_half_width.max()
    assert H.plate_RF2.max() > 1.0  # a real press: several newtons on the half section

r"""Layered models (``[[geometry.layers]]``, ``[material.regions]``): several materials assembled
by one composite assembler.

* A block of two layers of the same material is the one-material block: the same mesh (the layer
  interface on a node line of the one-layer mesh), the same laws on a partition of the elements,
  only the order of the element sums differs: round-off (asserted 1e-10 relative, through the
  whole creep step with its CETOL-chosen increments).
* Series springs: two layers of different stiffness, laterally confined (u_x = 0 on both sides,
  roller bottom, frictionless plate): each layer is in homogeneous confined compression
  ``F = diag(1, l_k, 1)`` under the same nominal stress ``P = sigma_22(l_k)`` (J = l_k), the
  layers' shortenings add up to the plate U2: ``sum_k t_k (l_k - 1) = d``. Exact for these
  elements (the interface is a node line): asserted to round-off; at small strain the stiffness is
  the series closed form ``k = W T / (t_1/M_1 + t_2/M_2)``, ``M = K + 4 mu / 3`` (P-wave modulus).
* CETOL takes every viscoelastic material: a viscous layer below an elastic one sets the error.
* A layered fingertip: the mesh conforms to the interface (its nodes at the exact offset depth),
  each layer's area is Steiner's, and a mesh file with the same element regions and
  ``[material.regions]`` gives the same run to round-off.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from fingersim.api import run
from fingersim.case import parse_case
from fingersim.case.fe import Geometry
from fingersim.engine.fe.assembly import CompositeAssembler
from fingersim.engine.fe.newton import Solver
from fingersim.engine.fe.procedure import increment_error, viscous_error
from fingersim.errors import CaseError
from fingersim.materials import load_material
from fingersim.model.fe.build import build_fe_model, check_case
from fingersim.model.fe.geometry import ellipse_distance, element_areas, fingertip_mesh, quarter_perimeter
from fingersim.model.fe.io import write_msh

W, H, T = 4e-3, 4e-3, 0.01  # [m]
SOFT, STIFF = "human_fingertip_oprisan2016_lower", "human_fingertip_oprisan2016_upper"  # E = 0.07, 0.2 MPa
ROUND_OFF = 1e-10


def block(layers=None, *, material="poly74_45_polyurethane", boundary=None, plate=None, procedure=None,
          sensors=None):
    geometry = {"variant": "block", "block_width": "4 mm", "block_height": "4 mm", "element_size": "0.5 mm",
                "out_of_plane_thickness": "10 mm"}
    if layers:
        geometry["layers"] = layers
    return parse_case({
        "engine": "fe", "geometry": geometry, "material": {"name": material},
        "boundary": boundary or [{"set": "bottom", "kind": "roller_y"}, {"set": "left", "kind": "roller_x"}],
        "plate": plate or {"control": "force", "time": ["0 s", "1 s", "3 s"], "force": ["0 N", "10 N", "10 N"]},
        "procedure": procedure or {"duration": "3 s", "tolerance": 1e-12},
        "output": {"sensors": sensors or {}},
    })


def rel(a, b):
    return float(np.abs(np.asarray(a) - np.asarray(b)).max() / np.abs(np.asarray(b)).max())


def test_two_layers_of_one_material_are_the_one_material_block():
    one = block()
    two = block([{"thickness": "1.5 mm", "name": "top"}, {}])
    m1, m2 = build_fe_model(one), build_fe_model(two)
    assert len(m2.regions) == 2 and m1.regions == ()
    assert np.abs(m1.mesh.nodes - m2.mesh.nodes).max() <= 1e-18 and np.array_equal(m1.mesh.elements, m2.mesh.elements)
    r1, r2 = run(one), run(two)
    h1, h2 = r1.history, r2.history
    assert len(h1.t) == len(h2.t) and len(h1.t) > 10
    for a, b in ((h2.plate_U2, h1.plate_U2), (h2.plate_RF2, h1.plate_RF2), (h2.t, h1.t),
                 (h2.sensors["surface"]["LE22"], h1.sensors["surface"]["LE22"])):
        assert rel(a, b) <= ROUND_OFF
    assert rel(r2.frames[-1].S, r1.frames[-1].S) <= ROUND_OFF


def principal_cauchy(stretches, law):
    lam = np.asarray(stretches, dtype=float)
    J = lam.prod()
    lb = J ** (-1.0 / 3.0) * lam
    dev = np.zeros(3)
    for m, al in zip(law.mu, law.alpha):
        p = lb ** al
        dev += 2.0 * m / al * (p - p.mean())
    return dev / J + 2.0 * (J - 1.0) / law.D[0]


def confined(l, law):
    """Nominal stress P22 [Pa] of confined compression F = diag(1, l, 1) (J = l: P22 = sigma_22)."""
    return principal_cauchy((1.0, l, 1.0), law)[1]


def series(d, t_top, t_bottom):
    """(P22 [Pa], l_top, l_bottom) of the two confined layers shortened by d [m] in all."""
    soft, stiff = load_material(SOFT), load_material(STIFF)

    def stretch(p, law):
        return brentq(lambda l: confined(l, law) - p, 0.3, 1.0 + 1e-12, xtol=1e-16, rtol=1e-15)

    def shortening(p):
        return t_top * (stretch(p, soft) - 1.0) + t_bottom * (stretch(p, stiff) - 1.0) - d

    p = brentq(shortening, confined(0.5, soft), -1e-12, xtol=1e-14, rtol=1e-15)
    return p, stretch(p, soft), stretch(p, stiff)


def series_case(d):
    return block([{"thickness": "1.5 mm", "material": SOFT}, {"material": STIFF}],
                 boundary=[{"set": "bottom", "kind": "roller_y"}, {"set": "left", "kind": "roller_x"},
                           {"set": "right", "kind": "roller_x"}],
                 plate={"control": "displacement", "time": ["0 s", "1 s"], "displacement": ["0 m", f"{d!r} m"],
                        "force": None},
                 procedure={"duration": "1 s", "initial_increment": "0.5 s", "max_increment": "0.5 s",
                            "tolerance": 1e-12},
                 sensors={"in_top": ["2 mm", "3.5 mm"], "in_bottom": ["2 mm", "1 mm"], "interface": ["2 mm", "2.5 mm"]})


def test_two_confined_layers_are_series_springs():
    d = -0.4e-3
    result = run(series_case(d))
    h = result.history
    p, l_top, l_bottom = series(d, 1.5e-3, 2.5e-3)
    assert l_top < l_bottom < 1.0  # the soft layer takes more of the shortening
    assert rel(h.plate_RF2[-1], -p * W * T) <= ROUND_OFF
    assert rel(h.sensors["in_top"]["LE22"][-1], math.log(l_top)) <= ROUND_OFF
    assert rel(h.sensors["in_bottom"]["LE22"][-1], math.log(l_bottom)) <= ROUND_OFF
    assert rel(h.sensors["interface"]["U2"][-1], 2.5e-3 * (l_bottom - 1.0)) <= ROUND_OFF


def test_the_small_strain_stiffness_of_the_layers_is_the_series_spring():
    d = -4e-9  # 1e-6 of the height: linear
    h = run(series_case(d)).history
    moduli = []
    for name in (SOFT, STIFF):
        law = load_material(name)
        moduli.append(law.K0 + 4.0 / 3.0 * law.mu0)
    k = W * T / (1.5e-3 / moduli[0] + 2.5e-3 / moduli[1])  # [N/m]
    assert h.plate_RF2[-1] / -d == pytest.approx(k, rel=1e-5)


def test_cetol_takes_every_viscoelastic_material():
    # elastic on top, the viscous polyurethane below: the error is the polyurethane's
    case = block([{"thickness": "2 mm", "material": STIFF}, {"material": "poly74_45_polyurethane"}],
                 plate={"control": "force", "time": ["0 s", "1 s", "3 s"], "force": ["0 N", "1 N", "1 N"]})
    model = build_fe_model(case)
    solver = Solver(model, case.procedure)
    assert isinstance(solver.asm, CompositeAssembler) and solver.asm.viscous
    state = solver.new_state()
    new, *_ = solver.increment(state, 0.1, 0.1)
    prony = model.regions[1].material
    els = model.regions[1].elements
    err = increment_error(solver.asm, state.visc, new.visc, 0.1)
    assert err > 0.0 and err == viscous_error(prony, state.visc[els], new.visc[els], 0.1)
    assert new.visc.shape[2] == prony.state_rows
    # CETOL cuts the increments down for the viscous layer: tighter means more increments
    loose = run(case.replace({"procedure.cetol": 1e3})).history
    tight = run(case.replace({"procedure.cetol": 1e-4})).history
    assert len(tight.t) > len(loose.t) + 5


FINGERTIP = {"contact_size": "0.5 mm", "n_through": 6,
             "layers": [{"thickness": "1 mm", "name": "epidermis", "material": STIFF}, {"name": "dermis"}]}


def test_the_layered_fingertip_mesh_conforms_to_the_interface():
    g = Geometry(**FINGERTIP)
    mesh = fingertip_mesh(g)
    assert mesh.info["n_through_layers"] == (2, 4)
    area = element_areas(mesh)
    epi, der = mesh.element_sets["epidermis"], mesh.element_sets["dermis"]
    assert np.array_equal(np.sort(np.concatenate([epi, der])), np.arange(mesh.n_elem))
    # Steiner: the strip between the offsets d0 and d1 of the 5 x 4 mm bone has area
    # (d1 - d0) L + (pi / 4) (d1^2 - d0^2), L the bone's quarter perimeter
    L = quarter_perimeter(5e-3, 4e-3)
    for ids, d0, d1 in ((epi, 2e-3, 3e-3), (der, 0.0, 2e-3)):
        assert area[ids].sum() == pytest.approx((d1 - d0) * L + math.pi / 4 * (d1 ** 2 - d0 ** 2), rel=1e-5)
    # the interface: the nodes shared by the two layers lie on the offset at 2 mm from the bone
    shared = np.intersect1d(np.unique(mesh.elements[epi]), np.unique(mesh.elements[der]))
    q = mesh.nodes[shared]
    dist = ellipse_distance(q, 5e-3, 4e-3, np.arctan2(q[:, 1] / 4e-3, q[:, 0] / 5e-3))
    assert np.abs(dist - 2e-3).max() <= 1e-3 * 3e-3  # the offset spline's tolerance (OFFSET_TOLERANCE t)
    assert len(shared) == 2 * mesh.info["n_arc"] + 1


def fingertip_press(geometry, material=None):
    return parse_case({"engine": "fe", "geometry": geometry, "material": material or {"name": "gls40_silicone"},
                       "plate": {"control": "force", "time": ["0 s", "0.5 s"], "force": ["0 N", "3 N"]},
                       "procedure": {"duration": "0.5 s", "tolerance": 1e-12}})


def test_a_mesh_file_with_material_regions_is_the_layered_fingertip(tmp_path):
    layered = fingertip_press(FINGERTIP)
    mesh = fingertip_mesh(layered.geometry)
    path = write_msh(mesh, tmp_path / "layered.msh")
    from_file = fingertip_press({"mesh_file": str(path)},
                                {"name": "gls40_silicone", "regions": {"epidermis": STIFF, "dermis": "gls40_silicone"}})
    a, b = run(layered).history, run(from_file).history
    assert rel(b.plate_U2, a.plate_U2) <= ROUND_OFF and rel(b.plate_RF2, a.plate_RF2) <= ROUND_OFF
    assert rel(b.sensors["surface"]["LE22"], a.sensors["surface"]["LE22"]) <= ROUND_OFF
    assert a.plate_RF2[-1] == pytest.approx(3.0, rel=1e-9)
    # the regions must name the file's regions, cover every element, each once
    for regions, field, words in (
            ({"epidermis": STIFF, "dermiss": STIFF}, "material.regions", "dermis, epidermis, skin"),
            ({"epidermis": STIFF}, "material.regions", "in none of"),
            ({"skin": STIFF, "dermis": STIFF}, "material.regions.dermis", "region 'skin' too"),
            ({"skin": "no_such_material"}, "material.regions.skin", "a material file or one of")):
        with pytest.raises(CaseError) as err:
            build_fe_model(fingertip_press({"mesh_file": str(path)}, {"regions": regions}))
        assert err.value.field == field and words in str(err.value), str(err.value)


@pytest.mark.parametrize("doc, field, words", [
    ({"geometry": {"layers": [{"thickness": "2 mm"}, {"thickness": "2 mm"}]}}, "geometry.layers[1].thickness",
     "thicker than skin_thickness"),
    ({"geometry": {"variant": "block", "block_height": "4 mm", "layers": [{"thickness": "5 mm"}]}},
     "geometry.layers[0].thickness", "thicker than block_height"),
    ({"geometry": {"layers": [{"thickness": "1 mm"}, {"thickness": "1 mm"}]}}, "geometry.layers[1].thickness",
     "less than skin_thickness"),
    ({"geometry": {"layers": [{}, {"thickness": "1 mm"}]}}, "geometry.layers[0].thickness", "the last"),
    ({"geometry": {"layers": [{"thickness": "1 mm", "name": "skin"}, {}]}}, "geometry.layers[0].name", "its own"),
    ({"geometry": {"layers": [{"name": "a b"}]}}, "geometry.layers[0].name", "letters"),
    ({"geometry": {"mesh_file": "x.msh", "layers": [{}]}}, "geometry.layers", "material.regions"),
    ({"geometry": {"variant": "block", "section": "full"}}, "geometry.section", "the block is meshed whole"),
])
def test_bad_layers_are_one_line_errors(doc, field, words):
    with pytest.raises(CaseError) as err:
        parse_case({"engine": "fe", **doc})
    assert err.value.field == field and words in str(err.value) and "\n" not in str(err.value)


@pytest.mark.parametrize("doc, field", [
    ({"geometry": {"layers": [{"thickness": "1 mm", "material": "no_such"}, {}]}}, "geometry.layers[0].material"),
    ({"material": {"regions": {"skin": STIFF}}}, "material.regions"),
    ({"geometry": {"variant": "block", "element_size": "20 mm"}}, "geometry.element_size"),
    ({"geometry": {"variant": "block"}, "boundary": [{"set": "base", "kind": "fixed"}]}, "boundary[0].set"),
])
def test_layer_materials_and_block_sizes_are_checked_before_a_run(doc, field):
    with pytest.raises(CaseError) as err:
        check_case(parse_case({"engine": "fe", **doc}))
    assert err.value.field == field

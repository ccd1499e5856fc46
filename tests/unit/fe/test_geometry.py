"""Fingertip mesh (fingersim.model.fe.geometry): ordering, Jacobians, exact area, sets, sensors, sizes.

References are independent of the mesher: the exact skin area from Green's theorem on the
exact curves (and the closed-form Steiner formula), node positions from the exact ellipse and
its offset (distance by dense sampling, not the module's Newton), Abaqus ordering checked
geometrically (corners counter-clockwise, each mid-side node at the middle of its edge).
"""
from __future__ import annotations

import math

import gmsh
import numpy as np
import pytest
from scipy.spatial import cKDTree
from scipy.special import ellipe

from fingersim.case import parse_case
from fingersim.case.fe import Geometry
from fingersim.errors import CaseError
from fingersim.model.fe.geometry import (
    FACES,
    MAX_GROWTH,
    OFFSET_TOLERANCE,
    arc_layout,
    bone_length,
    boundary_faces,
    check_geometry,
    element_areas,
    fingertip_mesh,
    gauss_points,
    geometry_for_dof,
    jacobian_determinants,
    mesh_dof,
    rectangle_mesh,
    shape_gradients,
    skin_area,
    surface_length,
    tributary_lengths,
)
from fingersim.model.fe.mesh import Mesh

mm = 1e-3

# small meshes: 4 elements through the skin (the case's default takes them from contact_size)
CASES = {
    "uniform_t3_CPE8": dict(n_through=4),
    "uniform_t3_CPE6": dict(element="CPE6", n_through=4),
    "uniform_t1_CPE8": dict(skin_thickness="1 mm", n_through=4),
    "uniform_t5_CPE6": dict(skin_thickness="5 mm", element="CPE6", n_through=4),
    "fixed_t3_CPE8": dict(variant="fixed_outer", n_through=4),
    "fixed_t5_CPE6": dict(variant="fixed_outer", skin_thickness="5 mm", element="CPE6", n_through=4),
    # an elongated outer ellipse (b^2/a = 4.9 mm), finer mesh
    "fixed_ellipse_CPE8": dict(variant="fixed_outer", outer_half_width="10 mm", outer_height="7 mm",
                               skin_thickness="4 mm", refinement=2.0, n_through=4),
    # a bone taller than wide, n_through from contact_size (the case's default)
    "uniform_tall_CPE8": dict(bone_half_width="4 mm", bone_height="6 mm", contact_size="0.5 mm"),
}


@pytest.fixture(scope="module")
def meshes() -> dict[str, tuple[Geometry, Mesh]]:
    out = {}
    for name, kw in CASES.items():
        p = Geometry(**kw)
        out[name] = (p, fingertip_mesh(p))
    return out


@pytest.fixture(params=list(CASES))
def case(request, meshes):
    return meshes[request.param]


# -- independent references ------------------------------------------------------------------

def exact_curves(p: Geometry, n: int = 200001):
    """Bone and surface points (n, 2) of the exact curves, from the symmetry line to the base."""
    th = np.linspace(math.pi / 2, 0.0, n)
    if p.variant == "uniform_skin":
        a, b, d_bone, d_surf = p.bone_half_width, p.bone_height, 0.0, p.skin_thickness
    else:
        a, b, d_bone, d_surf = p.outer_half_width, p.outer_height, -p.skin_thickness, 0.0
    g = np.sqrt(a * a * np.sin(th) ** 2 + b * b * np.cos(th) ** 2)
    nx, ny = b * np.cos(th) / g, a * np.sin(th) / g

    def curve(d):
        return np.column_stack([a * np.cos(th) + d * nx, b * np.sin(th) + d * ny])

    return curve(d_bone), curve(d_surf)


def area_under(curve: np.ndarray) -> float:
    """Area between a curve from (0, y0) to (x1, 0) and the axes: Green, 1/2 |integral x dy - y dx|."""
    x, y = curve[:, 0], curve[:, 1]
    return 0.5 * abs(np.sum(x[:-1] * y[1:] - x[1:] * y[:-1]))


def distance_to(points: np.ndarray, curve: np.ndarray) -> np.ndarray:
    """Distance of points (k, 2) to a densely sampled curve (n, 2) (nearest sample + segment)."""
    _, i = cKDTree(curve).query(points)
    best = np.full(len(points), np.inf)
    for j in (i - 1, i):
        j = np.clip(j, 0, len(curve) - 2)
        a, b = curve[j], curve[j + 1]
        ab = b - a
        s = np.clip(np.sum((points - a) * ab, axis=1) / np.sum(ab * ab, axis=1), 0.0, 1.0)
        best = np.minimum(best, np.linalg.norm(points - (a + s[:, None] * ab), axis=1))
    return best


def bone_top(p: Geometry) -> float:
    return p.bone_height if p.variant == "uniform_skin" else p.outer_height - p.skin_thickness


# -- shape functions and quadrature ------------------------------------------------------------

@pytest.mark.parametrize("kind", ["CPE8", "CPE6"])
def test_shape_gradients_partition_of_unity_and_affine_maps(kind):
    ref = {
        "CPE8": np.array([[-1, -1], [1, -1], [1, 1], [-1, 1], [0, -1], [1, 0], [0, 1], [-1, 0]], float),
        "CPE6": np.array([[0, 0], [1, 0], [0, 1], [0.5, 0], [0.5, 0.5], [0, 0.5]], float),
    }[kind]
    xi, w = gauss_points(kind)
    dn = shape_gradients(kind, xi)
    np.testing.assert_allclose(dn.sum(axis=1), 0.0, atol=1e-14)  # sum_a N_a = 1
    np.testing.assert_allclose(np.einsum("ai,qaj->qij", ref, dn), np.broadcast_to(np.eye(2), (len(xi), 2, 2)),
                               atol=1e-14)  # reproduces x = xi
    assert w.sum() == pytest.approx(4.0 if kind == "CPE8" else 0.5, rel=1e-14)
    # finite-difference check of the gradients against the shape functions themselves
    def shape(x):
        s, t = x
        if kind == "CPE8":
            c = ref[:4]
            n = [0.25 * (1 + s * cs) * (1 + t * ct) * (s * cs + t * ct - 1) for cs, ct in c]
            n += [0.5 * (1 - s * s) * (1 - t), 0.5 * (1 + s) * (1 - t * t), 0.5 * (1 - s * s) * (1 + t),
                  0.5 * (1 - s) * (1 - t * t)]
            return np.array(n)
        l1 = 1 - s - t
        return np.array([l1 * (2 * l1 - 1), s * (2 * s - 1), t * (2 * t - 1), 4 * l1 * s, 4 * s * t, 4 * t * l1])

    h = 1e-6
    for q, x in enumerate(xi):
        for j in range(2):
            e = np.zeros(2)
            e[j] = h
            np.testing.assert_allclose((shape(x + e) - shape(x - e)) / (2 * h), dn[q, :, j], atol=1e-8)
    # an affine element: det J = area ratio, area exact
    A = np.array([[2.0, 0.5], [-0.3, 1.5]])
    nodes = ref @ A.T + [1.0, 2.0]
    m = Mesh(nodes=nodes, elements=np.arange(len(ref))[None, :], kind=kind)
    np.testing.assert_allclose(jacobian_determinants(m), np.linalg.det(A), rtol=1e-13)
    assert element_areas(m)[0] == pytest.approx(np.linalg.det(A) * w.sum(), rel=1e-13)


# -- the mesh --------------------------------------------------------------------------------

def test_abaqus_node_ordering(case):
    p, m = case
    x = m.nodes[m.elements]  # (ne, nen, 2)
    nc = 4 if m.kind == "CPE8" else 3
    corners = x[:, :nc]
    nxt = np.roll(corners, -1, axis=1)
    area2 = np.sum(corners[:, :, 0] * nxt[:, :, 1] - nxt[:, :, 0] * corners[:, :, 1], axis=1)
    assert np.all(area2 > 0), "corners counter-clockwise"
    for k in range(nc):  # mid-side node nc+k is on edge k -> k+1
        a, b, mid = x[:, k], x[:, (k + 1) % nc], x[:, nc + k]
        length = np.linalg.norm(b - a, axis=1)
        off = np.linalg.norm(mid - 0.5 * (a + b), axis=1)
        assert np.all(off < 0.05 * length)
    assert m.elements.dtype == np.int64
    assert m.elements.shape[1] == (8 if p.element == "CPE8" else 6)


def test_positive_jacobian_at_all_gauss_points(case):
    p, m = case
    det = jacobian_determinants(m)
    assert det.shape == (m.n_elem, 9 if m.kind == "CPE8" else 6)
    assert det.min() > 0.0


def test_compact_numbering(case):
    _, m = case
    used = np.unique(m.elements)
    np.testing.assert_array_equal(used, np.arange(m.n_node))
    # no two nodes at the same place
    assert len(cKDTree(m.nodes).query_pairs(1e-9 * mm)) == 0


def test_area_is_the_exact_skin_area(case):
    p, m = case
    bone, surf = exact_curves(p)
    green = abs(area_under(surf) - area_under(bone))
    t = p.skin_thickness
    a, b = (p.bone_half_width, p.bone_height) if p.variant == "uniform_skin" else (p.outer_half_width, p.outer_height)
    steiner = t * a * ellipe(1 - (b / a) ** 2) + (1 if p.variant == "uniform_skin" else -1) * math.pi * t * t / 4
    assert green == pytest.approx(steiner, rel=1e-8)  # the formula itself
    for curve, length in ((bone, bone_length(p)), (surf, surface_length(p))):
        assert np.sum(np.linalg.norm(np.diff(curve, axis=0), axis=1)) == pytest.approx(length, rel=1e-9)
    assert skin_area(p) == pytest.approx(steiner, rel=1e-12)
    # the mesh: the offset spline error bounds the area error (plus the quadratic boundary)
    bound = m.info["offset_error"] * surface_length(p) + 1e-5 * steiner
    assert abs(element_areas(m).sum() - steiner) <= bound
    assert abs(element_areas(m).sum() / steiner - 1) < 1e-4


def test_offset_error_below_tolerance(case):
    p, m = case
    t = p.skin_thickness
    assert m.info["offset_error"] < OFFSET_TOLERANCE * t
    bone, surf = exact_curves(p)
    # every node of the bone and surface sets lies on its exact curve
    assert distance_to(m.nodes[m.node_sets["bone"]], bone).max() < OFFSET_TOLERANCE * t
    assert distance_to(m.nodes[m.node_sets["surface"]], surf).max() < OFFSET_TOLERANCE * t
    exact = surf if p.variant == "fixed_outer" else bone  # the ellipse itself: to round-off
    name = "surface" if p.variant == "fixed_outer" else "bone"
    assert distance_to(m.nodes[m.node_sets[name]], exact).max() < 1e-6 * t


def test_node_sets(case):
    p, m = case
    x = m.nodes
    t = p.skin_thickness
    n_t, n_a = m.info["n_through"], m.info["n_arc"]
    base, sym = m.node_sets["base"], m.node_sets["symmetry"]
    assert np.all(x[base, 1] == 0.0)
    x_bone = p.bone_half_width if p.variant == "uniform_skin" else p.outer_half_width - t
    assert x[base, 0].min() == pytest.approx(x_bone, rel=1e-12)
    assert x[base, 0].max() == pytest.approx(x_bone + t, rel=1e-12)
    assert np.all(x[sym, 0] == 0.0)
    assert x[sym, 1].min() == pytest.approx(bone_top(p), rel=1e-12)
    assert x[sym, 1].max() == pytest.approx(bone_top(p) + t, rel=1e-12)
    assert len(base) == len(sym) == 2 * n_t + 1
    assert len(m.node_sets["bone"]) == len(m.node_sets["surface"]) == 2 * n_a + 1
    # every node on x = 0 / y = 0 is in the set; sets sorted, unique
    np.testing.assert_array_equal(sym, np.flatnonzero(x[:, 0] == 0.0))
    np.testing.assert_array_equal(base, np.flatnonzero(x[:, 1] == 0.0))
    for ids in m.node_sets.values():
        np.testing.assert_array_equal(ids, np.unique(ids))
    # the four sets are exactly the boundary: every free face lies in one of them
    fn = m.elements[:, FACES[m.kind]]
    keys = np.sort(fn[..., :2].reshape(-1, 2), axis=1)
    _, inv, counts = np.unique(keys, axis=0, return_inverse=True, return_counts=True)
    free = fn.reshape(-1, 3)[counts[inv.ravel()] == 1]
    covered = np.zeros(len(free), dtype=bool)
    for ids in m.node_sets.values():
        covered |= np.isin(free, ids).all(axis=1)
    assert covered.all()
    assert len(free) == 2 * n_a + 2 * n_t
    np.testing.assert_array_equal(m.element_sets["skin"], np.arange(m.n_elem))


def test_sensors(case):
    p, m = case
    x = m.nodes
    t = p.skin_thickness
    s, ab = m.sensors["surface"], m.sensors["above_bone"]
    np.testing.assert_allclose(x[s], [0.0, bone_top(p) + t], atol=1e-12 * t)
    # the first node above the bone on x = 0: the mid-side node of the first element (CPE8 and CPE6)
    np.testing.assert_allclose(x[ab], [0.0, bone_top(p) + t / (2 * m.info["n_through"])], atol=1e-9 * t)
    on_axis = np.flatnonzero(x[:, 0] == 0.0)
    above = on_axis[x[on_axis, 1] > bone_top(p) * (1 + 1e-12)]
    assert ab == above[np.argmin(x[above, 1])]
    assert s in m.node_sets["surface"] and s in m.node_sets["symmetry"]
    assert ab in m.node_sets["symmetry"] and ab not in m.node_sets["bone"]


def test_refined_under_the_contact_and_graded(case):
    p, m = case
    _, _, faces = boundary_faces(m, "surface")
    x = m.nodes
    # chain from the base to the symmetry line (counter-clockwise round the skin)
    assert x[faces[0, 0], 1] == 0.0 and x[faces[-1, 1], 0] == 0.0
    size = np.linalg.norm(x[faces[:, 1]] - x[faces[:, 0]], axis=1)[::-1]  # from x = 0 to the base
    s_mid = np.cumsum(size) - 0.5 * size  # ~ arc length of the face centres
    h0 = p.contact_size / p.refinement
    zone = s_mid < p.refine_width
    assert zone.sum() >= 1
    assert np.all(size[zone] <= h0 * (1 + 1e-9))
    assert np.all(size[zone] >= 0.9 * h0)
    assert np.all(size[1:] / size[:-1] < MAX_GROWTH + 1e-6)  # graded, no jumps
    assert np.all(np.diff(size) > -1e-4 * h0)  # never shrinking toward the base (chords: to 1e-4)
    h1 = p.far_size / p.refinement
    if p.refine_width < surface_length(p) - 2 * h1:
        assert size[-1] == pytest.approx(h1, rel=0.2)
    assert m.info["contact_element_size"] == pytest.approx(size[0], rel=1e-3)


def test_faces_outward_normal(case):
    p, m = case
    _, _, faces = boundary_faces(m, "surface")
    x = m.nodes
    d = x[faces[:, 1]] - x[faces[:, 0]]
    n = np.column_stack([d[:, 1], -d[:, 0]])  # right of the edge: outward for a ccw element
    centre = 0.5 * (x[faces[:, 0]] + x[faces[:, 1]])
    assert np.all(np.sum(n * centre, axis=1) > 0)  # pointing away from the ellipse centre


def test_info_holds_the_parameters(case):
    p, m = case
    assert m.info["geometry"] == {k: getattr(p, k) for k in m.info["geometry"]}
    assert m.info["geometry"]["skin_thickness"] == p.skin_thickness
    assert m.n_dof == mesh_dof(p)  # the layout's count, without gmsh, is exact


def test_repeatable_silent_and_gmsh_left_clean(capfd):
    p = Geometry(skin_thickness="1 mm", n_through=4)
    m1 = fingertip_mesh(p)
    m2 = fingertip_mesh(p)
    np.testing.assert_array_equal(m1.nodes, m2.nodes)
    np.testing.assert_array_equal(m1.elements, m2.elements)
    assert not gmsh.isInitialized()
    out, err = capfd.readouterr()
    assert out == "" and err == ""


def test_a_callers_gmsh_session_is_kept():
    gmsh.initialize(readConfigFiles=False, interruptible=False)
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.model.add("mine")
        gmsh.option.setNumber("Mesh.ElementOrder", 1)
        fingertip_mesh(Geometry(skin_thickness="1 mm", element="CPE6", n_through=4))
        assert gmsh.isInitialized()
        assert gmsh.model.getCurrent() == "mine"
        assert gmsh.option.getNumber("Mesh.ElementOrder") == 1
    finally:
        gmsh.finalize()


# -- benchmark sizes ---------------------------------------------------------------------------

@pytest.mark.parametrize("element", ["CPE8", "CPE6"])
@pytest.mark.parametrize("target", [3_000, 13_000, 50_000])
def test_dof_targets(target, element):
    p = geometry_for_dof(target, skin_thickness="3 mm", element=element, n_through=4)
    assert p.skin_thickness == 3 * mm and p.element == element
    m = fingertip_mesh(p)
    assert m.n_dof == mesh_dof(p)
    assert abs(m.n_dof / target - 1) < 0.15
    assert jacobian_determinants(m).min() > 0
    # the sensors stay where they are at every size
    np.testing.assert_allclose(m.nodes[m.sensors["surface"]], [0.0, 7 * mm], atol=1e-15)


def test_refinement_scales_sizes():
    for n_through in (4, None):
        p1, p2 = Geometry(n_through=n_through), Geometry(n_through=n_through, refinement=2.0)
        assert arc_layout(p2).n_through == 2 * arc_layout(p1).n_through
        assert arc_layout(p2).h_contact == pytest.approx(arc_layout(p1).h_contact / 2)
        assert 3.5 < mesh_dof(p2) / mesh_dof(p1) < 4.5


# -- bad parameters ----------------------------------------------------------------------------

def checked(**kw) -> Geometry:
    """The geometry section of a case file holding ``kw``, validated, then checked for meshing."""
    g = parse_case({"engine": "fe", "geometry": kw}).geometry
    check_geometry(g)
    return g


@pytest.mark.parametrize("kw, field", [
    (dict(skin_thickness="-1 mm"), "geometry.skin_thickness"),
    (dict(skin_thickness=0.0), "geometry.skin_thickness"),
    (dict(skin_thickness=3e-3), "geometry.skin_thickness"),  # no unit
    (dict(bone_half_width="0 mm"), "geometry.bone_half_width"),
    (dict(bone_height="-4 mm"), "geometry.bone_height"),
    (dict(variant="thick"), "geometry.variant"),
    (dict(element="CPE4"), "geometry.element"),
    (dict(n_through=0), "geometry.n_through"),
    (dict(n_through=2.5), "geometry.n_through"),
    (dict(contact_size="0 mm"), "geometry.contact_size"),
    (dict(far_size="0.1 mm"), "geometry.far_size"),  # smaller than contact_size
    (dict(refine_width="-1 mm"), "geometry.refine_width"),
    (dict(refine_width="20 mm"), "geometry.refine_width"),  # longer than the surface
    (dict(contact_size="30 mm", far_size="30 mm"), "geometry.contact_size"),
    (dict(refinement=0.0), "geometry.refinement"),
    (dict(refinement="fine"), "geometry.refinement"),
    (dict(refinement=1e4), "geometry.refinement"),  # far too many nodes
    (dict(refinement=1e9), "geometry.refinement"),  # refused before laying out the arc
    (dict(contact_size="1e-9 m"), "geometry.contact_size"),  # a unit slip
    # inward offset beyond the smallest radius of curvature b^2/a = 3.6 mm of a 10 x 6 mm ellipse
    (dict(variant="fixed_outer", outer_half_width="10 mm", outer_height="6 mm", skin_thickness="4 mm"),
     "geometry.skin_thickness"),
    (dict(variant="fixed_outer", skin_thickness="8 mm"), "geometry.skin_thickness"),  # circle r = 8 mm
    # dimensions: finite, within 0.1 mm .. 10 cm (a fingertip; used by the variant or not)
    (dict(bone_height="1e308 m"), "geometry.bone_height"),
    (dict(bone_half_width="inf mm"), "geometry.bone_half_width"),
    (dict(skin_thickness="50 um"), "geometry.skin_thickness"),
    (dict(outer_height="2 m"), "geometry.outer_height"),
    # element sizes, blamed on the field written: the size, or refinement, or what bounds it
    (dict(contact_size="1e-12 m"), "geometry.contact_size"),  # 1e19 elements
    (dict(contact_size="1e-320 m"), "geometry.contact_size"),  # denormal
    (dict(refinement=1e-9), "geometry.refinement"),  # 250 km elements: a 16-DOF mesh otherwise
    (dict(far_size="1e308 m"), "geometry.far_size"),  # longer than the surface
    (dict(contact_size="2 mm"), "geometry.contact_size"),  # larger than far_size (the default)
    (dict(contact_size="5 mm", far_size="5 mm"), "geometry.contact_size"),  # thicker than the skin
    (dict(skin_thickness="0.2 mm"), "geometry.skin_thickness"),  # thinner than contact_size
    (dict(refine_width="0.1 mm"), "geometry.refine_width"),  # narrower than contact_size
    (dict(contact_size="1 mm", far_size="2 mm", refinement=0.25), "geometry.contact_size"),
    (dict(refinement=0.05), "geometry.refinement"),  # 5 mm elements in a 3 mm skin
    # too many elements: the driving field among those changed from their defaults
    (dict(n_through=100000), "geometry.n_through"),
    (dict(refinement=60), "geometry.refinement"),
    (dict(contact_size="0.01 mm", refinement=2), "geometry.contact_size"),
])
def test_bad_parameters_name_the_field(kw, field):
    with pytest.raises(CaseError) as exc:
        checked(**kw)
    assert exc.value.field == field
    assert field in str(exc.value)


@pytest.mark.parametrize("kw", [
    dict(),  # the case's defaults
    dict(refinement=0.5, n_through=2),  # the coarse mesh of the tests
    dict(skin_thickness="1 mm", refinement=0.25),  # h0 = t exactly
    dict(contact_size="0.5 mm", refine_width="0.5 mm"),  # h0 = refine_width exactly
    dict(skin_thickness="0.1 mm", contact_size="0.1 mm", far_size="0.5 mm"),  # the range's ends
    dict(variant="fixed_outer", outer_half_width="10 cm", outer_height="10 cm", skin_thickness="3 mm"),
])
def test_geometries_at_the_limits_are_accepted(kw):
    g = checked(**kw)
    assert arc_layout(g).n_arc >= 1


def test_a_bad_geometry_is_refused_before_meshing_and_by_a_run():
    from_case = parse_case({"engine": "fe", "geometry": {"refinement": 1e-9}}).geometry
    with pytest.raises(CaseError) as exc:
        fingertip_mesh(from_case)
    assert exc.value.field == "geometry.refinement"
    assert "250000 m" in str(exc.value)
    with pytest.raises(CaseError) as exc:
        mesh_dof(from_case)
    assert exc.value.field == "geometry.refinement"


def test_fixed_outer_just_below_the_curvature_limit_is_valid():
    p = Geometry(variant="fixed_outer", outer_half_width="10 mm", outer_height="6 mm", skin_thickness="3.5 mm",
                 n_through=4)
    m = fingertip_mesh(p)
    assert jacobian_determinants(m).min() > 0
    assert abs(element_areas(m).sum() / skin_area(p) - 1) < 1e-4


def test_for_dof_rejects_unknown_fields_and_bad_targets():
    with pytest.raises(CaseError) as exc:
        geometry_for_dof(3000, skin_thicknes="3 mm")
    assert exc.value.field == "geometry.skin_thicknes"
    with pytest.raises(CaseError) as exc:
        geometry_for_dof(3000, refinement=2.0)
    assert exc.value.field == "geometry.refinement"
    with pytest.raises(CaseError) as exc:
        geometry_for_dof(0)
    assert exc.value.field == "geometry.target_dof"


def test_not_a_geometry():
    with pytest.raises(CaseError) as exc:
        fingertip_mesh({"skin_thickness": 3e-3})
    assert exc.value.field == "geometry"


@pytest.mark.parametrize("kind", ["CPE8", "CPE6"])
def test_rectangle_mesh_sets_and_area(kind):
    m = rectangle_mesh(kind, 3, 2, 3e-3, 1e-3, distort=0.2)
    assert element_areas(m).sum() == pytest.approx(3e-6, rel=1e-12)  # straight boundary edges
    X = m.nodes
    assert np.allclose(X[m.node_sets["left"], 0], 0.0) and np.allclose(X[m.node_sets["top"], 1], 1e-3)
    assert len(m.node_sets["bottom"]) == 2 * 3 + 1
    with pytest.raises(CaseError):
        rectangle_mesh("CPE4", 1, 1)


# -- tributary lengths (the contact pressure's weights) ----------------------------------------

@pytest.mark.parametrize("kind", ["CPE8", "CPE6"])
def test_tributary_lengths_of_a_straight_edge_are_the_consistent_load(kind):
    """A straight quadratic face of length L: L/6 at each corner, 2L/3 at the mid-side node
    (int N_i ds of the quadratic shape functions), summed where faces meet."""
    nx, lx = 3, 3e-3
    m = rectangle_mesh(kind, nx, 2, lx, 1e-3)
    top = m.node_sets["top"]
    w = tributary_lengths(m, top, node_set="top")
    L = lx / nx
    k = np.rint(m.nodes[top, 0] / (0.5 * L)).astype(int)  # 0, 1, ..., 2 nx along the edge
    expected = np.where(k % 2 == 1, 2 * L / 3, np.where((k == 0) | (k == 2 * nx), L / 6, L / 3))
    np.testing.assert_allclose(w, expected, rtol=1e-13)
    assert w.sum() == pytest.approx(lx, rel=1e-13)


@pytest.mark.parametrize("kind", ["CPE8", "CPE6"])
def test_tributary_lengths_on_a_circular_arc_sum_to_the_arc_length(kind):
    """The outer surface of a fixed_outer fingertip with a circular outer profile (r = 8 mm,
    every surface node on the circle): the weights sum to the quarter circle's length pi r / 2,
    converging as h^4 (quadratic faces); the chords alone are 1e-3 short."""
    r = 8e-3
    errs = []
    for rho in (0.5, 1.0):
        m = fingertip_mesh(Geometry(variant="fixed_outer", outer_half_width="8 mm", outer_height="8 mm",
                                    skin_thickness="3 mm", n_through=4, element=kind, refinement=rho))
        surf = m.node_sets["surface"]
        np.testing.assert_allclose(np.hypot(*m.nodes[surf].T), r, rtol=1e-14)
        w = tributary_lengths(m, surf)
        assert np.all(w > 0)
        errs.append(abs(w.sum() / (math.pi * r / 2) - 1))
        _, _, faces = boundary_faces(m, "surface")
        chords = np.hypot(*(m.nodes[faces[:, 1]] - m.nodes[faces[:, 0]]).T).sum()
        assert chords / (math.pi * r / 2) - 1 < -1e-4
    # measured: 1.2e-6 (15 faces), 5.8e-8 (31 faces)
    assert errs[0] < 2e-6 and errs[1] < 1e-7
    assert math.log2(errs[0] / errs[1]) > 3.5


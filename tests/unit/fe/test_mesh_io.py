"""Mesh files (fingersim.model.fe.io): round trips, gmsh-made files, refusals, sensors."""
from __future__ import annotations

import re
from dataclasses import replace

import gmsh
import meshio
import numpy as np
import pytest

from fingersim.case.fe import Geometry
from fingersim.errors import CaseError
from fingersim.model.fe.geometry import _REVERSED, fingertip_mesh, jacobian_determinants
from fingersim.model.fe.io import check_mesh, read_mesh, sensor_at, with_sensors, write_msh
from fingersim.model.fe.mesh import Mesh

mm = 1e-3
BOUNDARY = ("base", "bone", "symmetry", "surface")


@pytest.fixture(scope="module", params=["CPE8", "CPE6"])
def mesh(request) -> Mesh:
    return fingertip_mesh(Geometry(element=request.param, skin_thickness="1 mm", n_through=4))


def same_mesh(a: Mesh, b: Mesh):
    assert a.kind == b.kind
    np.testing.assert_array_equal(a.nodes, b.nodes)
    np.testing.assert_array_equal(a.elements, b.elements)
    assert sorted(a.node_sets) == sorted(b.node_sets)
    for k in a.node_sets:
        np.testing.assert_array_equal(a.node_sets[k], b.node_sets[k])
    assert sorted(a.element_sets) == sorted(b.element_sets)
    for k in a.element_sets:
        np.testing.assert_array_equal(a.element_sets[k], b.element_sets[k])
    assert a.sensors == b.sensors


def to_meshio(m: Mesh, cell_type: str | None = None, **kw) -> meshio.Mesh:
    cell_type = cell_type or {"CPE8": "quad8", "CPE6": "triangle6"}[m.kind]
    return meshio.Mesh(np.column_stack([m.nodes, np.zeros(m.n_node)]), [(cell_type, m.elements)], **kw)


# -- round trips -------------------------------------------------------------------------------

@pytest.mark.parametrize("binary", [False, True])
def test_msh_round_trip_is_exact(mesh, tmp_path, binary):
    path = write_msh(mesh, tmp_path / "finger.msh", binary=binary)
    back = read_mesh(path, required_node_sets=BOUNDARY, required_element_sets=("skin",))
    same_mesh(mesh, back)
    assert back.info["source"] == str(path)


def test_gmsh_opens_the_written_file(mesh, tmp_path):
    path = write_msh(mesh, tmp_path / "finger.msh")
    gmsh.initialize(readConfigFiles=False, interruptible=False)
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.open(str(path))
        names = {gmsh.model.getPhysicalName(d, t) for d, t in gmsh.model.getPhysicalGroups()}
        assert names == {"skin", *BOUNDARY, "sensor:surface", "sensor:above_bone"}
        tags, _, _ = gmsh.model.mesh.getNodes()
        assert len(tags) == mesh.n_node
        etype = 16 if mesh.kind == "CPE8" else 9
        types, etags, _ = gmsh.model.mesh.getElements(2)
        assert list(types) == [etype] and len(etags[0]) == mesh.n_elem
        # the surface group as gmsh sees it: the nodes of the surface set
        for d, t in gmsh.model.getPhysicalGroups():
            if gmsh.model.getPhysicalName(d, t) == "surface":
                ids = np.asarray(gmsh.model.mesh.getNodesForPhysicalGroup(d, t)[0]) - 1
                np.testing.assert_array_equal(np.sort(ids), mesh.node_sets["surface"])
    finally:
        gmsh.finalize()


def test_a_node_set_that_is_not_a_curve_and_overlapping_sets(mesh, tmp_path):
    scattered = np.array([0, 5, mesh.n_node - 1])
    m = replace(mesh, node_sets={**mesh.node_sets, "probe": scattered},
                element_sets={"near": np.arange(3), "far": np.arange(3, mesh.n_elem)})
    back = read_mesh(write_msh(m, tmp_path / "a.msh"))
    same_mesh(m, back)
    # overlapping element sets, and elements in no set
    both = replace(mesh, element_sets={"a": np.arange(4, 9), "b": np.arange(2, 6), "all": np.arange(mesh.n_elem)})
    same_mesh(both, read_mesh(write_msh(both, tmp_path / "b.msh")))
    some = replace(mesh, element_sets={"a": np.arange(4, 9)})
    same_mesh(some, read_mesh(write_msh(some, tmp_path / "c.msh")))


def test_abaqus_deck_with_cpe_elements(mesh, tmp_path):
    path = tmp_path / "finger.inp"
    sets = dict(point_sets=dict(mesh.node_sets), cell_sets={"skin": [mesh.element_sets["skin"]]})
    meshio.write(path, to_meshio(mesh, **sets))
    path.write_text(re.sub(r"TYPE=\w+", f"TYPE={mesh.kind}", path.read_text()))  # as Abaqus/CAE names them
    back = read_mesh(path, required_node_sets=BOUNDARY)
    np.testing.assert_array_equal(back.elements, mesh.elements)
    np.testing.assert_allclose(back.nodes, mesh.nodes, rtol=1e-15)
    for k in BOUNDARY:
        np.testing.assert_array_equal(back.node_sets[k], mesh.node_sets[k])


def test_scale_reads_millimetres(mesh, tmp_path):
    in_mm = replace(mesh, nodes=mesh.nodes / mm)
    back = read_mesh(write_msh(in_mm, tmp_path / "mm.msh"), scale=mm)
    np.testing.assert_allclose(back.nodes, mesh.nodes, rtol=1e-14)


# -- files made by gmsh itself -------------------------------------------------------------------

def gmsh_square(path, *, order=2, incomplete=1, recombine=True, version=4.1, flip=False):
    """A 1 x 1 square meshed by gmsh with physical groups; written as `version`."""
    gmsh.initialize(readConfigFiles=False, interruptible=False)
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        geo = gmsh.model.geo
        pts = [geo.addPoint(x, y, 0) for x, y in [(0, 0), (1, 0), (1, 1), (0, 1)]]
        if flip:
            pts = pts[::-1]
        lines = [geo.addLine(pts[i], pts[(i + 1) % 4]) for i in range(4)]
        surf = geo.addPlaneSurface([geo.addCurveLoop(lines)])
        geo.synchronize()
        gmsh.model.addPhysicalGroup(2, [surf], name="skin")
        gmsh.model.addPhysicalGroup(1, [lines[0]], name="bottom")
        gmsh.model.addPhysicalGroup(1, [lines[0], lines[1]], name="two_sides")  # shares a curve
        gmsh.model.addPhysicalGroup(0, [pts[2]], name="sensor:corner")
        gmsh.option.setNumber("Mesh.ElementOrder", order)
        gmsh.option.setNumber("Mesh.SecondOrderIncomplete", incomplete)
        gmsh.option.setNumber("Mesh.MeshSizeMax", 0.3)
        gmsh.option.setNumber("Mesh.MshFileVersion", version)
        if recombine:
            gmsh.model.mesh.setRecombine(2, surf)
        gmsh.model.mesh.generate(2)
        gmsh.write(str(path))
    finally:
        gmsh.finalize()
    return path


@pytest.mark.parametrize("version", [2.2, 4.1])
@pytest.mark.parametrize("recombine", [True, False])
def test_reads_gmsh_files(tmp_path, version, recombine):
    path = gmsh_square(tmp_path / "sq.msh", version=version, recombine=recombine)
    m = read_mesh(path, required_node_sets=("bottom",), required_element_sets=("skin",))
    assert m.kind == ("CPE8" if recombine else "CPE6")
    assert np.all(jacobian_determinants(m) > 0)
    assert np.all(m.nodes[m.node_sets["bottom"], 1] == 0.0)
    assert len(m.node_sets["bottom"]) >= 3 and len(m.node_sets["bottom"]) % 2 == 1  # with mid-sides
    two = m.nodes[m.node_sets["two_sides"]]
    assert np.all((two[:, 1] == 0.0) | (two[:, 0] == 1.0))
    assert set(m.node_sets["bottom"]) < set(m.node_sets["two_sides"])  # a curve in two groups
    np.testing.assert_array_equal(m.nodes[m.sensors["corner"]], [1.0, 1.0])
    np.testing.assert_array_equal(m.element_sets["skin"], np.arange(m.n_elem))


def test_missing_region_names_file_and_region(tmp_path):
    path = gmsh_square(tmp_path / "sq.msh")
    with pytest.raises(CaseError) as exc:
        read_mesh(path, required_node_sets=("bottom", "surface"))
    assert str(path) in exc.value.field and exc.value.value == ["surface"]
    assert "bottom" in exc.value.allowed  # says what the file has
    with pytest.raises(CaseError) as exc:
        read_mesh(path, required_element_sets=("bone",))
    assert exc.value.value == ["bone"]


@pytest.mark.parametrize("kw, bad", [
    (dict(order=1), "quad"),
    (dict(order=1, recombine=False), "triangle"),
    (dict(order=2, incomplete=0), "quad9"),
])
def test_refuses_other_element_types(tmp_path, kw, bad):
    path = gmsh_square(tmp_path / "sq.msh", **kw)
    with pytest.raises(CaseError) as exc:
        read_mesh(path)
    assert str(path) in str(exc.value) and exc.value.value == bad
    assert "quad8" in exc.value.allowed and "triangle6" in exc.value.allowed


def test_refuses_mixed_kinds_and_3d_cells(tmp_path):
    pts = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [.5, 0, 0], [1, .5, 0], [.5, 1, 0], [0, .5, 0],
                    [2, 0, 0], [1.5, 0, 0], [1.5, .5, 0]], float)
    m = meshio.Mesh(pts, [("quad8", [[0, 1, 2, 3, 4, 5, 6, 7]]), ("triangle6", [[1, 8, 2, 9, 10, 5]])])
    meshio.write(tmp_path / "mixed.vtu", m)
    with pytest.raises(CaseError) as exc:
        read_mesh(tmp_path / "mixed.vtu")
    assert exc.value.value == ["quad8", "triangle6"]
    tet = meshio.Mesh(np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], float), [("tetra", [[0, 1, 2, 3]])])
    meshio.write(tmp_path / "tet.vtu", tet)
    with pytest.raises(CaseError) as exc:
        read_mesh(tmp_path / "tet.vtu")
    assert exc.value.value == "tetra"


def test_refuses_inverted_elements_naming_them(mesh, tmp_path):
    el = mesh.elements.copy()
    el[7] = el[7][_REVERSED[mesh.kind]]  # element 7 clockwise
    path = tmp_path / "cw.vtu"
    meshio.write(path, to_meshio(replace(mesh, elements=el)))
    with pytest.raises(CaseError) as exc:
        read_mesh(path)
    assert exc.value.field.endswith("element 7") and str(path) in exc.value.field
    # a clockwise element can be renumbered on request
    fixed = read_mesh(path, reorient=True)
    np.testing.assert_array_equal(fixed.elements, mesh.elements)
    # a tangled one cannot: move a corner across the element
    nodes = mesh.nodes.copy()
    e = mesh.elements[3]
    nodes[e[0]] = nodes[e[2]] + 0.5 * (nodes[e[2]] - nodes[e[0]])
    meshio.write(path, to_meshio(replace(mesh, nodes=nodes)))
    with pytest.raises(CaseError) as exc:
        read_mesh(path, reorient=True)
    assert "element" in exc.value.field and "det J" in str(exc.value.value)


def test_repeated_and_twin_elements(mesh, tmp_path):
    path = tmp_path / "twin.vtu"
    bare = replace(mesh, element_sets={}, node_sets={}, sensors={})
    # an exact repeat (gmsh's MSH 2.2 for an element in two groups) is one element
    meshio.write(path, to_meshio(replace(mesh, elements=np.vstack([mesh.elements, mesh.elements[2:3]]))))
    same_mesh(bare, read_mesh(path))
    # the same nodes numbered from another corner: a second element on the same place
    rotate = [1, 2, 3, 0, 5, 6, 7, 4] if mesh.kind == "CPE8" else [1, 2, 0, 4, 5, 3]
    twin = mesh.elements[2][rotate]
    meshio.write(path, to_meshio(replace(mesh, elements=np.vstack([mesh.elements, twin]))))
    with pytest.raises(CaseError, match="same nodes") as exc:
        read_mesh(path)
    assert exc.value.field.endswith(f"element {mesh.n_elem}")


def test_refuses_unused_and_duplicate_nodes(mesh, tmp_path):
    extra = np.vstack([mesh.nodes, [[1.0, 1.0]]])
    path = tmp_path / "n.vtu"
    meshio.write(path, to_meshio(replace(mesh, nodes=extra)))
    with pytest.raises(CaseError, match="unused") as exc:
        read_mesh(path)
    assert str(mesh.n_node) in str(exc.value.value)
    # a duplicate: node i copied, one element switched to the copy
    i = int(mesh.elements[0, 0])
    dup = np.vstack([mesh.nodes, mesh.nodes[i]])
    el = mesh.elements.copy()
    el[0, 0] = mesh.n_node
    meshio.write(path, to_meshio(replace(mesh, nodes=dup, elements=el)))
    with pytest.raises(CaseError, match="both at") as exc:
        read_mesh(path)
    assert f"nodes {i} and {mesh.n_node}" in str(exc.value.value)


def test_refuses_non_planar_and_unreadable_files(mesh, tmp_path):
    m = to_meshio(mesh)
    m.points[0, 2] = 1e-3
    meshio.write(tmp_path / "z.vtu", m)
    with pytest.raises(CaseError, match="z = 0"):
        read_mesh(tmp_path / "z.vtu")
    (tmp_path / "junk.msh").write_text("not a mesh\n")
    with pytest.raises(CaseError) as exc:
        read_mesh(tmp_path / "junk.msh")
    assert "junk.msh" in exc.value.field
    with pytest.raises(CaseError, match="not found"):
        read_mesh(tmp_path / "absent.msh")
    with pytest.raises(CaseError):
        read_mesh(tmp_path / "z.vtu", scale=0.0)


def test_generated_meshes_pass_the_checks(mesh):
    assert check_mesh(mesh, "generated") is mesh


# -- sensors ---------------------------------------------------------------------------------

def test_sensor_at_any_depth(mesh):
    x = mesh.nodes
    top = x[mesh.sensors["surface"], 1]
    assert sensor_at(mesh, 0.0, top) == mesh.sensors["surface"]
    assert sensor_at(mesh, *x[mesh.sensors["above_bone"]]) == mesh.sensors["above_bone"]
    # at half depth on the symmetry line: the nearest node on x = 0
    i = sensor_at(mesh, 0.0, top - 0.5 * mm, name="mid")
    assert i in mesh.node_sets["symmetry"]
    sym = mesh.node_sets["symmetry"]
    assert i == sym[np.argmin(np.abs(x[sym, 1] - (top - 0.5 * mm)))]
    with pytest.raises(CaseError) as exc:
        sensor_at(mesh, 0.0, top + 5 * mm, name="plate")
    assert exc.value.field == "sensor.plate"
    with pytest.raises(CaseError):
        sensor_at(mesh, 0.0, top + 1e-6, tol=1e-9)


def test_with_sensors_returns_a_new_mesh(mesh):
    top = mesh.nodes[mesh.sensors["surface"], 1]
    m2 = with_sensors(mesh, {"deep": (0.0, top - 0.75 * mm), "node0": 0})
    assert m2 is not mesh and "deep" not in mesh.sensors
    assert m2.sensors["node0"] == 0 and m2.sensors["surface"] == mesh.sensors["surface"]
    assert m2.sensors["deep"] in mesh.node_sets["symmetry"]
    with pytest.raises(CaseError) as exc:
        with_sensors(mesh, {"bad": mesh.n_node})
    assert exc.value.field == "sensor.bad"
    with pytest.raises(CaseError):
        with_sensors(mesh, {"bad": "top"})

"""FE results (fingersim.results.fe, fingersim.post.fe_plots): files, round trips, refusals, figures.

A real fingertip mesh (3 mm skin) with a synthetic smooth indentation
u_y = -d(t) exp(-x^2/w^2) (y/h), and a synthetic creep-recovery history with a known recovery.
"""
from __future__ import annotations

import csv
import json
import math
import xml.etree.ElementTree as ET
from pathlib import Path

import h5py
import matplotlib.image as mpimg
import meshio
import numpy as np
import pytest

from fingersim.case.fe import Geometry
from fingersim.engine.fe.output import FEFrame, FEHistory, tensor_shear
from fingersim.errors import SimulationError
from fingersim.model.fe.geometry import element_areas, fingertip_mesh
from fingersim.post import fe_plots
from fingersim.post.fe_metrics import fe_summary, study_row
from fingersim.api import write, write_files
from fingersim.post.fe_plots import FIGURES
from fingersim.results.fe import FEResult, pvd_text, read_history, read_pvd, tensor9

mm = 1e-3
FRAME_TIMES = (0.0, 1.0, 6.0, 7.0, 17.0)
TAU = 0.3
W = 2.5 * mm  # width of the synthetic indentation [m]


class Case:
    name = "synthetic_fe"


@pytest.fixture(scope="module", params=["CPE8", "CPE6"])
def mesh(request):
    return fingertip_mesh(Geometry(skin_thickness="3 mm", element=request.param, n_through=4))


def depth(t):
    """Indentation depth d(t) [m]: the seed's force profile, 0.8 mm at full load."""
    return 0.8 * mm * np.clip(np.minimum(t, 7.0 - t), 0.0, 1.0)


def make_frame(mesh, t) -> FEFrame:
    X = mesh.nodes
    h = X[:, 1].max()
    d = float(depth(t))
    g = np.exp(-X[:, 0] ** 2 / W ** 2)
    u = np.column_stack([0.1 * d * g * X[:, 0] / W, -d * g * X[:, 1] / h])
    e22 = -d * g / h
    LE = np.column_stack([-0.5 * e22, e22, 0.2 * e22 * X[:, 0] / W, np.zeros(len(X))])
    S = np.column_stack([1e5 * LE[:, 0], 1e6 * e22, 2e5 * LE[:, 2], 0.5e6 * e22])
    surf = mesh.node_sets["surface"]
    cp = np.zeros(len(X))
    cp[surf] = 1e5 * (d / mm) * np.maximum(0.0, 1.0 - (X[surf, 0] / W) ** 2)
    copen = np.full(len(X), np.nan)
    copen[surf] = (h - X[surf, 1]) + 1e-4 * (cp[surf] == 0)
    return FEFrame(t, u, LE, S, cp, copen)


def make_history(t) -> FEHistory:
    n = len(t)
    F = 10.0 * np.clip(np.minimum(t, 7.0 - t), 0.0, 1.0)
    le = np.select([t <= 1.0, t <= 6.0, t <= 7.0],
                   [-0.10 * t, -(0.10 + 0.05 * (t - 1.0) / 5.0), -(0.15 - 0.05 * (t - 6.0))],
                   -0.10 * np.exp(-(t - 7.0) / TAU))
    sensors = {
        "surface": {"U2": -depth(t), "LE22": le, "S22": 1e6 * le},
        "above_bone": {"U2": -0.2 * depth(t), "LE22": 0.5 * le, "S22": 0.5e6 * le},
    }
    control = np.where(t < 7.0, 0, 2)
    return FEHistory(t=t, plate_U2=-depth(t), plate_RF2=F, plate_control=control, contact_force=F,
                     contact_half_width=W * F / 10.0, sensors=sensors,
                     newton_iterations=np.r_[0, np.full(n - 1, 4)], cutbacks=np.zeros(n, dtype=int))


def make_result(mesh, dt=0.02) -> FEResult:
    t = np.linspace(0.0, 17.0, round(17.0 / dt) + 1)
    hist = make_history(t)
    frames = [make_frame(mesh, x) for x in FRAME_TIMES]
    return FEResult(Case(), mesh, hist, frames, fe_summary(hist, frames, wall_time=3.5), "hash123", "9.9.9")


@pytest.fixture(scope="module")
def written(mesh, tmp_path_factory):
    res = make_result(mesh)
    out = tmp_path_factory.mktemp(f"fe_{mesh.kind}")
    (out / "fields").mkdir()
    (out / "fields" / "frame_0099.vtu").write_text("stale")  # from an earlier, longer run
    (out / "fields" / "notes.txt").write_text("mine")  # not a frame file: left alone
    paths = write_files(res, out, figures=True)
    return res, out, paths


# -- histories ---------------------------------------------------------------------------------------

def test_csv_header_names_units_and_values(written):
    res, out, _ = written
    with open(out / "history.csv", newline="") as f:
        rows = list(csv.reader(f))
    header = rows[0]
    assert header == [
        "time [s]", "U2_plate [m]", "RF2_plate [N]",
        "U2_surface [m]", "LE22_surface [-]", "S22_surface [Pa]",
        "U2_above_bone [m]", "LE22_above_bone [-]", "S22_above_bone [Pa]",
        "contact_force [N]", "contact_half_width [m]",
        "control_plate [0 force/1 displacement/2 released]", "newton_iterations [-]", "cutbacks [-]",
    ]
    assert "," not in "".join(header)  # a plain split(",") reads it too
    assert len(rows) == res.history.n + 1
    data = np.array(rows[1:], dtype=float)
    h = res.history
    np.testing.assert_array_equal(data[:, 0], h.t)  # repr round-trips exactly
    np.testing.assert_array_equal(data[:, 4], h.sensors["surface"]["LE22"])
    np.testing.assert_array_equal(data[:, 11], h.plate_control)
    assert rows[1][11] == "0" and rows[-1][11] == "2"  # integers, not floats


def test_h5_attributes_units_and_round_trip(written):
    res, out, _ = written
    with h5py.File(out / "history.h5") as f:
        assert f.attrs["engine"] == "fe"
        assert f.attrs["case_hash"] == "hash123"
        assert f.attrs["case_name"] == "synthetic_fe"
        assert f.attrs["fingersim_version"] == "9.9.9"
        assert "m" in f.attrs["units"] and "Pa" in f.attrs["units"]
        assert f.attrs["element"] == res.mesh.kind
        for name, unit in (("time", "s"), ("plate_U2", "m"), ("plate_RF2", "N"), ("contact_half_width", "m"),
                           ("plate_control", "-"), ("frame_time", "s")):
            assert f[name].attrs["unit"] == unit, name
        for q, unit in (("U2", "m"), ("LE22", "-"), ("S22", "Pa")):
            assert f["sensors/surface"][q].attrs["unit"] == unit
        g = f["sensors/surface"]
        node = res.mesh.sensors["surface"]
        assert g.attrs["node"] == node and g.attrs["y [m]"] == res.mesh.nodes[node, 1]
        np.testing.assert_array_equal(f["frame_time"][()], FRAME_TIMES)
    back, attrs = read_history(out / "history.h5")
    assert list(back.sensors) == list(res.history.sensors)
    for name in ("t", "plate_U2", "plate_RF2", "plate_control", "contact_force", "newton_iterations"):
        np.testing.assert_array_equal(getattr(back, name), getattr(res.history, name))
    np.testing.assert_array_equal(back.sensors["above_bone"]["S22"], res.history.sensors["above_bone"]["S22"])
    assert attrs["engine"] == "fe"


def test_summary_json_has_metrics_units_and_provenance(written):
    res, out, _ = written
    s = json.loads((out / "summary.json").read_text(), parse_constant=lambda c: pytest.fail(f"{c} in JSON"))
    assert s["engine"] == "fe" and s["case"] == "synthetic_fe" and s["case_hash"] == "hash123"
    assert s["fingersim_version"] == "9.9.9"
    rec = s["sensors"]["surface"]["recovery"]
    assert rec["release"]["recovery_time"] == pytest.approx(TAU * math.log(10.0), abs=2e-4)
    assert rec["unload_start"]["recovery_time"] == pytest.approx(TAU * math.log(10.0 * 0.10 / 0.15), abs=2e-4)
    assert s["units"]["recovery_time"] == "s" and s["units"]["residual_LE22"] == "-"
    assert s["units"]["peak_CPRESS"] == "Pa" and s["units"]["wall_time"] == "s"
    assert s["peak_CPRESS"] == pytest.approx(1e5 * 0.8)


# -- fields ------------------------------------------------------------------------------------------

def test_vtu_round_trip(written):
    res, out, _ = written
    mesh = res.mesh
    cell = {"CPE8": "quad8", "CPE6": "triangle6"}[mesh.kind]
    assert meshio._vtk_common.meshio_to_vtk_type[cell] == {"CPE8": 23, "CPE6": 22}[mesh.kind]
    for k, fr in enumerate(res.frames):
        m = meshio.read(out / "fields" / f"frame_{k:04d}.vtu")
        assert [c.type for c in m.cells] == [cell]
        np.testing.assert_array_equal(m.cells[0].data, mesh.elements)
        np.testing.assert_array_equal(m.points[:, :2], mesh.nodes)
        assert np.all(m.points[:, 2] == 0)
        pd = m.point_data
        assert pd["U"].shape == (mesh.n_node, 3)
        np.testing.assert_array_equal(pd["U"][:, :2], fr.u)
        assert np.all(pd["U"][:, 2] == 0)
        np.testing.assert_array_equal(pd["LE"], tensor9(fr.LE))
        np.testing.assert_array_equal(pd["S"].reshape(-1, 3, 3)[:, 1, 1], fr.S[:, 1])
        np.testing.assert_array_equal(pd["LE"].reshape(-1, 3, 3)[:, 0, 1], fr.LE[:, 2])  # tensor shear
        np.testing.assert_array_equal(pd["LE12"], 2.0 * fr.LE[:, 2])  # engineering, as Abaqus
        for i, name in enumerate(("LE11", "LE22")):
            np.testing.assert_array_equal(pd[name], fr.LE[:, i])
        np.testing.assert_array_equal(pd["S22"], fr.S[:, 1])
        np.testing.assert_array_equal(pd["CPRESS"], fr.CPRESS)
        surf = mesh.node_sets["surface"]
        on = np.zeros(mesh.n_node, bool)
        on[surf] = True
        np.testing.assert_array_equal(pd["COPEN"][on], fr.COPEN[on])
        assert np.all(np.isnan(pd["COPEN"][~on]))
        np.testing.assert_array_equal(np.flatnonzero(pd["nset_surface"]), surf)
        assert np.all(m.cell_data["elset_skin"][0] == 1)
    # what ParaView reads beyond meshio: tensor component names, active attributes
    root = ET.parse(out / "fields" / "frame_0001.vtu").getroot()
    pdx = root.find("./UnstructuredGrid/Piece/PointData")
    assert (pdx.get("Scalars"), pdx.get("Vectors"), pdx.get("Tensors")) == ("LE22", "U", "S")
    le = [d for d in pdx.findall("DataArray") if d.get("Name") == "LE"][0]
    assert le.get("NumberOfComponents") == "9" and le.get("ComponentName4") == "YY"


def test_engineering_shear_converts_to_the_tensor_shear_frames_hold():
    eng = np.array([[0.1, -0.2, 0.06, 0.0]])
    t = tensor_shear(eng)
    np.testing.assert_array_equal(t, [[0.1, -0.2, 0.03, 0.0]])
    assert eng[0, 2] == 0.06  # a copy
    np.testing.assert_array_equal(tensor9(t).reshape(3, 3), [[0.1, 0.03, 0.0], [0.03, -0.2, 0.0], [0.0, 0.0, 0.0]])


def test_pvd_collection_lists_the_frames_with_their_times(written):
    res, out, _ = written
    root = ET.parse(out / "fields.pvd").getroot()
    assert root.tag == "VTKFile" and root.get("type") == "Collection"
    sets = root.findall("./Collection/DataSet")
    assert [float(d.get("timestep")) for d in sets] == list(FRAME_TIMES)
    assert [d.get("file") for d in sets] == [f"fields/frame_{k:04d}.vtu" for k in range(len(FRAME_TIMES))]
    for t, path in read_pvd(out / "fields.pvd"):
        assert path.is_file()
    # exact times survive (repr)
    text = pvd_text([(0.1 + 0.2, "a.vtu")])
    assert float(ET.fromstring(text.split("\n", 1)[1]).find("./Collection/DataSet").get("timestep")) == 0.1 + 0.2


def test_stale_frames_removed_other_files_kept_no_part_files(written):
    _, out, paths = written
    assert not (out / "fields" / "frame_0099.vtu").exists()
    assert (out / "fields" / "notes.txt").read_text() == "mine"
    assert not [p for p in out.rglob("*") if p.name.endswith(".part")]
    for p in paths:
        assert Path(p).is_file()


# -- figures ----------------------------------------------------------------------------------------

def non_trivial_png(path: Path, min_kb: float = 10.0):
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert path.stat().st_size > min_kb * 1024
    img = mpimg.imread(path)
    assert img.shape[0] > 200 and img.shape[1] > 300
    rgb = img[..., :3]
    assert rgb.std() > 0.05  # not a blank canvas
    q = (rgb * 255).astype(np.uint32).reshape(-1, 3)
    assert len(np.unique(q[:, 0] << 16 | q[:, 1] << 8 | q[:, 2])) > 50  # lines, colours, text


def test_figures_exist_and_are_non_trivial(written):
    _, out, _ = written
    for name in FIGURES:
        non_trivial_png(out / name)


def test_sub_triangles_split_the_quadratic_elements(mesh):
    tri = fe_plots.sub_triangles(mesh)
    per = {"CPE8": 6, "CPE6": 4}[mesh.kind]
    assert tri.shape == (per * mesh.n_elem, 3)
    x = mesh.nodes[tri]
    area = 0.5 * ((x[:, 1, 0] - x[:, 0, 0]) * (x[:, 2, 1] - x[:, 0, 1])
                  - (x[:, 2, 0] - x[:, 0, 0]) * (x[:, 1, 1] - x[:, 0, 1]))
    assert np.all(area > 0)  # counter-clockwise, none degenerate
    # straight sub-triangles vs curved elements: same area up to the chord error
    assert area.sum() == pytest.approx(element_areas(mesh).sum(), rel=2e-3)
    assert set(np.unique(tri)) == set(range(mesh.n_node))  # every node, mid-sides included


def test_study_figure(tmp_path):
    summary = fe_summary(make_history(np.linspace(0.0, 17.0, 341)))
    rows = []
    for mat, scale in (("silicone GLS 40", 1.0), ("polyurethane Poly 74-45", 3.0)):
        for thick in (1 * mm, 3 * mm, 5 * mm):
            row = study_row(summary, material=mat, skin_thickness=thick)
            row = {**row, "recovery_time_release": row["recovery_time_release"] * scale * thick / (3 * mm),
                   "residual_LE22": -0.005 * (scale - 1.0) / 2.0 - 1e-5}
            rows.append(row)
    rows[-1] = {**rows[-1], "recovery_time_release": None}  # not recovered within the run
    path = fe_plots.study_figure(rows, tmp_path / "study.png")
    non_trivial_png(path)
    assert not list(tmp_path.glob("*.part"))


# -- refusals ----------------------------------------------------------------------------------------

def test_nan_in_a_frame_is_refused_at_construction(mesh):
    fr = make_frame(mesh, 6.0)
    bad = fr.LE.copy()
    bad[17, 1] = np.nan
    with pytest.raises(SimulationError, match=r"LE at t = 6 s: 1 non-finite.*node 17, component 1"):
        FEFrame(6.0, fr.u, bad, fr.S, fr.CPRESS, fr.COPEN)
    u = fr.u.copy()
    u[3, 0] = np.inf
    with pytest.raises(SimulationError, match="frame u"):
        FEFrame(6.0, u, fr.LE, fr.S, fr.CPRESS, fr.COPEN)
    with pytest.raises(ValueError, match="shape"):
        FEFrame(6.0, fr.u, fr.LE[:, :3], fr.S, fr.CPRESS, fr.COPEN)


def test_nan_set_after_construction_is_refused_before_anything_is_written(mesh, tmp_path):
    res = make_result(mesh, dt=0.1)
    res.frames[2].S[5, 1] = np.nan  # arrays are mutable: write() checks again
    out = tmp_path / "out"
    with pytest.raises(SimulationError, match="frame S at t = 6 s"):
        write(res, out, figures=False)
    assert not out.exists()  # nothing written, not even the directory
    res.frames[2].S[5, 1] = 0.0
    res.history.sensors["surface"]["LE22"][7] = np.nan
    with pytest.raises(SimulationError, match="history sensor surface LE22.*row 7"):
        write(res, out, figures=False)
    assert not out.exists()


def test_copen_nan_only_off_the_surface(mesh):
    fr = make_frame(mesh, 1.0)
    res = make_result(mesh, dt=0.5)
    node = int(mesh.node_sets["surface"][3])
    res.frames[1].COPEN[node] = np.nan
    with pytest.raises(SimulationError, match=f"COPEN at t = 1 s.*surface nodes, first at node {node}"):
        res.check()
    inside = int(np.setdiff1d(np.arange(mesh.n_node), mesh.node_sets["surface"])[0])
    assert np.isnan(fr.COPEN[inside])  # off the surface NaN is the convention


def test_history_is_validated():
    t = np.linspace(0.0, 1.0, 5)
    ok = make_history(t)
    with pytest.raises(SimulationError, match="history plate_RF2.*row 2"):
        FEHistory(t, ok.plate_U2, np.where(t == 0.5, np.nan, ok.plate_RF2), ok.plate_control, ok.contact_force,
                  ok.contact_half_width, ok.sensors, ok.newton_iterations, ok.cutbacks)
    with pytest.raises(ValueError, match="increase strictly"):
        FEHistory(t[::-1], ok.plate_U2, ok.plate_RF2, ok.plate_control, ok.contact_force,
                  ok.contact_half_width, ok.sensors, ok.newton_iterations, ok.cutbacks)
    with pytest.raises(ValueError, match="plate_control"):
        FEHistory(t, ok.plate_U2, ok.plate_RF2, np.full(5, 3), ok.contact_force,
                  ok.contact_half_width, ok.sensors, ok.newton_iterations, ok.cutbacks)
    with pytest.raises(ValueError, match="quantities"):
        FEHistory(t, ok.plate_U2, ok.plate_RF2, ok.plate_control, ok.contact_force, ok.contact_half_width,
                  {"surface": {"U2": t, "LE22": t}}, ok.newton_iterations, ok.cutbacks)


def test_frames_must_match_the_mesh_and_increase(mesh):
    res = make_result(mesh, dt=0.5)
    with pytest.raises(ValueError, match="not after"):
        FEResult(Case(), mesh, res.history, res.frames[::-1], res.summary, "h", "v")
    small = FEFrame(0.0, np.zeros((3, 2)), np.zeros((3, 4)), np.zeros((3, 4)), np.zeros(3), np.zeros(3))
    with pytest.raises(ValueError, match="nodes"):
        FEResult(Case(), mesh, res.history, [small], res.summary, "h", "v")

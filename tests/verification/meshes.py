"""Mesh files for the verification tests: a graded quadratic block written with gmsh.

:func:`graded_block` meshes the rectangle ``-W <= x <= W``, ``-D <= y <= 0`` (top surface at
y = 0, the contact side) with CPE8 elements: a structured box of uniform squares of side ``h``
[m] over ``|x| <= fine_half_width``, ``-fine_depth <= y <= 0`` (transfinite, an even number of
elements across: a corner node at x = 0, corner and mid-side nodes alternating along the
surface), and around it an unstructured all-quad region (gmsh's Frontal-Delaunay triangulation
paired into quads by Blossom; its quad-oriented variant left triangles here) whose element
size grows linearly with the distance from the box, from ``h`` to ``h_far`` [m] over the
distance ``(h_far - h) / growth``: ``growth`` [-] is the size increase per unit length, so
neighbouring elements differ by the factor ``1 + growth`` at most. The structured box keeps the
contact surface's nodes evenly spaced (the profiles are read node by node) and its elements
undistorted; the grading puts the far field, which only has to carry the load, in a few hundred
elements.

With ``axis_depth`` (and ``h_axis``) the block also has a fine band along the symmetry axis, for
reading the stresses under the contact: a line x = 0 from the box's bottom down to
``y = -axis_depth`` is embedded in the outer region with nodes every ``h_axis`` (corner and
mid-side nodes exactly on x = 0), and a second size field grows from ``h_axis`` on that line as
the first grows from ``h`` on the box. Without it the mesh is the one above, unchanged.

The file is gmsh MSH 2.2 written by :func:`fingersim.model.fe.io.write_msh`, read back by
:func:`fingersim.model.fe.io.read_mesh` as a case's ``geometry.mesh_file``. Node sets (1D
physical groups): ``surface`` (y = 0), ``bottom`` (y = -D), ``left``, ``right``; element set
``block`` (every element).
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from fingersim.model.fe.geometry import GMSH_QUAD8, gmsh_session, orient_counterclockwise
from fingersim.model.fe.io import write_msh
from fingersim.model.fe.mesh import Mesh


def graded_block(path: str | Path, *, half_width: float, depth: float, h: float, fine_half_width: float,
                 fine_depth: float, h_far: float, growth: float = 0.3, axis_depth: float | None = None,
                 h_axis: float | None = None) -> Mesh:
    """Write the graded block (module docstring) to ``path`` (.msh); return its mesh.

    Lengths in metres. ``fine_half_width`` and ``fine_depth`` are rounded up to whole elements
    of size ``h``; ``axis_depth`` (optional, with ``h_axis``) to whole elements of ``h_axis`` below
    the box."""
    nx = 2 * math.ceil(fine_half_width / h)  # elements across the box (even: a node at x = 0)
    ny = math.ceil(fine_depth / h)
    lf, df = 0.5 * nx * h, ny * h
    W, D = float(half_width), float(depth)
    if not (lf < W and df < D):
        raise ValueError(f"the fine box ({lf:g} x {df:g} m) must fit in the block ({W:g} x {D:g} m)")
    axis = axis_depth is not None
    if axis:
        if h_axis is None:
            raise ValueError("axis_depth needs h_axis")
        n_axis = max(1, math.ceil((float(axis_depth) - df) / h_axis))
        da = df + n_axis * h_axis
        if not da < D:
            raise ValueError(f"the axis band (to {da:g} m) must fit in the block ({D:g} m deep)")
    with gmsh_session("graded_block") as gmsh:
        for key, value in {"Mesh.Algorithm": 6, "Mesh.RecombineAll": 1, "Mesh.RecombinationAlgorithm": 1,
                           "Mesh.MeshSizeExtendFromBoundary": 0, "Mesh.MeshSizeFromPoints": 0,
                           "Mesh.MeshSizeFromCurvature": 0, "Mesh.Smoothing": 5}.items():
            gmsh.option.setNumber(key, value)
        geo = gmsh.model.geo
        p = {name: geo.addPoint(x, y, 0.0) for name, (x, y) in {
            "tl": (-W, 0.0), "fl": (-lf, 0.0), "fr": (lf, 0.0), "tr": (W, 0.0),
            "bl": (-W, -D), "br": (W, -D), "dl": (-lf, -df), "dr": (lf, -df)}.items()}
        top_fine = geo.addLine(p["fl"], p["fr"])
        box_right = geo.addLine(p["fr"], p["dr"])
        if axis:  # the box's bottom split at x = 0, where the axis line starts
            p["dm"], p["am"] = geo.addPoint(0.0, -df, 0.0), geo.addPoint(0.0, -da, 0.0)
            bottom_parts = [geo.addLine(p["dr"], p["dm"]), geo.addLine(p["dm"], p["dl"])]
            axis_line = geo.addLine(p["dm"], p["am"])
        else:
            bottom_parts = [geo.addLine(p["dr"], p["dl"])]
        box_left = geo.addLine(p["dl"], p["fl"])
        top_left = geo.addLine(p["tl"], p["fl"])
        top_right = geo.addLine(p["fr"], p["tr"])
        right = geo.addLine(p["tr"], p["br"])
        bottom = geo.addLine(p["br"], p["bl"])
        left = geo.addLine(p["bl"], p["tl"])
        box = geo.addPlaneSurface([geo.addCurveLoop([top_fine, box_right, *bottom_parts, box_left])])
        # the outer region: from the top-left corner along the box and back round the block
        outer = geo.addPlaneSurface([geo.addCurveLoop([top_left, -box_left, *[-c for c in reversed(bottom_parts)],
                                                       -box_right, top_right, right, bottom, left])])
        geo.synchronize()
        mesh_ = gmsh.model.mesh
        n_parts = nx // len(bottom_parts)
        for tag, n in ((top_fine, nx), *((c, n_parts) for c in bottom_parts), (box_left, ny), (box_right, ny)):
            mesh_.setTransfiniteCurve(tag, n + 1)
        if axis:
            mesh_.embed(1, [axis_line], 2, outer)
            mesh_.setTransfiniteCurve(axis_line, n_axis + 1)
        # the outer curves fixed too, so that the outer region's boundary has an even number of
        # edges (a triangulation of it then has an even number of triangles, which Blossom pairs
        # into quads); the top grows geometrically from h, as the size field does
        q = 1.0 + growth
        n_top = max(1, round(math.log(1.0 + (W - lf) * growth / h) / math.log(q)))
        for tag, coef in ((top_left, 1.0 / q), (top_right, q)):
            mesh_.setTransfiniteCurve(tag, n_top + 1, "Progression", coef)
        n_side = max(1, math.ceil(D / h_far))
        n_bottom = 2 * max(1, math.ceil(W / h_far))
        for tag, n in ((left, n_side), (right, n_side), (bottom, n_bottom)):
            mesh_.setTransfiniteCurve(tag, n + 1)
        mesh_.setTransfiniteSurface(box, cornerTags=[p["fl"], p["fr"], p["dr"], p["dl"]])
        mesh_.setRecombine(2, box)
        mesh_.setRecombine(2, outer)
        fields = gmsh.model.mesh.field
        dist = fields.add("Distance")
        fields.setNumbers(dist, "CurvesList", [box_left, *bottom_parts, box_right])
        fields.setNumber(dist, "Sampling", 4 * max(nx, ny))
        ramp = fields.add("Threshold")
        fields.setNumber(ramp, "InField", dist)
        fields.setNumber(ramp, "SizeMin", h)
        fields.setNumber(ramp, "SizeMax", h_far)
        fields.setNumber(ramp, "DistMin", 0.0)
        fields.setNumber(ramp, "DistMax", (h_far - h) / growth)
        if axis:
            dist_axis = fields.add("Distance")
            fields.setNumbers(dist_axis, "CurvesList", [axis_line])
            fields.setNumber(dist_axis, "Sampling", 4 * n_axis)
            ramp_axis = fields.add("Threshold")
            fields.setNumber(ramp_axis, "InField", dist_axis)
            fields.setNumber(ramp_axis, "SizeMin", h_axis)
            fields.setNumber(ramp_axis, "SizeMax", h_far)
            fields.setNumber(ramp_axis, "DistMin", 0.0)
            fields.setNumber(ramp_axis, "DistMax", (h_far - h_axis) / growth)
            both = fields.add("Min")
            fields.setNumbers(both, "FieldsList", [ramp, ramp_axis])
            ramp = both
        fields.setAsBackgroundMesh(ramp)
        groups = {(1, "surface"): [top_left, top_fine, top_right], (1, "bottom"): [bottom], (1, "left"): [left],
                  (1, "right"): [right], (2, "block"): [box, outer]}
        tags = {key: gmsh.model.addPhysicalGroup(key[0], t, name=key[1]) for key, t in groups.items()}
        mesh_.generate(2)
        node_tags, coords, _ = mesh_.getNodes()
        xy = np.asarray(coords).reshape(-1, 3)[:, :2]
        conn = []
        for s in (box, outer):
            types, _, enodes = mesh_.getElements(2, s)
            if list(types) != [GMSH_QUAD8]:
                raise RuntimeError(f"gmsh made element types {list(types)} on surface {s}, expected quad8 only")
            conn.append(np.asarray(enodes[0], dtype=np.int64).reshape(-1, 8))
        sets = {key[1]: np.asarray(mesh_.getNodesForPhysicalGroup(1, t)[0], dtype=np.int64)
                for key, t in tags.items() if key[0] == 1}
    row = np.full(int(np.max(node_tags)) + 1, -1, dtype=np.int64)
    row[np.asarray(node_tags, dtype=np.int64)] = np.arange(len(node_tags))
    elements = row[np.concatenate(conn)]
    used = np.unique(elements)  # gmsh's geometry points off the elements are dropped
    compact = np.full(len(node_tags), -1, dtype=np.int64)
    compact[used] = np.arange(len(used))
    elements = compact[elements]
    nodes = xy[used]
    nodes[np.abs(nodes[:, 1]) < 1e-12 * D, 1] = 0.0  # the surface exactly on y = 0
    elements = orient_counterclockwise(nodes, elements, "CPE8")
    mesh = Mesh(nodes=nodes, elements=elements, kind="CPE8",
                element_sets={"block": np.arange(len(elements), dtype=np.int64)},
                node_sets={name: np.unique(compact[row[t]]) for name, t in sets.items()},
                info={"h": h, "fine_half_width": lf, "fine_depth": df, "h_far": h_far,
                      **({"h_axis": h_axis, "axis_depth": da} if axis else {})})
    write_msh(mesh, path)
    return mesh

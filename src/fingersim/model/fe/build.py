"""From a validated FE case to the immutable FE model: mesh, material, supports, plate, protocol.

Supports are kinds of held DOFs on named node sets (``[[boundary]]`` of the case):
``fixed`` holds u_x and u_y, ``roller_x`` holds u_x (Abaqus XSYMM), ``roller_y`` holds u_y
(YSYMM); held DOFs are zero throughout the step. Without ``[[boundary]]`` the geometry's own
supports apply (:data:`DEFAULT_SUPPORTS`; our choice where the artificial-skin paper is silent):
the skin's base (y = 0) and the skin-bone interface are fixed (the bone is rigid and rests on
the base) and, on the half section, the symmetry line x = 0 has u_x = 0. The supports must
leave no rigid-body motion: the held DOFs must fix the two translations and the rotation
``(u_x, u_y) = (-y, x)`` (the plate is frictionless and can be lifted clear, so it holds nothing).

The contact candidates are the outer-surface nodes whose vertical DOF is free. The plate starts
touching the highest of them.
"""
from __future__ import annotations

import numpy as np

from fingersim.case.fe import FECase
from fingersim.errors import CaseError
from fingersim.materials import drucker_stability, load_material
from fingersim.model.fe.geometry import check_geometry, fingertip_mesh, node_set_names
from fingersim.model.fe.io import read_mesh, with_sensors
from fingersim.model.fe.mesh import Mesh
from fingersim.model.fe.model import FEModel


# (node set, kind) of the supports used when a case gives no [[boundary]]; a set marked optional
# is skipped when the mesh does not have it (a mesh file without a bone)
DEFAULT_SUPPORTS = {
    "half": (("base", "fixed"), ("bone", "fixed"), ("symmetry", "roller_x")),
    "full": (("base", "fixed"), ("bone", "fixed")),
}
OPTIONAL_DEFAULT_SETS = frozenset({"bone"})
HELD = {"fixed": (True, True), "roller_x": (True, False), "roller_y": (False, True)}  # (u_x, u_y) held


def supports(case: FECase) -> tuple[tuple[str, str, str], ...]:
    """The case's supports as (node set, kind, the field that names the set): its
    ``[[boundary]]``, else the geometry's default (:data:`DEFAULT_SUPPORTS`)."""
    if case.boundary:
        return tuple((b.set, b.kind, f"boundary[{i}].set") for i, b in enumerate(case.boundary))
    section = case.geometry.section if not case.geometry.mesh_file else "half"
    return tuple((name, kind, "geometry.mesh_file") for name, kind in DEFAULT_SUPPORTS[section])


def build_mesh(case: FECase) -> Mesh:
    """The case's mesh: its mesh file, or the parametric fingertip of its geometry section."""
    g = case.geometry
    if g.mesh_file:
        need = ["surface"] if case.boundary else ["base", "surface", "symmetry"]
        mesh = read_mesh(g.mesh_file, required_node_sets=tuple(need))
    else:
        mesh = fingertip_mesh(g)
    if case.output.sensors:
        mesh = with_sensors(mesh, {k: tuple(v) for k, v in case.output.sensors.items()})
    return mesh


def build_material(case: FECase):
    """The case's material law, refused if its Ogden part is not Drucker-stable."""
    mat = load_material(case.material.name)
    base = getattr(mat, "instantaneous", mat)
    check = drucker_stability(np.asarray(base.mu), np.asarray(base.alpha))
    if not check.stable:
        where = ", ".join(f"{f.mode} at nominal strain {f.nominal_strain:.3g}" for f in check.failures[:3])
        raise CaseError("material.name", case.material.name, f"Drucker-unstable Ogden parameters ({where})")
    return mat


def check_case(case: FECase) -> None:
    """What can be checked of an FE case without meshing it: the material exists and is
    Drucker-stable, the parametric geometry can be meshed (:func:`~fingersim.model.fe.geometry.check_geometry`)
    and its supports name node sets it has (a mesh file is checked when it is read). Raises
    CaseError naming the field."""
    build_material(case)
    if not case.geometry.mesh_file:
        check_geometry(case.geometry)
        names = node_set_names(case.geometry)
        for name, _, field in supports(case):
            if name not in names and name not in OPTIONAL_DEFAULT_SETS:
                raise CaseError(field, name, f"a node set of the mesh: {', '.join(sorted(names))}")


def held_dofs(mesh: Mesh, case: FECase) -> tuple[np.ndarray, np.ndarray]:
    """(fixed DOFs (k,) int sorted, nodes whose u_y is held (j,) int sorted) of the case's supports.

    Raises CaseError naming the ``[[boundary]]`` entry whose set the mesh lacks, or ``boundary``
    when the supports leave a rigid-body motion free."""
    ns = mesh.node_sets
    x_held, y_held = [], []
    for name, kind, field in supports(case):
        if name not in ns or len(ns[name]) == 0:
            if not case.boundary and name in OPTIONAL_DEFAULT_SETS:
                continue
            if not case.boundary:  # a mesh file without the default supports' sets
                raise CaseError(field, case.geometry.mesh_file, f"the mesh needs a node set {name!r} (or give "
                                f"[[boundary]] supports on its sets: {', '.join(sorted(ns)) or 'none'})")
            raise CaseError(field, name, f"a node set of the mesh: {', '.join(sorted(ns)) or 'none'}")
        hx, hy = HELD[kind]
        if hx:
            x_held.append(ns[name])
        if hy:
            y_held.append(ns[name])
    empty = np.zeros(0, dtype=np.int64)
    xs = np.unique(np.concatenate(x_held)) if x_held else empty
    ys = np.unique(np.concatenate(y_held)) if y_held else empty
    fixed = np.unique(np.concatenate([2 * xs, 2 * ys + 1])).astype(np.int64)
    # the rigid-body modes (1, 0), (0, 1), (-y, x) restricted to the held DOFs must have rank 3
    X = mesh.nodes
    span = float(np.ptp(X, axis=0).max()) or 1.0
    modes = np.zeros((len(xs) + len(ys), 3))
    modes[:len(xs), 0] = 1.0
    modes[:len(xs), 2] = -X[xs, 1] / span
    modes[len(xs):, 1] = 1.0
    modes[len(xs):, 2] = X[ys, 0] / span
    if len(modes) < 3 or np.linalg.matrix_rank(modes, tol=1e-9) < 3:
        free = [m for m, ok in (("u_x translation", len(xs)), ("u_y translation", len(ys))) if not ok] or ["rotation"]
        given = [f"{s} {k}" for s, k, _ in supports(case)]
        raise CaseError("boundary", given, f"supports that hold the body: the {' and '.join(free)} is free "
                        f"(the frictionless plate holds nothing); e.g. a fixed set, or roller_y on the bottom "
                        f"with roller_x on a side")
    return fixed, ys


def build_fe_model(case: FECase, mesh: Mesh | None = None, material=None) -> FEModel:
    """The FE model of a case (``mesh``, ``material``: given instead of built from the case)."""
    mesh = build_mesh(case) if mesh is None else mesh
    material = build_material(case) if material is None else material
    ns = mesh.node_sets
    if "surface" not in ns or len(ns["surface"]) == 0:
        raise CaseError("geometry.mesh_file", case.geometry.mesh_file, "the mesh needs a node set 'surface'")
    fixed, y_held = held_dofs(mesh, case)
    surface = np.setdiff1d(ns["surface"], y_held)
    if len(surface) == 0:
        raise CaseError("boundary", [f"{s} {k}" for s, k, _ in supports(case)],
                        "supports that leave u_y free somewhere on the surface (the plate's contact candidates)")
    h0 = float(mesh.nodes[surface, 1].max())
    p = case.plate
    values = p.force if p.control == "force" else p.displacement
    return FEModel(mesh=mesh, material=material, thickness=case.geometry.out_of_plane_thickness,
                   formulation=case.material.formulation, fixed=fixed, surface=surface, h0=h0,
                   control=p.control, amp_time=np.asarray(p.time, dtype=float),
                   amp_value=np.asarray(values, dtype=float), duration=case.procedure.duration,
                   sensors=dict(mesh.sensors))

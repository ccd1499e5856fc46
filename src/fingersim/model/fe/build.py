"""From a validated FE case to the immutable FE model: mesh, material, supports, plate, protocol.

Supports (our choice where the artificial-skin paper is silent): the skin's base (y = 0) and the
skin-bone interface are fixed (the bone is rigid and rests on the base), the symmetry line x = 0
has u_x = 0. The contact
candidates are the outer-surface nodes whose vertical DOF is free. The plate starts touching the
highest surface node.
"""
from __future__ import annotations

import numpy as np

from fingersim.case.fe import FECase
from fingersim.errors import CaseError
from fingersim.materials import drucker_stability, load_material
from fingersim.model.fe.geometry import check_geometry, fingertip_mesh
from fingersim.model.fe.io import read_mesh, with_sensors
from fingersim.model.fe.mesh import Mesh
from fingersim.model.fe.model import FEModel


def build_mesh(case: FECase) -> Mesh:
    """The case's mesh: its mesh file, or the parametric fingertip of its geometry section."""
    g = case.geometry
    if g.mesh_file:
        mesh = read_mesh(g.mesh_file, required_node_sets=("base", "surface", "symmetry"))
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
    Drucker-stable, the parametric geometry can be meshed (:func:`~fingersim.model.fe.geometry.check_geometry`;
    a mesh file is checked when it is read). Raises CaseError naming the field."""
    build_material(case)
    if not case.geometry.mesh_file:
        check_geometry(case.geometry)


def build_fe_model(case: FECase, mesh: Mesh | None = None, material=None) -> FEModel:
    """The FE model of a case (``mesh``, ``material``: given instead of built from the case)."""
    mesh = build_mesh(case) if mesh is None else mesh
    material = build_material(case) if material is None else material
    ns = mesh.node_sets
    for need in ("base", "surface", "symmetry"):
        if need not in ns or len(ns[need]) == 0:
            raise CaseError("geometry.mesh_file", case.geometry.mesh_file, f"the mesh needs a node set {need!r}")
    held = [ns["base"]] + ([ns["bone"]] if "bone" in ns else [])
    held = np.unique(np.concatenate(held))
    fixed = np.unique(np.concatenate([2 * held, 2 * held + 1, 2 * ns["symmetry"]]))
    surface = np.setdiff1d(ns["surface"], held)
    h0 = float(mesh.nodes[surface, 1].max())
    p = case.plate
    values = p.force if p.control == "force" else p.displacement
    return FEModel(mesh=mesh, material=material, thickness=case.geometry.out_of_plane_thickness,
                   formulation=case.material.formulation, fixed=fixed, surface=surface, h0=h0,
                   control=p.control, amp_time=np.asarray(p.time, dtype=float),
                   amp_value=np.asarray(values, dtype=float), duration=case.procedure.duration,
                   sensors=dict(mesh.sensors))

"""Run an FE case: the procedure plus what is recorded at every increment and at the frames.

History (every converged increment): plate U2 and RF2 (the contact reaction, the sum of the
node reactions times nothing: forces already carry the out-of-plane thickness), the control
mode, the contact force and half-width, U2 / LE22 / S22 at every sensor. Frames (at the case's
output times, on which the step lands): nodal U, LE, S (extrapolated from the integration points
and averaged), CPRESS (node reaction over its tributary area) and COPEN (gap of surface nodes).
"""
from __future__ import annotations

import time as _time

import numpy as np

from fingersim.engine.fe.elements import element_type
from fingersim.engine.fe.procedure import run_procedure
from fingersim.errors import SimulationError


def point_output(solver, state_prev_visc, state, dt: float, scratch, assembler=None):
    """(LE, S) at the integration points (ne, nq, 4) for a converged state. ``assembler``: one
    over a subset of the elements (same mesh and material; the other rows are NaN), default
    the solver's (all elements)."""
    asm = solver.asm if assembler is None else assembler
    if asm.viscous:
        return asm.output(state.u, dt=dt, state_old=state_prev_visc, state_new=scratch)
    return asm.output(state.u)


def sensor_values(mesh, le_pts: np.ndarray, s_pts: np.ndarray, node: int) -> tuple[float, float]:
    """LE22 [-] and S22 [Pa] at a node: extrapolated from each element containing it, averaged."""
    elems, local = np.nonzero(mesh.elements == node)
    et = element_type(mesh.kind)
    le = np.einsum("aq,eqk->eak", et.extrapolation, le_pts[elems])
    sg = np.einsum("aq,eqk->eak", et.extrapolation, s_pts[elems])
    return float(np.mean(le[np.arange(len(elems)), local, 1])), float(np.mean(sg[np.arange(len(elems)), local, 1]))


def tributary_areas(mesh, surface: np.ndarray, thickness: float) -> np.ndarray:
    """(m,) [m^2]: the consistent-load weight of each surface node (corners 1/6, mid 2/3 of each
    quadratic face's length), times the out-of-plane thickness."""
    from fingersim.model.fe.geometry import boundary_faces

    _, _, faces = boundary_faces(mesh, "surface")
    w = np.zeros(mesh.n_node)
    X = mesh.nodes
    for a, b, mid in faces:
        # arc length of the quadratic edge by 3-point Gauss on its parametrisation
        L = 0.0
        for s, wt in ((-np.sqrt(0.6), 5 / 9), (0.0, 8 / 9), (np.sqrt(0.6), 5 / 9)):
            dx = (s - 0.5) * X[a] + (s + 0.5) * X[b] - 2 * s * X[mid]
            L += wt * np.hypot(*dx)
        w[a] += L / 6
        w[b] += L / 6
        w[mid] += 2 * L / 3
    return w[surface] * thickness


def run_fe_model(model, procedure, frame_times, progress=None, backend: str = "auto"):
    """Returns (FEHistory, [FEFrame], info dict). SimulationError carries the partial history."""
    from fingersim.results.fe import FEFrame, FEHistory, tensor_shear

    mesh = model.mesh
    surf = model.surface
    area = tributary_areas(mesh, surf, model.thickness)
    names = list(model.sensors)
    rows: dict[str, list] = {k: [] for k in ("t", "U2", "RF2", "mode", "cf", "hw", "it", "cb")}
    sens = {n: {"U2": [], "LE22": [], "S22": []} for n in names}
    frames: list = []
    wanted = sorted(float(x) for x in frame_times)
    prev = {"visc": None}
    cache: dict = {}

    def sensor_asm(solver):
        """An assembler over the elements that hold a sensor node (built once per solver)."""
        if cache.get("solver") is not solver:
            from fingersim.engine.fe.assembly import Assembler

            nodes = np.array([model.sensors[n] for n in names], dtype=np.int64)
            elems = np.flatnonzero(np.isin(mesh.elements, nodes).any(axis=1))
            a = solver.asm
            cache["asm"] = Assembler(mesh, model.material, thickness=model.thickness, formulation=model.formulation,
                                     j0=a.j0, elements=elems, pattern=a.pattern)
            cache["solver"] = solver
            cache["scratch"] = a.new_state()
        return cache["asm"]

    def on_increment(state, f, rec, mode, solver):
        lam = -f[2 * surf + 1]
        lam = np.where(state.active, lam, 0.0)
        x = mesh.nodes[surf, 0] + state.u[2 * surf]
        rows["t"].append(state.t)
        rows["U2"].append(state.d)
        rows["RF2"].append(float(lam.sum()))
        rows["mode"].append(int(mode))
        rows["cf"].append(float(lam.sum()))
        rows["hw"].append(float(x[state.active].max()) if state.active.any() else 0.0)
        rows["it"].append(rec.iterations)
        rows["cb"].append(rec.cutbacks)
        old = prev["visc"] if prev["visc"] is not None else state.visc
        is_frame = any(abs(state.t - tf) <= 1e-9 * max(1.0, tf) for tf in wanted) or (state.t == 0.0 and 0.0 in wanted)
        sub = sensor_asm(solver)
        if is_frame:
            le, sg = point_output(solver, old, state, rec.dt, cache["scratch"])
        else:  # only the elements around the sensors: the other rows are not read
            le, sg = point_output(solver, old, state, rec.dt, cache["scratch"], assembler=sub)
        for n in names:
            node = model.sensors[n]
            le22, s22 = sensor_values(mesh, le, sg, node)
            sens[n]["U2"].append(float(state.u[2 * node + 1]))
            sens[n]["LE22"].append(le22)
            sens[n]["S22"].append(s22)
        if is_frame:
            from fingersim.engine.fe.elements import nodal_average

            LE = tensor_shear(nodal_average(mesh, le))
            S = nodal_average(mesh, sg)
            cpress = np.zeros(mesh.n_node)
            cpress[surf] = lam / area
            copen = np.full(mesh.n_node, np.nan)
            all_surf = mesh.node_sets["surface"]  # COPEN on every surface node, held ones too
            y = mesh.nodes[all_surf, 1] + state.u[2 * all_surf + 1]
            copen[all_surf] = (model.h0 + state.d) - y
            frames.append(FEFrame(t=state.t, u=state.u.reshape(-1, 2).copy(), LE=LE, S=S, CPRESS=cpress,
                                  COPEN=copen))
        prev["visc"] = state.visc

    def history():
        return FEHistory(
            t=np.array(rows["t"]), plate_U2=np.array(rows["U2"]), plate_RF2=np.array(rows["RF2"]),
            plate_control=np.array(rows["mode"], dtype=np.int64), contact_force=np.array(rows["cf"]),
            contact_half_width=np.array(rows["hw"]),
            sensors={n: {k: np.array(v) for k, v in d.items()} for n, d in sens.items()},
            newton_iterations=np.array(rows["it"], dtype=np.int64), cutbacks=np.array(rows["cb"], dtype=np.int64))

    t0 = _time.perf_counter()
    try:
        _, solver = run_procedure(model, procedure, frame_times, progress=progress, on_increment=on_increment,
                                  backend=backend)
    except SimulationError as err:
        err.partial = (history(), frames) if len(rows["t"]) >= 1 else None
        raise
    info = {
        "wall_time": _time.perf_counter() - t0,
        "assembly_time": solver.log.assembly_time,
        "factor_time": solver.log.factor_time,
        "increments": len(solver.log.increments),
        "newton_iterations": int(sum(r.iterations for r in solver.log.increments)),
        "linear_solver": solver.solver.backend,
        "factorizations": int(solver.solver.n_factorizations),
        "n_dof": mesh.n_dof,
    }
    return history(), frames, info

r"""What an FE run records at every converged increment and at the output frames.

History (every converged increment, and t = 0): plate U2 and RF2 (the contact reaction
``sum_i lambda_i``, ``lambda_i = -f_int,yi`` over the active nodes; forces already carry the
out-of-plane thickness), the control mode, the contact force and half-width (the largest
current x of an active node), U2 / LE22 / S22 at every sensor. LE and S at a node are the
integration-point values extrapolated to the node in every element holding it and averaged
(:mod:`fingersim.engine.fe.elements`).
The sensor arrays of the model (:mod:`fingersim.engine.fe.probes`): every quantity at every
point, interpolated in its host elements (whose rows the sub-assembler evaluates), the array's
transducer lag applied when the history is made.

Frames (at the requested output times, on which the step lands): nodal U, LE (tensor shear),
S (extrapolated and averaged over the elements), CPRESS = lambda_i / A_i (the node reaction
over its tributary area: :func:`~fingersim.model.fe.geometry.tributary_lengths` times the
out-of-plane thickness) and COPEN = h0 + d - y_i on every surface node (held ones too).

The recorder owns its (composite: one part per material) assemblers: one over all elements
(frames) and one over the elements holding a sensor node (every other increment: only those rows are read). They evaluate the
converged state with the viscous history of the increment's start (the same stress update as
the increment itself) into a scratch array of their own, so the procedure's state is untouched.
"""
from __future__ import annotations

import math

import numpy as np

from fingersim.engine.fe.assembly import CompositeAssembler, Reference
from fingersim.engine.fe.elements import element_type, nodal_average
from fingersim.engine.fe.frictional import SlideState
from fingersim.engine.fe.friction import OPEN, STICK
from fingersim.engine.fe.mortar import SegmentContact
from fingersim.engine.fe.output import CONTACT_FIELDS, CONTACT_SCALARS, ELASTIC_SCALARS, VISCOUS_SCALARS, \
    ContactHistory, FEFrame, FEHistory, \
    FEOutput, tensor_shear
from fingersim.engine.fe.probes import ArrayProbe, first_order_lag
from fingersim.engine.fe.state import Increment, RunLog
from fingersim.errors import SimulationError
from fingersim.model.fe.geometry import tributary_lengths
from fingersim.model.fe.model import FEModel


class Recorder:
    """Histories and frames of one run of ``model``; frames at ``frame_times`` [s].

    ``reference``: the :attr:`~fingersim.engine.fe.assembly.Assembler.reference` of the
    procedure's assembler (same mesh, formulation and J0 choice), shared instead of computed
    again by each of the recorder's two assemblers (reference gradients and CSR pattern: ~50 ms
    at 13k DOF). Call :meth:`record` with every converged increment (t = 0 first),
    :meth:`output` at the end.
    """

    def __init__(self, model: FEModel, frame_times, *, reference: Reference | None = None,
                 contact: SegmentContact | None = None):
        mesh = model.mesh
        self.model = model
        self.frame_times = sorted(float(x) for x in frame_times)
        self.names = list(model.sensors)
        regions = model.material_regions()
        self._full = CompositeAssembler(mesh, regions, thickness=model.thickness, formulation=model.formulation,
                                        reference=reference)
        nodes = np.array([model.sensors[n] for n in self.names], dtype=np.int64)
        elems = np.flatnonzero(np.isin(mesh.elements, nodes).any(axis=1))
        self._arrays = [ArrayProbe(a, mesh) for a in model.sensor_arrays]
        if self._arrays:  # the host elements of the arrays too: one sub-assembler for every sensor
            elems = np.union1d(elems, np.concatenate([a.elements for a in self._arrays]))
        self._arr_rows = {a.name: {q: [] for q in a.quantities} for a in self._arrays}
        self._sed = any(a.needs_sed for a in self._arrays)
        self._sub = CompositeAssembler(mesh, regions, thickness=model.thickness, formulation=model.formulation,
                                       elements=elems, reference=self._full.reference)
        self._scratch = self._full.new_state()  # written by the stress output, never read
        self._extrapolation = element_type(mesh.kind).extrapolation  # (nen, nq)
        # per sensor: the elements holding its node and its local index in each
        self._holders = {n: np.nonzero(mesh.elements == model.sensors[n]) for n in self.names}
        self._area = tributary_lengths(mesh, model.surface) * model.thickness  # (m,) [m^2]
        self._y_dof = 2 * model.surface + 1
        self._rows: dict[str, list] = {k: [] for k in ("t", "U2", "RF2", "mode", "hw", "it", "cb")}
        self._sens = {n: {"U2": [], "LE22": [], "S22": []} for n in self.names}
        self.frames: list[FEFrame] = []
        self.contact = contact
        self._bc_rows: dict[str, dict[str, list]] = {p.name: {"U": [], "RF": []} for p in model.prescribed}
        if contact is not None:
            self._c_order, self._c_S = surface_order(contact)
            self._elastic = not self._full.viscous
            extra = ELASTIC_SCALARS if self._elastic else VISCOUS_SCALARS
            self._rate = 0.0  # [W] the viscous dissipation rate of the last recorded state
            self._c_rows: dict[str, list] = {k: [] for k in (*CONTACT_SCALARS, *extra, *CONTACT_FIELDS)}

    def _is_frame(self, t: float) -> bool:
        return any(abs(t - tf) <= 1e-9 * max(1.0, tf) for tf in self.frame_times) or \
            (t == 0.0 and 0.0 in self.frame_times)

    def _points(self, asm: CompositeAssembler, inc: Increment):
        """(LE, S) (ne, nq, 4) at the integration points of ``asm``'s elements (other rows NaN)."""
        if asm.viscous:
            return asm.output(inc.state.u, dt=inc.record.dt, state_old=inc.visc_old, state_new=self._scratch)
        return asm.output(inc.state.u)

    def _at_node(self, values: np.ndarray, name: str) -> float:
        """Component 22 of integration-point ``values`` (ne, nq, 4) at a sensor's node."""
        elems, local = self._holders[name]
        at_nodes = np.einsum("aq,eqk->eak", self._extrapolation, values[elems])
        return float(np.mean(at_nodes[np.arange(len(elems)), local, 1]))

    def record(self, inc: Increment) -> None:
        """Add one converged increment (a row of every history; a frame at a frame time).
        Raises SimulationError (nothing recorded) on a non-finite value."""
        m, st = self.model, inc.state
        mesh = m.mesh
        frame = self._is_frame(st.t)
        le, sg = self._points(self._full if frame else self._sub, inc)
        sens = {n: {"U2": float(st.u[2 * m.sensors[n] + 1]), "LE22": self._at_node(le, n),
                    "S22": self._at_node(sg, n)} for n in self.names}
        sed = self._sub.energy_density(st.u) if self._sed else None
        arrays = {a.name: a.evaluate(st.u, le, sg, sed) for a in self._arrays}
        for aname, q in arrays.items():
            for k, v in q.items():
                if not np.all(np.isfinite(v)):
                    raise SimulationError(f"history sensor array {aname} {k} at t = {st.t:.6g} s: non-finite; "
                                          f"refusing to record NaN/inf output (the increment is not recorded)",
                                          time=st.t)
        if self.contact is not None:
            crow = self._contact_row(st, inc.record.dt)
            row = {"t": st.t, "U2": st.d, "RF2": crow["normal_force"], "mode": int(inc.mode),
                   "hw": 0.5 * crow["contact_width"], "it": inc.record.iterations, "cb": inc.record.cutbacks}
        else:
            lam = np.where(st.active, -inc.f_int[self._y_dof], 0.0)  # (m,) [N]
            x = mesh.nodes[m.surface, 0] + st.u[2 * m.surface]
            row = {"t": st.t, "U2": st.d, "RF2": float(lam.sum()), "mode": int(inc.mode),
                   "hw": float(x[st.active].max()) if st.active.any() else 0.0, "it": inc.record.iterations,
                   "cb": inc.record.cutbacks}
        scalars = {"plate_U2": row["U2"], "plate_RF2": row["RF2"], "contact_half_width": row["hw"],
                   **{f"sensor {n} {k}": v for n, q in sens.items() for k, v in q.items()}}
        for name, v in scalars.items():
            if not math.isfinite(v):
                raise SimulationError(f"history {name} at t = {st.t:.6g} s: {v!r}; refusing to record NaN/inf "
                                      f"output (the increment is not recorded)", time=st.t)
        if self.contact is not None:
            for k, v in crow.items():
                if not np.all(np.isfinite(v)):
                    raise SimulationError(f"history contact {k} at t = {st.t:.6g} s: non-finite; refusing to record "
                                          f"NaN/inf output (the increment is not recorded)", time=st.t)
        if frame and self.contact is not None:
            cpress = np.zeros(mesh.n_node)
            copen = np.full(mesh.n_node, np.nan)
            nodes = self.contact.nodes[self._c_order]
            cpress[nodes] = crow["CPRESS"]
            copen[nodes] = crow["COPEN"]
            all_surf = mesh.node_sets["surface"]
            rest = np.setdiff1d(all_surf, nodes)
            if rest.size:  # surface nodes on no face: their own gap
                xr = mesh.nodes[rest] + st.u.reshape(-1, 2)[rest]
                copen[rest] = self.contact.indenter.closest(xr, st.U).g
        elif frame:
            lam = np.where(st.active, -inc.f_int[self._y_dof], 0.0)
            cpress = np.zeros(mesh.n_node)
            cpress[m.surface] = lam / self._area
            copen = np.full(mesh.n_node, np.nan)
            all_surf = mesh.node_sets["surface"]  # COPEN on every surface node, held ones too
            copen[all_surf] = (m.h0 + st.d) - (mesh.nodes[all_surf, 1] + st.u[2 * all_surf + 1])
        if frame:
            self.frames.append(FEFrame(t=st.t, u=st.u.reshape(-1, 2).copy(), LE=tensor_shear(nodal_average(mesh, le)),
                                       S=nodal_average(mesh, sg), CPRESS=cpress, COPEN=copen))
        for p in m.prescribed:  # the displacement tables: their value and the reaction that holds it
            u_p, rf = float(p.axis.target(st.t)), float(inc.f_int[p.dofs].sum())
            if not math.isfinite(rf):
                raise SimulationError(f"history RF_{p.name} at t = {st.t:.6g} s: {rf!r}; refusing to record NaN/inf "
                                      f"output (the increment is not recorded)", time=st.t)
            self._bc_rows[p.name]["U"].append(u_p)
            self._bc_rows[p.name]["RF"].append(rf)
        if self.contact is not None:
            for k, v in crow.items():
                self._c_rows[k].append(v)
        for k, v in row.items():
            self._rows[k].append(v)
        for n, q in sens.items():
            for k, v in q.items():
                self._sens[n][k].append(v)
        for aname, q in arrays.items():
            for k, v in q.items():
                self._arr_rows[aname][k].append(v)

    def _contact_row(self, st: SlideState, dt: float) -> dict:
        """The contact's scalars and per-node fields (in surface order) at a converged state."""
        c, o = self.contact, self._c_order
        area = c.weight * self.model.thickness  # (m,) [m^2]
        closed = st.status != OPEN
        width = float(c.weight[closed].sum())
        stuck = float(c.weight[st.status == STICK].sum())
        rows = self._c_rows
        work = 0.0
        if rows["U1"]:
            U_prev = np.array([rows["U1"][-1], rows["U2"][-1]])
            RF_prev = np.array([rows["RF1"][-1], rows["RF2"][-1]])
            work = rows["external_work"][-1] + float(0.5 * (RF_prev + st.RF) @ (st.U - U_prev))
        drive = self.model.indenter
        if self._elastic:
            psi = self._full.strain_energy(st.u)
            energy = {"strain_energy": psi, "work_balance": work - psi - float(st.friction_work)}
        else:  # the viscous dissipation: its rate by the trapezoidal rule over the increment
            rate = viscous_dissipation_rate(self._full, st.visc)
            before = rows["viscous_dissipation"][-1] if rows["viscous_dissipation"] else 0.0
            energy = {"viscous_dissipation": before + 0.5 * (self._rate + rate) * dt}
            self._rate = rate
        return {**energy, "U1": float(st.U[0]) + 0.0, "U2": float(st.U[1]) + 0.0, "RF1": float(st.RF[0]) + 0.0,
                "RF2": float(st.RF[1]) + 0.0, "normal_force": float(drive.pressing * st.RF[1]) + 0.0,
                "tangential_force": float(st.RF[0]) + 0.0,
                "contact_width": width, "stuck_width": stuck, "stick_ratio": stuck / width if width > 0 else 0.0,
                "friction_dissipation": float(st.friction_work), "external_work": work,
                "CSTATUS": st.status[o].copy(), "CPRESS": (st.lam_N / area)[o], "CSHEAR": (drive.pressing * st.lam_T / area)[o],
                "CSLIP": st.slip[o].copy(), "COPEN": st.gap[o].copy()}

    def contact_history(self) -> ContactHistory | None:
        """The contact's histories recorded so far (None without an indenter)."""
        if self.contact is None:
            return None
        c, o = self.contact, self._c_order
        X = self.model.mesh.nodes[c.nodes[o]]
        r = self._c_rows
        return ContactHistory(nodes=c.nodes[o], x=X[:, 0], y=X[:, 1], S=self._c_S,
                              scalars={k: np.array(r[k], dtype=float)
                                       for k in (*CONTACT_SCALARS, *ELASTIC_SCALARS, *VISCOUS_SCALARS) if k in r},
                              fields={k: np.array(r[k]).reshape(len(r["U1"]), len(o)) for k in CONTACT_FIELDS})

    @property
    def n_rows(self) -> int:
        """Increments recorded so far (t = 0 included)."""
        return len(self._rows["t"])

    def history(self) -> FEHistory:
        """The histories recorded so far."""
        r = self._rows
        return FEHistory(
            t=np.array(r["t"]), plate_U2=np.array(r["U2"]), plate_RF2=np.array(r["RF2"]),
            plate_control=np.array(r["mode"], dtype=np.int64), contact_force=np.array(r["RF2"]),
            contact_half_width=np.array(r["hw"]),
            sensors={n: {k: np.array(v) for k, v in q.items()} for n, q in self._sens.items()},
            newton_iterations=np.array(r["it"], dtype=np.int64), cutbacks=np.array(r["cb"], dtype=np.int64),
            contact=self.contact_history(),
            boundary={k: {q: np.array(v, dtype=float) for q, v in d.items()} for k, d in self._bc_rows.items()},
            sensor_arrays=self.array_history())

    def array_history(self) -> dict[str, dict[str, np.ndarray]]:
        """The sensor arrays' series so far: positions and (n, p) per quantity, each array's
        transducer lag applied (:func:`~fingersim.engine.fe.probes.first_order_lag`)."""
        t = np.array(self._rows["t"])
        out = {}
        for a in self._arrays:
            p = a.points.n_points
            d = {"x": a.points.x.copy(), "y": a.points.y.copy()}
            for k, rows in self._arr_rows[a.name].items():
                raw = np.array(rows, dtype=float).reshape(len(rows), p)
                d[k] = first_order_lag(t, raw, a.points.time_constant)
            out[a.name] = d
        return out

    def output(self, log: RunLog, *, linear_solver: str, factorizations: int, wall_time: float,
               status: str = "ok", message: str | None = None) -> FEOutput:
        """The run so far as an :class:`~fingersim.engine.fe.output.FEOutput`."""
        return FEOutput(history=self.history(), frames=list(self.frames), increments=len(log.increments),
                        newton_iterations=log.newton_iterations, linear_solver=linear_solver,
                        factorizations=factorizations, n_dof=self.model.mesh.n_dof,
                        assembly_time=log.assembly_time, factor_time=log.factor_time, wall_time=wall_time,
                        status=status, message=message)


def surface_order(contact: SegmentContact) -> tuple[np.ndarray, np.ndarray]:
    """(order (m,) into ``contact.nodes`` along the surface, reference arc length S (m,) [m] of
    each node in that order): along the chain of faces when they form one (corner, mid-side,
    corner, ...), else by reference x."""
    faces = contact.faces
    X = contact.mesh.nodes
    chain = [int(faces[0, 0])]
    ok = True
    for k, f in enumerate(faces):
        if int(f[0]) != chain[-1]:
            ok = False
            break
        chain += [int(f[2]), int(f[1])]
    if ok and len(chain) == len(contact.nodes):
        order = np.searchsorted(contact.nodes, np.array(chain))
    else:
        order = np.argsort(X[contact.nodes, 0], kind="stable")
    P = X[contact.nodes[order]]
    S = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(P, axis=0).T))])
    return order, S


def viscous_dissipation_rate(asm: CompositeAssembler, visc: np.ndarray) -> float:
    r"""[W] the rate of energy dissipation in the Prony terms of every viscoelastic part of ``asm``
    at the history ``visc`` (ne, nq, 2n + 2, 4) [Pa] (:mod:`fingersim.materials.viscoelastic`).

    Term i is a Maxwell branch of shear modulus ``g_i mu0`` and relaxation time ``tau_i``; its
    stress is ``h_i = g_i S0iso - Q_i`` (the part of the instantaneous response it still carries),
    its dashpot ``eta_i = g_i mu0 tau_i`` dissipates ``h_i : h_i / (2 eta_i)`` per unit reference
    volume (the volumetric terms k_i alike with the bulk modulus; the shipped materials have
    k = 0). Exact for linear viscoelasticity, the small-strain limit of the finite-strain model.
    Voigt rows (11, 22, 12, 33): ``h : h = h11^2 + h22^2 + 2 h12^2 + h33^2``."""
    total = 0.0
    for part in asm.parts:
        if not part.viscous:
            continue
        mat = part.material
        g, k, tau = mat.terms[:, 0], mat.terms[:, 1], mat.terms[:, 2]
        n = len(g)
        st = visc[part.elements]  # (ne, nq, 2n + 2, 4)
        w = part.wdet[part.elements] * part.thickness  # (ne, nq) [m^3]
        base = mat.instantaneous
        mu0 = float(np.sum(base.mu))
        K0 = 2.0 / float(base.D[0]) if len(base.D) and base.D[0] > 0 else 0.0
        for i in range(n):
            for coef, modulus, row in ((g[i], 2.0 * mu0, 2 * n), (k[i], 3.0 * K0, 2 * n + 1)):
                if not coef > 0.0 or not modulus > 0.0:
                    continue
                h = coef * st[:, :, row, :] - st[:, :, i if row == 2 * n else n + i, :]
                hh = h[..., 0] ** 2 + h[..., 1] ** 2 + 2.0 * h[..., 2] ** 2 + h[..., 3] ** 2
                # shear: h : h / (2 g mu0 tau); volumetric (p = tr h / 3): tr(h)^2 / (9 k K0 tau)
                if row == 2 * n:
                    total += float(np.sum(w * hh)) / (coef * modulus * tau[i])
                else:
                    tr = h[..., 0] + h[..., 1] + h[..., 3]
                    total += float(np.sum(w * tr ** 2)) / (3.0 * coef * modulus * tau[i])
    return total

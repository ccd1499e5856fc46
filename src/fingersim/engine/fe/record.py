r"""What an FE run records at every converged increment and at the output frames.

History (every converged increment, and t = 0): plate U2 and RF2 (the contact reaction
``sum_i lambda_i``, ``lambda_i = -f_int,yi`` over the active nodes; forces already carry the
out-of-plane thickness), the control mode, the contact force and half-width (the largest
current x of an active node), U2 / LE22 / S22 at every sensor. LE and S at a node are the
integration-point values extrapolated to the node in every element holding it and averaged
(:mod:`fingersim.engine.fe.elements`).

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
from fingersim.engine.fe.output import FEFrame, FEHistory, FEOutput, tensor_shear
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

    def __init__(self, model: FEModel, frame_times, *, reference: Reference | None = None):
        mesh = model.mesh
        self.model = model
        self.frame_times = sorted(float(x) for x in frame_times)
        self.names = list(model.sensors)
        regions = model.material_regions()
        self._full = CompositeAssembler(mesh, regions, thickness=model.thickness, formulation=model.formulation,
                                        reference=reference)
        nodes = np.array([model.sensors[n] for n in self.names], dtype=np.int64)
        elems = np.flatnonzero(np.isin(mesh.elements, nodes).any(axis=1))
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
        lam = np.where(st.active, -inc.f_int[self._y_dof], 0.0)  # (m,) [N]
        x = mesh.nodes[m.surface, 0] + st.u[2 * m.surface]
        frame = self._is_frame(st.t)
        le, sg = self._points(self._full if frame else self._sub, inc)
        sens = {n: {"U2": float(st.u[2 * m.sensors[n] + 1]), "LE22": self._at_node(le, n),
                    "S22": self._at_node(sg, n)} for n in self.names}
        row = {"t": st.t, "U2": st.d, "RF2": float(lam.sum()), "mode": int(inc.mode),
               "hw": float(x[st.active].max()) if st.active.any() else 0.0, "it": inc.record.iterations,
               "cb": inc.record.cutbacks}
        scalars = {"plate_U2": row["U2"], "plate_RF2": row["RF2"], "contact_half_width": row["hw"],
                   **{f"sensor {n} {k}": v for n, q in sens.items() for k, v in q.items()}}
        for name, v in scalars.items():
            if not math.isfinite(v):
                raise SimulationError(f"history {name} at t = {st.t:.6g} s: {v!r}; refusing to record NaN/inf "
                                      f"output (the increment is not recorded)", time=st.t)
        if frame:
            cpress = np.zeros(mesh.n_node)
            cpress[m.surface] = lam / self._area
            copen = np.full(mesh.n_node, np.nan)
            all_surf = mesh.node_sets["surface"]  # COPEN on every surface node, held ones too
            copen[all_surf] = (m.h0 + st.d) - (mesh.nodes[all_surf, 1] + st.u[2 * all_surf + 1])
            self.frames.append(FEFrame(t=st.t, u=st.u.reshape(-1, 2).copy(), LE=tensor_shear(nodal_average(mesh, le)),
                                       S=nodal_average(mesh, sg), CPRESS=cpress, COPEN=copen))
        for k, v in row.items():
            self._rows[k].append(v)
        for n, q in sens.items():
            for k, v in q.items():
                self._sens[n][k].append(v)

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
            newton_iterations=np.array(r["it"], dtype=np.int64), cutbacks=np.array(r["cb"], dtype=np.int64))

    def output(self, log: RunLog, *, linear_solver: str, factorizations: int, wall_time: float,
               status: str = "ok", message: str | None = None) -> FEOutput:
        """The run so far as an :class:`~fingersim.engine.fe.output.FEOutput`."""
        return FEOutput(history=self.history(), frames=list(self.frames), increments=len(log.increments),
                        newton_iterations=log.newton_iterations, linear_solver=linear_solver,
                        factorizations=factorizations, n_dof=self.model.mesh.n_dof,
                        assembly_time=log.assembly_time, factor_time=log.factor_time, wall_time=wall_time,
                        status=status, message=message)

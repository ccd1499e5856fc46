r"""One increment of the FE step: Newton on the reduced system, with the contact active set.

Unknowns: the free nodal displacements u_f [m] and the plate U2 d [m]. The reduced residual
(nf + 1,) holds the free rows of the internal force ``f_int(u)`` [N] (the vertical rows of the
active contact nodes replaced by their constraints, :mod:`fingersim.engine.fe.contact`) and the
plate row. Its tangent sits on one CSR pattern fixed for the run: ``K_ff`` of the assembler's
tangent, the plate column at the candidates' rows, the plate row over the columns of those
rows, and the (d, d) diagonal; a change of the active set rewrites entries at precomputed
positions, never the pattern.

Newton: full Newton with the consistent tangent of the assembler (the Prony history of the
increment's start fixed), corrections by :func:`fingersim.engine.fe.linear.linear_solver`, a
backtracking line search on the residual norm (halving while the norm does not fall, down to
1e-3). The norm of the exit test is the max-norm of the force rows [N] plus ``GEO_WEIGHT`` times
the max constraint violation [m]; the tolerance is ``tolerance`` times the force scale (the
largest plate force under force control, 1 N otherwise).

The active set changes between Newton iterations, once the residual is below
``SET_UPDATE_RESIDUAL`` x the force scale, instead of after a fully converged pass: changing it
needs no assembly, only the reduced matrix. All pulling nodes leave at once, with those beyond
the contact edge predicted from the sqrt-shaped pressure profile; on a recurring set (cycling)
only the most tensile node leaves per converged pass. The increment is converged when the
residual is below the tolerance and the active set is stable at that state: the same exit test
as converging every active set fully. A tangent is skipped where the new iterate will most
likely pass the exit test anyway (on the last observed quadratic rate r1 = C r0^2).
"""
from __future__ import annotations

import logging
import math
import time as _time

import numba
import numpy as np
import scipy.sparse as sp

from fingersim.case.fe import Procedure
from fingersim.engine.fe.assembly import Assembled, CompositeAssembler
from fingersim.engine.fe.contact import PlateContact
from fingersim.engine.fe.linear import linear_solver
from fingersim.engine.fe.sparse import FreeDofSystem
from fingersim.engine.fe.state import FEState, RunLog
from fingersim.model.fe.model import FORCE_CONTROL, RELEASED, FEModel

log = logging.getLogger(__name__)

SET_UPDATE_RESIDUAL = 0.1  # [-] x the force scale: residual below which Newton may change the set
GEO_WEIGHT = 1e6  # [N/m] weight of the constraint rows (gaps) in the residual norm
# active sets tried in one attempt before it is given up (and the increment cut back): far
# above what a converging increment needs (measured: at most 8 on the 3k and 13k DOF creep
# benchmarks and 4 on the shipped 1 mm and 5 mm cases)
MAX_CONTACT_PASSES = 60


class NewtonFailure(Exception):
    """An attempt at an increment failed (the procedure cuts the increment back)."""


class Solver:
    """Newton and the active set on one increment; the reduced system on a fixed pattern.

    ``procedure``: the case's procedure section; Newton reads ``tolerance``, ``max_iterations``
    and ``line_search``. ``backend``: the linear solver (:func:`~fingersim.engine.fe.linear.linear_solver`).
    """

    def __init__(self, model: FEModel, procedure: Procedure, backend: str = "auto"):
        self.model = model
        self.procedure = procedure
        mesh = model.mesh
        # element matrices in parallel, scattered serially (deterministic): 2.2x faster on 2 idle
        # cores at 13k DOF, no slower on a loaded machine
        self.asm = CompositeAssembler(mesh, model.material_regions(), thickness=model.thickness,
                                      formulation=model.formulation,
                                      parallel=numba.get_num_threads() > 1 and mesh.n_elem >= 64)
        self.pattern = self.asm.pattern
        self.sys = FreeDofSystem(self.pattern, model.fixed)
        self.free = self.sys.free
        self.nf = len(self.free)
        where = np.full(mesh.n_dof, -1, dtype=np.int64)
        where[self.free] = np.arange(self.nf)
        self.sy = where[2 * model.surface + 1]  # reduced index of each surface node's y DOF
        if np.any(self.sy < 0):
            raise ValueError("a contact candidate has a fixed y DOF")
        self.contact = PlateContact(model, self.sy, self.nf)
        self.solver = linear_solver(backend)
        self.log = RunLog()
        # the fixed reduced pattern: K_ff, plus the plate column at the surface rows and the
        # plate row over the columns of the surface rows, plus the (d, d) diagonal
        indptr, indices = self.sys.ff_pattern
        Kp = sp.csr_matrix((np.ones(len(indices)), indices, indptr), shape=(self.nf, self.nf))
        col = sp.csr_matrix((np.ones(len(self.sy)), (self.sy, np.zeros(len(self.sy), dtype=np.int64))),
                            shape=(self.nf, 1))
        row = sp.csr_matrix(np.asarray(Kp[self.sy].sum(axis=0)) != 0, dtype=float)
        A = sp.bmat([[Kp, col], [row, sp.csr_matrix(np.ones((1, 1)))]], format="csr")
        A.sort_indices()
        self.A = A
        n = self.nf + 1
        # positions in A.data of: K_ff entries, the surface rows, the plate column and row
        pos = sp.csr_matrix((np.arange(A.nnz, dtype=np.int64) + 1, A.indices, A.indptr), shape=(n, n))
        kff = pos[:self.nf, :self.nf].tocsr()
        kff.sort_indices()
        assert np.array_equal(kff.indices, indices) and np.array_equal(kff.indptr, indptr)
        self.pos_ff = kff.data - 1
        self.ff_gather = self.sys.ff_gather  # K_ff entries in the assembler's data
        self.pos_dcol = np.asarray(pos[self.sy, self.nf].todense()).ravel().astype(np.int64) - 1
        drow = pos[self.nf, :].tocsr()
        self.drow_cols = drow.indices.astype(np.int64)
        self.pos_drow = drow.data - 1
        self.pos_dd = int(pos[self.nf, self.nf]) - 1
        self.pos_diag_sy = np.asarray(pos[self.sy, self.sy]).ravel().astype(np.int64) - 1
        # the entries of every surface row, flat: their owner (index into surface), their
        # position in A.data and in the assembler's data, and the plate-row position of their column
        colmap = np.full(n, -1, dtype=np.int64)
        colmap[self.drow_cols] = np.arange(len(self.drow_cols))
        lens = indptr[self.sy + 1] - indptr[self.sy]
        self.srow_owner = np.repeat(np.arange(len(self.sy)), lens)
        flat = np.concatenate([np.arange(indptr[r], indptr[r + 1]) for r in self.sy]) if len(self.sy) else \
            np.zeros(0, dtype=np.int64)
        self.srow_pos = self.pos_ff[flat]
        self.srow_src = self.ff_gather[flat]
        self.srow_drow = self.pos_drow[colmap[indices[flat]]]
        self.visc_new = self.asm.new_state()
        self._quad = None  # [1/N] the last observed Newton rate C in r1 = C r0^2
        self.F_ref = (max(float(np.max(np.abs(model.amp_value))), 1e-12) if model.control == "force" else 1.0)

    @property
    def linear_backend(self) -> str:
        return self.solver.backend

    @property
    def n_factorizations(self) -> int:
        return int(self.solver.n_factorizations)

    def new_state(self) -> FEState:
        """The state at t = 0: undeformed, the plate touching the apex, nothing held."""
        m = self.model
        return FEState(0.0, np.zeros(m.mesh.n_dof), 0.0, np.zeros(len(m.surface), dtype=bool), self.asm.new_state())

    # ---- the reduced system -------------------------------------------------------------------
    def _worst_place(self, r: np.ndarray) -> str:
        """Where the force residual is largest: the node, its DOF and an element holding it."""
        force = np.abs(np.where(np.isfinite(r[:self.nf]), r[:self.nf], np.inf))
        k = int(np.argmax(force))
        dof = int(self.free[k])
        node = dof // 2
        elems = np.flatnonzero((self.model.mesh.elements == node).any(axis=1))
        where = f"element {int(elems[0])}" if elems.size else "no element"
        return f"worst: node {node} ({'xy'[dof % 2]}), {where}"

    def _assemble(self, u: np.ndarray, dt: float, state: FEState, tangent: bool = True) -> Assembled:
        """Internal force (and tangent) at u (n_dof,) [m]: the only expensive part of an evaluation."""
        t0 = _time.perf_counter()
        res = self.asm.assemble(u, dt=dt, state_old=state.visc if self.asm.viscous else None,
                                state_new=self.visc_new if self.asm.viscous else None, tangent=tangent)
        self.log.assembly_time += _time.perf_counter() - t0
        if not res.ok:
            raise NewtonFailure(f"{res.n_bad} element(s) inverted (J <= 0), worst element {res.worst_element}")
        return res

    def _residual(self, f, u, d, t, state: FEState, active, mode) -> np.ndarray:
        """Reduced residual (nf + 1,): free force rows, constraint rows of the active nodes, plate row."""
        r = np.empty(self.nf + 1)
        r[:self.nf] = f[self.free]
        self.contact.fill_rows(r, f, u, d, t, active, mode, state.d)
        return r

    def _matrix(self, kd: np.ndarray, active: np.ndarray, mode: int) -> sp.csr_matrix:
        """The reduced tangent (shared ``self.A``) from the assembler's data ``kd`` (vectorised)."""
        data = self.A.data
        data[:] = 0.0
        data[self.pos_ff] = kd[self.ff_gather]
        sel = active[self.srow_owner]
        if mode == FORCE_CONTROL:  # plate row: d/du of the sum of the active nodes' f_y
            np.add.at(data, self.srow_drow[sel], kd[self.srow_src[sel]])
        data[self.srow_pos[sel]] = 0.0  # constraint rows: u_yi - d
        data[self.pos_diag_sy[active]] = 1.0
        data[self.pos_dcol[active]] = -1.0
        if mode != FORCE_CONTROL:
            data[self.pos_dd] = 1.0
        return self.A

    # ---- one increment: Newton with the active set updated along the iterations --------------
    def increment(self, state: FEState, t: float, dt: float, u0=None, d0=None, active0=None):
        """Converge the increment to t from the predictor (u0, d0, active0) (default: the
        converged state). Returns (new state, f_int (n_dof,) [N], iterations, contact passes,
        control mode); raises :class:`NewtonFailure`.

        Full Newton with the consistent tangent of the current active set. The active set is
        updated between Newton iterations once the residual is small (all pulling nodes leave,
        all penetrating ones join; changing it needs no new assembly, only the reduced matrix);
        if a set recurs (cycling), only the most tensile node leaves per change, as in a
        pass-by-pass active-set loop. The increment is converged when the residual is below the
        tolerance and the active set is stable at that state: the same exit test as converging
        each pass fully.
        """
        m = self.model
        s = self.procedure
        c = self.contact
        mode = m.mode(t)
        n_surf = len(m.surface)
        tol = s.tolerance * self.F_ref
        loose = max(tol, SET_UPDATE_RESIDUAL * self.F_ref)  # below this the reactions may change the set
        u = state.u.copy()
        d = state.d
        if u0 is not None:
            u, d = u0.copy(), (state.d if mode == RELEASED else d0)
        m.prescribe(u, t)  # the [[boundary]] displacement tables at t
        if mode == RELEASED:
            active = np.zeros(n_surf, dtype=bool)
        else:
            active = state.active.copy() if active0 is None else active0.copy()
            if mode == FORCE_CONTROL and not active.any():
                # a force on a plate touching nothing has no equilibrium: hold the highest node
                # (under displacement control the plate is placed, and nodes join as they touch)
                active[c.highest_gap_node(u, d)] = True
        try:
            res = self._assemble(u, dt, state)
        except NewtonFailure:
            if u0 is None:
                raise
            u, d = state.u.copy(), state.d  # the predictor inverted an element: start from the state
            m.prescribe(u, t)
            res = self._assemble(u, dt, state)
        if mode != RELEASED and u0 is not None and active0 is None:
            # the predictor may already penetrate: start with those nodes held
            _, join, _ = c.change(res.f_int, u, d, active)
            active |= join
        f = res.f_int
        r = self._residual(f, u, d, t, state, active, mode)
        A = self._matrix(res.data, active, mode)
        norm = _eq_norm(r, self.sy[active], self.nf)
        seen = {active.tobytes()}
        cautious = False
        iterations = 0
        norm_prev = None  # the residual before the last correction (same active set)
        it_set = 0  # iterations since the last change of the active set
        passes = 1
        while True:
            converged = norm <= tol and (iterations > 0 or u0 is not None)
            log.debug("t = %.6g s: iteration %d, residual %.3e N, %d active", t, iterations, norm, int(active.sum()))
            if mode != RELEASED and (converged or (norm <= loose and it_set > 0 and not cautious)):
                leave, join, lam = c.change(f, u, d, active)
                if leave.any() or join.any():
                    new = c.next_set(active, leave, join, lam, cautious)
                    if not new.any():
                        if mode == FORCE_CONTROL:
                            raise NewtonFailure("the active set emptied under a positive plate force")
                    key = new.tobytes()
                    if key in seen and not cautious:
                        cautious = True  # cycling: fall back to one release per converged pass
                        new = active
                        if converged:
                            new = active | join
                            if leave.any():
                                new[np.flatnonzero(leave)[np.argmin(lam[leave])]] = False
                            key = new.tobytes()
                    if new is not active:
                        seen.add(key)
                        active = new
                        passes += 1
                        if passes > MAX_CONTACT_PASSES:
                            raise NewtonFailure("the contact active set did not settle")
                        it_set = 0
                        r = self._residual(f, u, d, t, state, active, mode)
                        A = None  # built from the tangent at u when the next correction needs it
                        norm_prev = None
                        norm = _eq_norm(r, self.sy[active], self.nf)
                        continue
                if converged:
                    break
            elif converged:
                break
            if it_set >= s.max_iterations:
                raise NewtonFailure(f"no convergence in {it_set} iterations (residual {norm:.3g} N; "
                                    f"{self._worst_place(r)})")
            if not np.all(np.isfinite(r)):
                raise NewtonFailure(f"non-finite residual ({self._worst_place(r)})")
            if res.data is None:  # the last evaluation skipped the tangent: it is needed now
                res = self._assemble(u, dt, state)
                f = res.f_int
                A = None
            if A is None:
                A = self._matrix(res.data, active, mode)
            t0 = _time.perf_counter()
            # the correction to 1e-6 of the residual (far below the quadratic term of Newton) but
            # no further than 1 % of the Newton tolerance, in the norm of the exit test
            # (constraint rows weighted as in _eq_norm): the exit test judges the answer
            w = np.ones(self.nf + 1)
            w[self.sy[active]] = GEO_WEIGHT
            self.solver.set_accuracy(w, atol=max(0.01 * tol, 1e-6 * norm))
            try:
                self.solver.factor(A)
                dz = -self.solver.solve(r)
            except RuntimeError as err:
                raise NewtonFailure(f"singular tangent ({err})") from None
            self.log.factor_time += _time.perf_counter() - t0
            iterations += 1
            it_set += 1
            # skip the tangent where the new iterate will most likely pass the exit test: on a
            # quadratic rate r1 = C r0^2, C the last one observed (this increment or the last)
            want_k = not (self._quad is not None and self._quad * norm * norm <= 0.01 * tol)
            norm_prev = norm
            alpha = 1.0
            while True:
                u_try = u.copy()
                u_try[self.free] += alpha * dz[:self.nf]
                d_try = d + alpha * dz[self.nf]
                try:
                    res_new = self._assemble(u_try, dt, state, tangent=want_k)
                    r_new = self._residual(res_new.f_int, u_try, d_try, t, state, active, mode)
                    norm_new = _eq_norm(r_new, self.sy[active], self.nf)
                    good = np.isfinite(norm_new)
                except NewtonFailure:
                    good = False
                if good and (not s.line_search or norm_new < norm or norm_new <= tol or alpha < 0.1):
                    break
                if not s.line_search and not good:
                    raise NewtonFailure("the Newton step inverted an element")
                alpha *= 0.5
                if alpha < 1e-3:
                    raise NewtonFailure("line search failed")
            if alpha == 1.0 and norm_prev is not None and norm_prev > 0.0 and norm_new > 0.0:
                self._quad = norm_new / norm_prev ** 2
            u, d, r, res, norm = u_try, d_try, r_new, res_new, norm_new
            f = res.f_int
            A = None
        if mode == RELEASED:
            d = c.resting_height(u)  # the plate rests on the highest point, zero force
        visc = self.visc_new.copy() if self.asm.viscous else state.visc
        return FEState(t, u, d, active, visc), f.copy(), iterations, passes, mode


def _eq_norm(r: np.ndarray, constraint_rows: np.ndarray, nf: int) -> float:
    """Max-norm of the force residual [N] (constraint rows and the plate row scaled apart)."""
    mask = np.ones(len(r), dtype=bool)
    mask[constraint_rows] = False
    mask[nf] = False
    force = float(np.abs(r[mask]).max(initial=0.0))
    geo = float(np.abs(r[constraint_rows]).max(initial=0.0)) if len(constraint_rows) else 0.0
    return max(force, abs(float(r[nf])) if r[nf] == r[nf] else math.inf) + GEO_WEIGHT * geo

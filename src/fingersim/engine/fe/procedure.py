r"""The quasi-static viscous step of the FE fingertip (the analogue of Abaqus' ``*VISCO``).

Unknowns: the free nodal displacements u_f [m] and the plate displacement d [m] (U2 of the
plate, negative = down); the plate is flat, rigid, frictionless, at height h0 + d.

Contact (exact, active set): a surface node i in the active set A is held on the plate,
y_i = Y_i + u_yi = h0 + d; its vertical equilibrium row is replaced by that constraint and its
reaction lambda_i = -f_int,yi [N] (>= 0) is what the plate pushes with. The plate row is
``sum_{i in A} f_int,yi + F(t) = 0`` (force control), ``d = d(t)`` (displacement control), or
``d = 0`` with A empty once the force is back to zero (release: the skin recovers freely and the
plate follows the surface at zero force, d = max_i y_i - h0). The active set is updated (nodes
with lambda < 0 leave, nodes that penetrate join) until it is stable at a converged Newton state,
so penetration is zero for active nodes and below ``GAP_TOL`` for the others.

Newton: full Newton on the reduced system (fixed CSR pattern of the free block plus the plate
row and column), with the consistent tangent of the assembler and a backtracking line search on
the residual norm. Increments: automatic, limited by CETOL on the viscous strain increment
(see :func:`viscous_error`), cut back by 4 on a Newton failure down to ``min_increment``, and
landing exactly on the amplitude's breakpoints and the output frames.

What keeps the step cheap (none of it changes the exit test, so the answers stay those of
converging every active set fully; measured on the 13k-DOF fingertip: 383 -> ~145 Newton
iterations, 82 s -> ~13 s with SuperLU):

* predictor: within one segment of the amplitude the increment starts from the last
  increment's rate, ``u0 = u_n + (dt / dt_n)(u_n - u_n-1)`` (same for d), its penetrating
  nodes held and the held nodes whose extrapolated reaction turns to tension released; a
  predictor already within the tolerance is accepted;
* the active set changes between Newton iterations (once the residual is below
  ``SET_UPDATE_RESIDUAL`` x the force scale) instead of after a fully converged pass: changing
  it needs no assembly, only the reduced matrix (vectorised on precomputed positions); all
  pulling nodes leave at once, with those beyond the contact edge predicted from the
  sqrt-shaped pressure profile; on a recurring set (cycling) it falls back to releasing the
  most tensile node per converged pass;
* the linear solver (:func:`_linear_solver`): SuperLU with its ordering computed once for the
  fixed pattern, and the factors of an earlier tangent used as the preconditioner of GMRES
  for the exact Newton correction (refactorised when they stop preconditioning well).
"""
from __future__ import annotations

import logging
import math
import time as _time
from dataclasses import dataclass, field
from typing import Callable

import numba
import numpy as np
import scipy.sparse as sp

from fingersim.engine.fe.assembly import Assembler
from fingersim.engine.fe.elements import extrapolate
from fingersim.engine.fe.sparse import FreeDofSystem, LinearSolver, csr_pattern
from fingersim.errors import SimulationError
from fingersim.model.fe.model import DISP_CONTROL, FORCE_CONTROL, RELEASED, FEModel

log = logging.getLogger(__name__)

GAP_TOL = 1e-9  # [m] penetration allowed to an inactive surface node
SET_UPDATE_RESIDUAL = 0.1  # [-] x the force scale: residual below which Newton may change the set
_GEO_WEIGHT = 1e6  # [N/m] weight of the constraint rows (gaps) in the residual norm


@dataclass
class FEState:
    """The converged state at time t."""

    t: float
    u: np.ndarray  # (n_dof,) [m]
    d: float  # [m] plate U2
    active: np.ndarray  # (m,) bool over model.surface
    visc: np.ndarray  # Prony history (ne, nq, rows, 4) [Pa], or an empty array


@dataclass
class StepSettings:
    initial_increment: float = 0.05
    min_increment: float = 1e-5
    max_increment: float = 0.5
    cetol: float = 2e-3
    max_iterations: int = 25
    tolerance: float = 1e-8
    line_search: bool = True
    max_contact_passes: int = 60


@dataclass
class IncrementRecord:
    t: float
    dt: float
    iterations: int
    cutbacks: int
    contact_passes: int
    viscous_error: float


@dataclass
class RunLog:
    increments: list[IncrementRecord] = field(default_factory=list)
    assembly_time: float = 0.0
    factor_time: float = 0.0
    wall_time: float = 0.0


class NewtonFailure(Exception):
    pass


class Solver:
    """Newton and the active set on one increment; the reduced system on a fixed pattern."""

    def __init__(self, model: FEModel, settings: StepSettings, backend: str = "auto", recycle: bool = True):
        self.model = model
        self.settings = settings
        mesh = model.mesh
        # element matrices in parallel, scattered serially (deterministic): 2.2x faster on 2 idle
        # cores at 13k DOF, no slower on a loaded machine
        self.asm = Assembler(mesh, model.material, thickness=model.thickness, formulation=model.formulation,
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
        self.solver = _linear_solver(backend, recycle)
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
        self.ff_gather = self.sys._ff[2]  # K_ff entries in the assembler's data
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
        self.visc_scratch = self.asm.new_state()
        self._Y = mesh.nodes[model.surface, 1]
        # rank of each surface node by its distance from the highest one (the apex)
        apex = mesh.nodes[model.surface[int(np.argmax(self._Y))]]
        self._dist = np.hypot(*(mesh.nodes[model.surface] - apex).T)  # (m,) [m]
        self._weight = _tributary_weights(mesh, model.surface)  # (m,) [m]
        self._sy_dof = 2 * model.surface + 1
        self._quad = None  # [1/N] the last observed Newton rate C in r1 = C r0^2
        self.F_ref = (max(float(np.max(np.abs(model.amp_value))), 1e-12) if model.control == "force" else 1.0)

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

    def _assemble(self, u, dt, state: FEState, tangent=True):
        """Internal force (and tangent) at u: the only expensive part of an evaluation."""
        t0 = _time.perf_counter()
        res = self.asm.assemble(u, dt=dt, state_old=state.visc if self.asm.viscous else None,
                                state_new=self.visc_new if self.asm.viscous else None, tangent=tangent)
        self.log.assembly_time += _time.perf_counter() - t0
        if not res.ok:
            raise NewtonFailure(f"{res.n_bad} element(s) inverted (J <= 0), worst element {res.worst_element}")
        return res

    def _residual(self, f, u, d, t, state: FEState, active, mode):
        """Reduced residual (nf + 1,): free force rows, constraint rows of the active nodes, plate row."""
        m = self.model
        r = np.empty(self.nf + 1)
        r[:self.nf] = f[self.free]
        act = np.flatnonzero(active)
        rows = self.sy[act]
        r[rows] = (self._Y[act] + u[self._sy_dof[act]]) - (m.h0 + d)  # constraint rows
        if mode == FORCE_CONTROL:
            r[self.nf] = f[self._sy_dof[act]].sum() + m.plate_target(t)
        elif mode == DISP_CONTROL:
            r[self.nf] = d - m.plate_target(t)
        else:
            r[self.nf] = d - state.d  # held; the plate is placed on the surface afterwards
        return r

    def _matrix(self, kd, active, mode):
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

    def _residual_and_matrix(self, u, d, t, dt, state: FEState, active, mode, tangent=True):
        res = self._assemble(u, dt, state, tangent)
        r = self._residual(res.f_int, u, d, t, state, active, mode)
        return r, res.f_int, (self._matrix(res.data, active, mode) if tangent else None)

    def _beyond_edge(self, lam, held, n_fit: int = 4):
        """(m,) bool: held nodes beyond the predicted edge of the contact zone around the apex.

        Near the edge of a smooth contact the pressure goes like sqrt(a - s) (s the distance
        from the apex), so p^2 is linear in s: a least-squares line through the outermost
        ``n_fit`` held nodes' p^2 = (lam / tributary weight)^2 gives the edge a. Releasing what
        lies beyond it at once saves the one-node-per-iteration peeling of an active set that
        started too wide. Only the path to the active set changes: the exit test does not.
        """
        idx = np.flatnonzero(held)
        out = np.zeros(len(held), dtype=bool)
        if len(idx) < n_fit + 2:
            return out
        idx = idx[np.argsort(self._dist[idx])][-n_fit:]
        p = lam[idx] / self._weight[idx]
        if np.any(p <= 0.0):
            return out
        sx = self._dist[idx]
        slope, icpt = np.polyfit(sx, p * p, 1)
        if not slope < 0.0:
            return out
        a = -icpt / slope
        return held & (self._dist > a)

    def _contact_change(self, f, u, d, active):
        """(leave, join) masks over the surface: active nodes pulling, inactive ones penetrating."""
        m = self.model
        lam = -f[self._sy_dof]
        gap = (m.h0 + d) - (self._Y + u[self._sy_dof])
        lam_tol = 1e-9 * max(1.0, float(np.abs(lam[active]).max(initial=0.0)))
        return active & (lam < -lam_tol), ~active & (gap < -GAP_TOL), lam

    # ---- one increment: Newton with the active set updated along the iterations --------------
    def increment(self, state: FEState, t: float, dt: float, u0=None, d0=None, active0=None):
        """Converge the increment to t from the predictor (u0, d0) (default: the converged state).

        Full Newton with the consistent tangent of the current active set. The active set is
        updated between Newton iterations once the residual is small (all pulling nodes leave,
        all penetrating ones join; changing it needs no new assembly, only the reduced matrix);
        if a set recurs (cycling), only the most tensile node leaves per change, as in a
        pass-by-pass active-set loop. The increment is converged when the residual is below the
        tolerance and the active set is stable at that state: the same exit test as converging
        each pass fully.
        """
        m = self.model
        s = self.settings
        mode = m.mode(t)
        n_surf = len(m.surface)
        tol = s.tolerance * self.F_ref
        loose = max(tol, SET_UPDATE_RESIDUAL * self.F_ref)  # below this the reactions may change the set
        u = state.u.copy()
        d = state.d
        if u0 is not None:
            u, d = u0.copy(), (state.d if mode == RELEASED else d0)
        if mode == RELEASED:
            active = np.zeros(n_surf, dtype=bool)
        else:
            active = state.active.copy() if active0 is None else active0.copy()
            if mode == FORCE_CONTROL and not active.any():
                # a force on a plate touching nothing has no equilibrium: hold the highest node
                # (under displacement control the plate is placed, and nodes join as they touch)
                y = self._Y + u[self._sy_dof]
                active[int(np.argmax(y - (m.h0 + d)))] = True
        try:
            res = self._assemble(u, dt, state)
        except NewtonFailure:
            if u0 is None:
                raise
            u, d = state.u.copy(), state.d  # the predictor inverted an element: start from the state
            res = self._assemble(u, dt, state)
        if mode != RELEASED and u0 is not None and active0 is None:
            # the predictor may already penetrate: start with those nodes held
            _, join, _ = self._contact_change(res.f_int, u, d, active)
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
                leave, join, lam = self._contact_change(f, u, d, active)
                if leave.any() or join.any():
                    new = active | join
                    if leave.any():
                        if cautious:  # release the most tensile one first: the others may follow
                            new[np.flatnonzero(leave)[np.argmin(lam[leave])]] = False
                        else:
                            new &= ~leave
                            new &= ~self._beyond_edge(lam, active & ~leave)
                            if not new.any():
                                new = (active | join) & ~leave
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
                        if passes > s.max_contact_passes:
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
            if hasattr(self.solver, "set_accuracy"):
                # the correction to 1e-6 of the residual (far below the quadratic term of Newton)
                # but no further than 1 % of the Newton tolerance, in the norm of the exit test
                # (constraint rows weighted as in _eq_norm): the exit test judges the answer
                w = np.ones(self.nf + 1)
                w[self.sy[active]] = _GEO_WEIGHT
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
            y = self._Y + u[self._sy_dof]
            d = float(y.max() - m.h0)  # the plate rests on the highest point, zero force
        visc = self.visc_new.copy() if self.asm.viscous else state.visc
        return FEState(t, u, d, active, visc), f.copy(), iterations, passes, mode


def _tributary_weights(mesh, surface: np.ndarray) -> np.ndarray:
    """(m,) [m]: consistent-load weight of each surface node (corners L/6, midsides 2 L/3 of
    each quadratic face; chord lengths), for contact pressures from nodal reactions. Ones if
    the mesh has no surface faces."""
    try:
        from fingersim.model.fe.geometry import boundary_faces

        _, _, faces = boundary_faces(mesh, "surface")
    except Exception:  # noqa: BLE001  (a mesh without face information: equal weights)
        return np.ones(len(surface))
    faces = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
    X = mesh.nodes
    L = np.hypot(*(X[faces[:, 1]] - X[faces[:, 0]]).T)
    w = np.zeros(mesh.n_node)
    np.add.at(w, faces[:, 0], L / 6)
    np.add.at(w, faces[:, 1], L / 6)
    np.add.at(w, faces[:, 2], 2 * L / 3)
    w = w[surface]
    return np.where(w > 0, w, max(float(w.max(initial=0.0)), 1.0))


def default_backend() -> str:
    """``"pardiso"`` where py-mkl-pardiso imports (Linux x86-64), else ``"splu"``."""
    try:
        import pymklpardiso  # noqa: F401, PLC0415
    except Exception:  # noqa: BLE001  (ImportError, a missing shared library)
        return "splu"
    return "pardiso"


def _linear_solver(backend: str, recycle: bool = True):
    """The linear solver behind Newton. ``"auto"``: :func:`default_backend`. ``"splu"``: SuperLU with the ordering kept per pattern
    (:class:`~fingersim.engine.fe.reordered.ReorderedSplu`); other names go to
    :class:`~fingersim.engine.fe.sparse.LinearSolver` (falling back to splu if absent).
    ``recycle``: wrap it in :class:`~fingersim.engine.fe.krylov.RecycledLU` (exact Newton
    corrections by GMRES preconditioned with the last factors; factorise only when they no
    longer precondition well)."""
    if backend == "auto":
        backend = default_backend()
    if backend == "splu":
        from fingersim.engine.fe.reordered import ReorderedSplu

        inner = ReorderedSplu()
    else:
        inner = LinearSolver(backend, fallback=True)
    if not recycle:
        return inner
    from fingersim.engine.fe.krylov import RecycledLU

    return RecycledLU(inner)


def _eq_norm(r: np.ndarray, constraint_rows: np.ndarray, nf: int) -> float:
    """Max-norm of the force residual [N] (constraint rows and the plate row scaled apart)."""
    mask = np.ones(len(r), dtype=bool)
    mask[constraint_rows] = False
    mask[nf] = False
    force = float(np.abs(r[mask]).max(initial=0.0))
    geo = float(np.abs(r[constraint_rows]).max(initial=0.0)) if len(constraint_rows) else 0.0
    return max(force, abs(float(r[nf])) if r[nf] == r[nf] else math.inf) + _GEO_WEIGHT * geo


def viscous_error(material, visc_old: np.ndarray, visc_new: np.ndarray, dt: float) -> float:
    r"""CETOL-like error of an increment: the change over the increment of the viscous strain
    rate, times dt, at the worst point and term::

        e = max |dt (eps_v'(t_{n+1}) - eps_v'(t_n))|,   eps_v,i' = (g_i S0iso - Q_i) / (tau_i 2 mu0)

    the rate of the internal variable of term i (Q_i' = (g_i S0iso - Q_i)/tau_i) turned into a
    strain by the instantaneous shear modulus. For the linear-in-time stress update this is the
    size of the first neglected term, as Abaqus' CETOL bounds the creep strain increment error.
    """
    if visc_new.size == 0:
        return 0.0
    g = material.terms[:, 0]
    tau = material.terms[:, 2]
    n = len(g)
    mu0 = material.instantaneous.mu0

    def rate(st):
        Q = st[:, :, :n, :3]
        S0 = st[:, :, 2 * n:2 * n + 1, :3]
        return (g[None, None, :, None] * S0 - Q) / tau[None, None, :, None]

    diff = rate(visc_new) - rate(visc_old)
    return float(np.abs(diff).max() * dt / (2.0 * mu0))


ProgressFn = Callable[[float, float], None]


def run_procedure(model: FEModel, settings: StepSettings, frame_times, progress: ProgressFn | None = None,
                  on_increment=None, backend: str = "auto"):
    """Run the step. ``on_increment(state, f_int, record, mode)`` is called after every
    converged increment (and once for t = 0). Raises SimulationError with ``.partial`` = the last
    converged FEState on failure."""
    solver = Solver(model, settings, backend)
    mesh = model.mesh
    state = FEState(0.0, np.zeros(mesh.n_dof), 0.0, np.zeros(len(model.surface), dtype=bool),
                    solver.asm.new_state())
    breaks = sorted(set(float(x) for x in model.amp_time if 0 < x <= model.duration)
                    | {float(x) for x in frame_times if 0 < x <= model.duration} | {model.duration})
    t_start = _time.perf_counter()
    if on_increment is not None:
        on_increment(state, np.zeros(mesh.n_dof), IncrementRecord(0.0, 0.0, 0, 0, 0, 0.0), model.mode(0.0), solver)
    dt = settings.initial_increment
    s = settings
    n_inc = 0
    prev, prev_dt = None, 0.0  # the state before the last increment, and that increment
    lam_prev, lam_n = None, np.zeros(len(model.surface))  # contact reactions [N] of prev and state
    while state.t < model.duration * (1 - 1e-12):
        nxt = next(b for b in breaks if b > state.t * (1 + 1e-12) + 1e-15)
        cutbacks = 0
        while True:
            dt_try = min(dt, nxt - state.t)
            if nxt - state.t - dt_try < 1e-9 * dt_try or nxt - (state.t + dt_try) < 0.25 * s.min_increment:
                dt_try = nxt - state.t  # land on the breakpoint
            t_new = state.t + dt_try
            u0 = d0 = active0 = None
            if prev is not None and _segment(model, t_new) == _segment(model, state.t) \
                    and model.mode(t_new) == model.mode(state.t):
                # predictor: the last increment's rate, within one segment of the amplitude
                rate = dt_try / prev_dt
                u0 = state.u + rate * (state.u - prev.u)
                d0 = state.d + rate * (state.d - prev.d)
                if lam_prev is not None:
                    # nodes held in both states whose reaction, extrapolated, turns to tension
                    # leave (the contact edge recedes by several nodes per increment on unloading)
                    both = state.active & prev.active
                    lam_x = lam_n + rate * (lam_n - lam_prev)
                    a0 = state.active & ~(both & (lam_x < 0.0))
                    active0 = a0 if a0.any() else None
            if model.mode(t_new) == model.mode(state.t):
                grown = predicted_contact(solver._dist, model, state, prev, t_new)
                if grown is not None:
                    active0 = grown
            try:
                new, f, its, passes, mode = solver.increment(state, t_new, dt_try, u0, d0, active0)
                err = viscous_error(model.material, state.visc, new.visc, dt_try) if solver.asm.viscous else 0.0
                if err > s.cetol and dt_try > s.min_increment * 1.0001:
                    dt = max(s.min_increment, dt_try * max(0.25, 0.8 * math.sqrt(s.cetol / err)))
                    cutbacks += 1
                    continue
                break
            except NewtonFailure as why:
                cutbacks += 1
                if dt_try <= s.min_increment * 1.0001:
                    msg = (f"Newton failed at t = {t_new:.6g} s with the minimum increment "
                           f"{dt_try:.3g} s: {why}; the last converged state (t = {state.t:.6g} s) is kept")
                    log.error(msg)
                    err_ = SimulationError(msg, time=t_new, partial=state)
                    raise err_ from None
                dt = max(s.min_increment, 0.25 * dt_try)
                log.info("cutback at t = %.6g s: %s; dt -> %.3g s", t_new, why, dt)
        n_inc += 1
        rec = IncrementRecord(t_new, dt_try, its, cutbacks, passes, err)
        solver.log.increments.append(rec)
        prev, prev_dt = state, dt_try
        state = new
        lam_prev, lam_n = lam_n, np.where(new.active, -f[2 * model.surface + 1], 0.0)
        if on_increment is not None:
            on_increment(state, f, rec, mode, solver)
        if progress is not None:
            progress(state.t, model.duration)
        # next increment: grow by the CETOL margin (at most x1.5), within the bounds
        grow = 1.5 if err <= 0 else min(1.5, 0.8 * math.sqrt(s.cetol / err))
        if cutbacks == 0:
            dt = dt_try * max(1.0, grow) if dt_try >= dt * 0.999 else dt
        dt = float(np.clip(dt, s.min_increment, s.max_increment))
    solver.log.wall_time = _time.perf_counter() - t_start
    return state, solver


def predicted_contact(dist: np.ndarray, model: FEModel, state: FEState, prev: FEState | None,
                      t_new: float) -> np.ndarray | None:
    """(m,) bool: the contact zone predicted at ``t_new`` under a changing plate force, or None.

    The half-width of a smooth contact grows as a power of the load, a ~ F^beta (beta = 1/2 for
    2D Hertz), so the edge is extrapolated with the exponent of the last two increments (within
    [0.2, 1]; 1/2 without them). The nodes within the predicted edge (``dist`` (m,) [m]: their
    distance from the apex) start the increment held. Only the starting set changes: the active
    set is still settled by the exact test at convergence. None under displacement control, at
    a hold, and at and after the release.
    """
    if model.control != "force" or int(state.active.sum()) < 3:
        return None
    f_n, f_new = model.plate_target(state.t), model.plate_target(t_new)
    if not (f_n > 0.0 and f_new > 0.0) or abs(f_new / f_n - 1.0) < 1e-6:
        return None
    a_n = float(dist[state.active].max())
    beta = 0.5
    if prev is not None and int(prev.active.sum()) >= 3 and _segment(model, prev.t) == _segment(model, state.t):
        f_p = model.plate_target(prev.t)
        a_p = float(dist[prev.active].max())
        if f_p > 0.0 and a_p > 0.0 and abs(math.log(f_n / f_p)) > 1e-6:
            beta = float(np.clip(math.log(a_n / a_p) / math.log(f_n / f_p), 0.2, 1.0))
    a_pred = a_n * (f_new / f_n) ** beta
    return dist <= a_pred * (1.0 + 1e-9)


def _segment(model: FEModel, t: float) -> int:
    """Index of the amplitude segment (t_k-1, t_k] holding t (0 for t = 0)."""
    return int(np.searchsorted(model.amp_time, t * (1 - 1e-12) - 1e-15, side="left"))


def point_output(solver: Solver, state_prev_visc, state: FEState, dt: float, assembler=None):
    """(LE, S) at the integration points (ne, nq, 4) for a converged state. ``assembler``: one
    over a subset of the elements (same mesh and material; the other rows are NaN), default
    the solver's (all elements)."""
    asm = solver.asm if assembler is None else assembler
    if asm.viscous:
        return asm.output(state.u, dt=dt, state_old=state_prev_visc, state_new=solver.visc_scratch)
    return asm.output(state.u)


def sensor_values(mesh, le_pts: np.ndarray, s_pts: np.ndarray, node: int) -> tuple[float, float]:
    """LE22 [-] and S22 [Pa] at a node: extrapolated from each element containing it, averaged."""
    elems, local = np.nonzero(mesh.elements == node)
    le = extrapolate_subset(mesh, le_pts, elems)
    sg = extrapolate_subset(mesh, s_pts, elems)
    return float(np.mean(le[np.arange(len(elems)), local, 1])), float(np.mean(sg[np.arange(len(elems)), local, 1]))


def extrapolate_subset(mesh, values, elems):
    from fingersim.engine.fe.elements import element_type

    et = element_type(mesh.kind)
    return np.einsum("aq,eqk->eak", et.extrapolation, values[elems])


def nodal_fields(mesh, le_pts, s_pts):
    from fingersim.engine.fe.elements import nodal_average

    return nodal_average(mesh, le_pts), nodal_average(mesh, s_pts)


__all__ = ["FEModel", "FEState", "StepSettings", "run_procedure", "point_output", "sensor_values",
           "nodal_fields", "viscous_error", "extrapolate", "csr_pattern"]

r"""One increment of the FE fingertip against a rigid shaped indenter with Coulomb friction:
a semi-smooth Newton method on the equilibrium and the complementarity functions together.

Unknowns: the free nodal displacements u_f [m], the indenter's displacement d = (U1, U2) [m],
and per surface node j its normal and tangential multipliers lam_N,j, lam_T,j [N]. The
equations (the contact kinematics of :mod:`fingersim.engine.fe.mortar`, ``z`` = (u, d) the
extended DOFs)::

    f_int(u) - B_N^T lam_N - B_T^T lam_T = 0               free rows of the skin
    -(B_N^T lam_N + B_T^T lam_T)_a - F_a(t) = 0            axis a under force control
    c_N (d_a - d_a(t)) = 0                                 axis a under displacement control
    C_N(g~_j, u~_T,j, lam_j) = 0, C_T(...) = 0              every surface node

where ``(B_N^T lam_N + B_T^T lam_T)_a`` is the force of the skin on the indenter along a, so
``F_a`` is the force its drive applies (RF_a); the normal axis' table is the pressing force
towards the finger, ``F_2 = +-F_N`` (side below: +). ``C_N``, ``C_T`` are Alart and Curnier's
complementarity functions (:mod:`fingersim.engine.fe.friction`) of the weighted gap and of the
weighted slip *over the increment*: friction is carried incrementally, so the slip path, the
accumulated slip and the dissipation follow the increments.

Newton: every iteration linearises each node in its current state (open, stick, slip: the
generalised Jacobian of the semi-smooth functions, consistent, so convergence is quadratic once
the states settle) and solves the whole system, on one sparse pattern for the run, with the
FE engine's linear solver (:mod:`fingersim.engine.fe.linear`: the factors of an earlier
iteration precondition GMRES for the exact correction; a change of states is a low-rank change
of the matrix). The exit test is the max-norm of
all the rows [N] (the complementarity rows of every node in the state its own multipliers and
gap give, whatever state steered the last step) below ``tolerance`` x the force scale; the
zeros do not depend on ``c_N``, ``c_T``, so the answer is exact, not a penalty approximation.

Steering (none of it changes the exit test):
* under force control with no node closed, the node nearest the object is linearised closed
  (a force on an indenter touching nothing has no equilibrium);
* a node whose state still flips twice within four iterations after the first twelve
  (chattering, :func:`~fingersim.engine.fe.friction.flips`): every node's state is held for the
  rest of the attempt (a hysteresis on the state switch), the chattering ones in the last closed
  state of their cycle; the attempt converges when every row passes the exit test in the held
  states and no node violates its own law by more than :data:`CHATTER_BAND` of the largest nodal normal force
  (logged); otherwise it fails naming the chattering nodes, and the increment is cut back;
* released (the normal force back to zero under force control): every node open, the indenter
  held, and afterwards placed back on the surface at zero force (it follows the skin).
"""
from __future__ import annotations

import logging
import math
import time as _time
from dataclasses import dataclass, field

import numba
import numpy as np
import scipy.sparse as sp

from fingersim.case.fe import Procedure
from fingersim.engine.fe.assembly import CompositeAssembler
from fingersim.engine.fe.friction import OPEN, SLIP, STICK, STATE_NAMES, Friction, flips, linearise
from fingersim.engine.fe.linear import linear_solver
from fingersim.engine.fe.mortar import Kinematics, SegmentContact
from fingersim.engine.fe.newton import NewtonFailure
from fingersim.engine.fe.sparse import FreeDofSystem
from fingersim.engine.fe.state import FEState, RunLog
from fingersim.model.fe.model import DISP_CONTROL, FORCE_CONTROL, RELEASED, FEModel

log = logging.getLogger(__name__)

CHATTER_WINDOW = 4  # [-] Newton iterations over which two state changes of a node are chattering
# [-] iterations before a flip counts as chattering: the states of a semi-smooth Newton iteration
# legitimately change back and forth while they settle (measured on a block sliding under a
# flat: corner and mid-side nodes alternate stick/slip over the first 5 iterations, and every
# increment converges unaided within 10); a cycle that lasts beyond this is held
CHATTER_START = 12
# [-] x the largest nodal normal force: how far a held (chattering) node may violate its own law at
# convergence. Measured on a slide over a grating (crest radius about one element): a node at the
# contact edge cycles open <-> closed with ~1e-4 N either way and its neighbour at the stick/slip
# boundary stick <-> slip with |lam_T| - mu lam_N = 2.5e-4 N, 4e-4 of the largest nodal force
# (0.66 N): no state satisfies the discrete law exactly there; the band is the hysteresis of the
# state switch
CHATTER_BAND = 1e-3


@dataclass
class SlideState(FEState):
    """The converged state against an indenter: :class:`FEState` (``d`` the indenter's U2,
    ``active`` the closed nodes) and the contact's own variables, per surface node (m,)."""

    U: np.ndarray = field(default_factory=lambda: np.zeros(2))  # (2,) [m] indenter U1, U2
    lam_N: np.ndarray = field(default_factory=lambda: np.zeros(0))  # (m,) [N]
    lam_T: np.ndarray = field(default_factory=lambda: np.zeros(0))  # (m,) [N] on the skin, along t
    status: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int8))  # (m,) CSTATUS
    gap: np.ndarray = field(default_factory=lambda: np.zeros(0))  # (m,) [m] weighted gap
    slip_increment: np.ndarray = field(default_factory=lambda: np.zeros(0))  # (m,) [m] over the increment
    slip: np.ndarray = field(default_factory=lambda: np.zeros(0))  # (m,) [m] accumulated |slip| (CSLIP)
    coords: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))  # (k, q) [m] surface coordinates
    RF: np.ndarray = field(default_factory=lambda: np.zeros(2))  # (2,) [N] force of the drive on the indenter
    friction_work: float = 0.0  # [J] dissipated by friction since t = 0
    modes: tuple[int, int] = (FORCE_CONTROL, DISP_CONTROL)  # (tangential, normal) control modes


@dataclass
class Trace:
    """What Newton did on an accepted increment: its residual norms [N] and frozen nodes."""

    norms: list[float] = field(default_factory=list)
    frozen: list[int] = field(default_factory=list)
    violation: float = 0.0  # [N] the held nodes' largest violation of their law


class FrictionalSolver:
    """Semi-smooth Newton for one increment against ``model.indenter`` (module docstring)."""

    def __init__(self, model: FEModel, procedure: Procedure, backend: str = "auto"):
        if model.indenter is None:
            raise ValueError("the model has no indenter")
        self.model = model
        self.procedure = procedure
        drive = model.indenter
        self.drive = drive
        mesh = model.mesh
        self.asm = CompositeAssembler(mesh, model.material_regions(), thickness=model.thickness,
                                      formulation=model.formulation,
                                      parallel=numba.get_num_threads() > 1 and mesh.n_elem >= 64)
        self.sys = FreeDofSystem(self.asm.pattern, model.fixed)
        self.free = self.sys.free
        self.nf = len(self.free)
        self.contact = SegmentContact(mesh, drive.shape)
        self.m = len(self.contact.nodes)
        self.area = self.contact.weight * model.thickness  # (m,) [m^2]
        self.friction = Friction(drive.mu0, drive.n, drive.p0)
        mu0 = min(float(np.sum(getattr(r.material, "instantaneous", r.material).mu)) for r in model.material_regions())
        # augmentation [N/m]: a node's own stiffness scale (modulus x slice thickness); the
        # solution does not depend on it, only the path of the states does
        self.c = mu0 * model.thickness
        n = mesh.n_dof
        self.E = np.concatenate([self.free, [n, n + 1]])  # extended DOFs in the solve's order
        self.visc_new = self.asm.new_state()
        forces = [abs(v) for a in (drive.normal, drive.tangential) if a.control == "force" for v in a.value]
        self.F_ref = max(max(forces, default=0.0), 1.0 if not forces else 1e-12)
        self.log = RunLog()
        self.trace = Trace()
        self._pattern()
        self.solver = linear_solver(backend, saddle_point=True)

    # ---- control -------------------------------------------------------------------------------
    @property
    def linear_backend(self) -> str:
        return self.solver.backend

    @property
    def n_factorizations(self) -> int:
        return int(self.solver.n_factorizations)

    def modes(self, t: float) -> tuple[int, int]:
        """(tangential, normal) control modes at ``t`` [s]: force, displacement or released
        (the normal force back to zero: both axes held, the indenter following the surface)."""
        nrm = self.drive.normal
        if nrm.control == "force":
            normal = FORCE_CONTROL if nrm.target(t) > 0.0 else RELEASED
        else:
            normal = DISP_CONTROL
        if normal == RELEASED:
            return RELEASED, RELEASED
        return (FORCE_CONTROL if self.drive.tangential.control == "force" else DISP_CONTROL), normal

    def applied(self, t: float) -> np.ndarray:
        """(2,) [N] the force of the drive on the indenter (RF1, RF2) its force tables ask for."""
        return np.array([self.drive.tangential.target(t), self.drive.pressing * self.drive.normal.target(t)])

    def prescribed(self, t: float, d_held: np.ndarray) -> np.ndarray:
        """(2,) [m] the displacement of the displacement-controlled (or held) axes at ``t``."""
        modes = self.modes(t)
        out = np.array(d_held, dtype=float)
        for a, ax in enumerate((self.drive.tangential, self.drive.normal)):
            if modes[a] == DISP_CONTROL:
                out[a] = ax.target(t)
        return out

    def new_state(self) -> SlideState:
        """t = 0: undeformed, the indenter at its place, nothing pressed."""
        m, mesh = self.m, self.model.mesh
        u = np.zeros(mesh.n_dof)
        kin = self.contact.evaluate(u, np.zeros(2), self.contact.coordinates(u, np.zeros(2)))
        return SlideState(0.0, u, 0.0, np.zeros(m, dtype=bool), self.asm.new_state(), U=np.zeros(2),
                          lam_N=np.zeros(m), lam_T=np.zeros(m), status=np.full(m, OPEN, dtype=np.int8),
                          gap=kin.g, slip_increment=np.zeros(m), slip=np.zeros(m), coords=kin.s,
                          RF=np.zeros(2), friction_work=0.0, modes=self.modes(0.0))

    # ---- the system ----------------------------------------------------------------------------
    def _assemble(self, u, dt, state: SlideState, tangent=True):
        t0 = _time.perf_counter()
        res = self.asm.assemble(u, dt=dt, state_old=state.visc if self.asm.viscous else None,
                                state_new=self.visc_new if self.asm.viscous else None, tangent=tangent)
        self.log.assembly_time += _time.perf_counter() - t0
        if not res.ok:
            raise NewtonFailure(f"{res.n_bad} element(s) inverted (J <= 0), worst element {res.worst_element}")
        return res

    def _laws(self, kin: Kinematics, lam_N, lam_T, state=None):
        return linearise(kin.g, kin.uT, lam_N, lam_T, self.friction, self.area, self.c, self.c, state=state)

    def _residual(self, f_int, kin, lam_N, lam_T, lin, t, modes, d, d_target) -> np.ndarray:
        """(nf + 2 + 2m,) the rows: skin, indenter axes, C_N, C_T (module docstring)."""
        n = self.model.mesh.n_dof
        fc = kin.BN.T @ lam_N + kin.BT.T @ lam_T  # (n + 2,) [N]
        r_u = f_int[self.free] - fc[self.free]
        r_d = -fc[n:n + 2] - self.applied(t)
        for a in range(2):
            if modes[a] != FORCE_CONTROL:
                r_d[a] = self.c * (d[a] - d_target[a])
        return np.concatenate([r_u, r_d, lin.C[:, 0], lin.C[:, 1]])

    def _pattern(self) -> None:
        """The system matrix's one CSR pattern for the run, and where each source's entries go.

        Rows and columns: the free DOFs (nf), the indenter's two, lam_N (m), lam_T (m). The
        sources: K_ff; the contact's face blocks of K_c; -B^T in the force rows; the
        complementarity rows (their B part and their diagonal 2 x 2 in the multipliers of each
        node), whatever the states (a state changes values, never the pattern, so the factors
        of one iteration precondition the next: :mod:`fingersim.engine.fe.krylov`)."""
        nf, m, c = self.nf, self.m, self.contact
        n_sys = nf + 2 + 2 * m
        ext = np.full(c.n_ext, -1, dtype=np.int64)
        ext[self.free] = np.arange(nf)
        ext[c.n_dof:] = (nf, nf + 1)
        indptr, indices = self.sys.ff_pattern
        rows_ff = np.repeat(np.arange(nf, dtype=np.int64), np.diff(indptr))
        cols_ff = indices.astype(np.int64)
        # K_c: the face blocks over the extended DOFs that are unknowns
        kr, kc = ext[c._krow], ext[c._kcol]  # (k, 64)
        self._kc_mask = ((kr >= 0) & (kc >= 0)).ravel()
        # B entries: (k, 3, 8) -> owner node j, unknown column
        owner = np.repeat(c.local[:, :, None], 8, axis=2).ravel()  # (k 24,)
        col = np.broadcast_to(ext[c.dofs][:, None, :], (len(c.faces), 3, 8)).ravel()
        self._b_mask = col >= 0
        owner, col = owner[self._b_mask], col[self._b_mask]
        self._b_owner = owner
        lamN, lamT = nf + 2 + owner, nf + 2 + m + owner
        j = np.arange(m, dtype=np.int64)
        diag_rows = np.concatenate([nf + 2 + j, nf + 2 + j, nf + 2 + m + j, nf + 2 + m + j])
        diag_cols = np.concatenate([nf + 2 + j, nf + 2 + m + j, nf + 2 + j, nf + 2 + m + j])
        sources = [(rows_ff, cols_ff), (kr.ravel()[self._kc_mask], kc.ravel()[self._kc_mask]),
                   (col, lamN), (col, lamT), (lamN, col), (lamT, col), (diag_rows, diag_cols),
                   (np.array([nf, nf + 1]), np.array([nf, nf + 1]))]
        R = np.concatenate([r for r, _ in sources])
        C = np.concatenate([q for _, q in sources])
        P = sp.csr_matrix((np.ones(len(R)), (R, C)), shape=(n_sys, n_sys))
        P.sum_duplicates()
        P.sort_indices()
        keys = np.repeat(np.arange(n_sys, dtype=np.int64), np.diff(P.indptr)) * n_sys + P.indices
        self._pos = np.searchsorted(keys, R * n_sys + C)
        self._sizes = [len(r) for r, _ in sources]
        self.A = sp.csr_matrix((np.zeros(P.nnz), P.indices.copy(), P.indptr.copy()), shape=(n_sys, n_sys))
        self._axis_rows = [np.arange(P.indptr[nf + a], P.indptr[nf + a + 1]) for a in range(2)]
        self._axis_diag = [int(np.searchsorted(keys, (nf + a) * n_sys + nf + a)) for a in range(2)]

    def _matrix(self, data, kin, lam_N, lam_T, lin, modes) -> sp.csr_matrix:
        """The system matrix (the shared ``self.A``, its data rewritten) at the current point,
        the complementarity rows linearised in the states of ``lin``."""
        m = self.m
        dC = lin.dC
        bn = kin.bn.ravel()[self._b_mask]
        bt = kin.bt.ravel()[self._b_mask]
        own = self._b_owner
        Ke = self.contact.stiffness_blocks(kin, lam_N, lam_T)
        kc = -Ke.ravel()[self._kc_mask] if Ke is not None else np.zeros(self._sizes[1])
        values = np.concatenate([
            data[self.sys.ff_gather], kc, -bn, -bt,
            dC[own, 0, 0] * bn + dC[own, 0, 1] * bt, dC[own, 1, 0] * bn + dC[own, 1, 1] * bt,
            dC[:, 0, 2], dC[:, 0, 3], dC[:, 1, 2], dC[:, 1, 3], np.zeros(2)])
        A = self.A
        A.data[:] = np.bincount(self._pos, weights=values, minlength=A.nnz)
        for a in range(2):
            if modes[a] != FORCE_CONTROL:  # a prescribed axis: its row is c (d_a - d_a(t))
                A.data[self._axis_rows[a]] = 0.0
                A.data[self._axis_diag[a]] = self.c
        return A

    # ---- one increment -------------------------------------------------------------------------
    def increment(self, state: SlideState, t: float, dt: float, guess=None) -> tuple[SlideState, np.ndarray, int]:
        """Converge the increment from ``state`` to ``t`` [s], from ``guess`` = (u, d, lam_N,
        lam_T) (default: the converged state); returns (new state, f_int (n_dof,) [N], Newton
        iterations). Raises :class:`~fingersim.engine.fe.newton.NewtonFailure`."""
        s = self.procedure
        modes = self.modes(t)
        released = modes[1] == RELEASED
        d_target = self.prescribed(t, state.U)
        held = np.array([mo != FORCE_CONTROL for mo in modes])
        if guess is not None and not released:
            u, d, lam_N, lam_T = (np.array(x, dtype=float) for x in guess)
        else:
            u, d = state.u.copy(), state.U.copy()
            lam_N, lam_T = state.lam_N.copy(), state.lam_T.copy()
        d = np.where(held, d_target, d)
        self.model.prescribe(u, t)  # the [[boundary]] displacement tables at t
        if released:
            lam_N[:] = 0.0
            lam_T[:] = 0.0
        tol = s.tolerance * self.F_ref
        history: list[np.ndarray] = []
        frozen = np.zeros(self.m, dtype=bool)
        held_state = np.zeros(self.m, dtype=np.int8)
        chattering = np.zeros(0, dtype=np.int64)
        trace = Trace()
        iterations = 0
        nf, m = self.nf, self.m

        def point(u, d, lam_N, lam_T):
            """(assembly, kinematics, natural linearisation, exit residual, its norm) at a point."""
            res = self._assemble(u, dt, state)
            kin = self.contact.evaluate(u, d, state.coords)
            natural = self._laws(kin, lam_N, lam_T)
            exit_lin = self._laws(kin, lam_N, lam_T, np.full(m, OPEN, dtype=np.int8)) if released else natural
            r = self._residual(res.f_int, kin, lam_N, lam_T, exit_lin, t, modes, d, d_target)
            return res, kin, natural, r, float(np.abs(r).max())

        def held_norm(res, kin, natural, lam_N, lam_T, d) -> float:
            """The residual's max-norm in the held states (the merit once they are held)."""
            st_h = natural.state.copy()
            st_h[frozen] = held_state[frozen]
            lin_h = self._laws(kin, lam_N, lam_T, st_h)
            return float(np.abs(self._residual(res.f_int, kin, lam_N, lam_T, lin_h, t, modes, d, d_target)).max())

        try:
            res, kin, natural, r, norm = point(u, d, lam_N, lam_T)
        except NewtonFailure:
            if guess is None:
                raise
            u, d = state.u.copy(), np.where(held, d_target, state.U)  # the guess inverted an element
            self.model.prescribe(u, t)
            lam_N, lam_T = state.lam_N.copy(), state.lam_T.copy()
            res, kin, natural, r, norm = point(u, d, lam_N, lam_T)
        while True:
            merit = held_norm(res, kin, natural, lam_N, lam_T, d) if frozen.any() else norm
            trace.norms.append(norm)
            log.debug("t = %.6g s: iteration %d, residual %.3e N, states %s", t, iterations, norm,
                      np.bincount(natural.state, minlength=3))
            if not math.isfinite(norm):
                raise NewtonFailure(f"non-finite residual at iteration {iterations}")
            if norm <= tol and iterations > 0:
                break
            if frozen.any() and iterations > 0:
                # held nodes: converged in their held states, and their own law violated by no
                # more than the band (a tension or a penetration force c g)
                held_states = natural.state.copy()
                held_states[frozen] = held_state[frozen]
                lin_h = self._laws(kin, lam_N, lam_T, held_states)
                r_h = self._residual(res.f_int, kin, lam_N, lam_T, lin_h, t, modes, d, d_target)
                rows = np.arange(nf + 2, nf + 2 + 2 * m)
                band = CHATTER_BAND * max(float(lam_N.max(initial=0.0)), 1e-6 * self.F_ref)
                log.debug("t = %.6g s: held states: residual %.3e N, the law met to %.3e N (band %.3e N)", t,
                          float(np.abs(r_h).max()), float(np.abs(r[rows]).max()), band)
                if float(np.abs(r_h).max()) <= tol and float(np.abs(r[rows]).max()) <= band:
                    trace.violation = float(np.abs(r[rows]).max())
                    bad = np.zeros(m, dtype=bool)
                    bad[chattering] = True
                    log.info("t = %.6g s: the contact states held against the chattering of surface node(s) %s; "
                             "the law met to %.3g N", t, self._names(bad), trace.violation)
                    natural = lin_h
                    break
            if iterations >= s.max_iterations:
                if frozen.any():
                    bad = np.zeros(m, dtype=bool)
                    bad[chattering] = True
                    raise NewtonFailure(f"chattering: surface node(s) {self._names(bad)} flip between states")
                worst = np.abs(r[nf + 2:]).reshape(2, m).max(axis=0)
                bad = np.zeros(m, dtype=bool)
                bad[np.argsort(worst)[-3:]] = True
                raise NewtonFailure(f"no convergence in {iterations} iterations (residual {norm:.3g} N; the contact's "
                                    f"worst nodes: {self._names(bad)})")
            steer = natural.state.copy()
            if released:
                steer[:] = OPEN
            else:
                if modes[1] == FORCE_CONTROL and not np.any(steer != OPEN):
                    steer[int(np.argmin(kin.g))] = STICK if self.friction.mu0 > 0 else SLIP
                history.append(natural.state.copy())
                new_chatter = np.setdiff1d(flips(history, CHATTER_WINDOW), np.flatnonzero(frozen)) \
                    if iterations >= CHATTER_START else np.zeros(0, dtype=np.int64)
                if new_chatter.size and not frozen.any():
                    # hold every node's state from here on (a smooth system: Newton converges
                    # quadratically), the chattering ones in the last closed state of their cycle
                    # (a small tension is a smaller error than a penetration)
                    frozen[:] = True
                    held_state[:] = natural.state
                    window = np.array(history[-(CHATTER_WINDOW + 1):])
                    for j in new_chatter:
                        closed = window[:, j][window[:, j] != OPEN]
                        held_state[j] = closed[-1] if closed.size else natural.state[j]
                    chattering = new_chatter
                steer[frozen] = held_state[frozen]
            lin = natural if np.array_equal(steer, natural.state) else self._laws(kin, lam_N, lam_T, steer)
            rhs = r if lin is natural else self._residual(res.f_int, kin, lam_N, lam_T, lin, t, modes, d, d_target)
            A = self._matrix(res.data, kin, lam_N, lam_T, lin, modes)
            t0 = _time.perf_counter()
            self.solver.set_accuracy(None, atol=max(0.01 * tol, 1e-6 * norm))
            try:
                self.solver.factor(A)
                dz = -self.solver.solve(rhs)
            except RuntimeError as err:
                raise NewtonFailure(f"singular tangent ({err})") from None
            self.log.factor_time += _time.perf_counter() - t0
            iterations += 1
            # backtracking on the residual's max-norm: full steps while they reduce it (the
            # quadratic phase), else the best of 1/2 and 1/4 (the states wander far off when an
            # increment starts with every node slipping); an element inverted: halve
            best = last = None
            alpha = 1.0
            while True:
                u_try = u.copy()
                u_try[self.free] += alpha * dz[:nf]
                trial = (u_try, d + alpha * dz[nf:nf + 2], lam_N + alpha * dz[nf + 2:nf + 2 + m],
                         lam_T + alpha * dz[nf + 2 + m:])
                try:
                    got = point(*trial)
                except NewtonFailure:
                    got = None
                    if not s.line_search:
                        raise
                if got is not None and frozen.any():  # held states: they are the merit's
                    got = (*got[:4], held_norm(got[0], got[1], got[2], trial[2], trial[3], trial[1]))
                last = trial if got is not None else last
                if got is not None and (best is None or got[4] < best[1][4]):
                    best = (trial, got)
                if not s.line_search or (got is not None and got[4] < merit) or alpha <= 0.25 and best is not None:
                    break
                alpha *= 0.5
                if alpha < 1e-3:
                    raise NewtonFailure("line search failed: every step inverted an element")
            if best[0] is not last:
                # the assembly's force, tangent and Prony history are buffers the later trials
                # overwrote: evaluate the chosen point again
                best = (best[0], point(*best[0]))
            (u, d, lam_N, lam_T), (res, kin, natural, r, norm) = best
            if frozen.any():
                norm = float(np.abs(r).max())  # the natural norm, for the trace and the exit test
        if frozen.any():
            trace.frozen = [int(x) for x in chattering]
        self.trace = trace
        f_int = res.f_int.copy()
        n = self.model.mesh.n_dof
        fc = kin.BN.T @ lam_N + kin.BT.T @ lam_T
        RF = -fc[n:n + 2]
        status = natural.state if not released else np.full(self.m, OPEN, dtype=np.int8)
        closed = status != OPEN
        visc = self.visc_new.copy() if self.asm.viscous else state.visc
        # friction work of the increment by the trapezoidal rule, as the drive's work: the two
        # agree exactly in steady sliding, and to second order in the increment otherwise
        lam_T_start = state.lam_T if len(state.lam_T) == m else np.zeros(m)
        work = state.friction_work - float(np.dot(0.5 * (lam_T + lam_T_start), kin.uT))
        slip = state.slip + np.where(closed, np.abs(kin.uT), 0.0)
        if released:
            d = d.copy()
            d[1] = self.resting(u, d)
            kin = self.contact.evaluate(u, d, state.coords)
            RF = np.zeros(2)
        new = SlideState(t, u, float(d[1]), closed, visc, U=d.copy(), lam_N=lam_N, lam_T=lam_T, status=status,
                         gap=kin.g, slip_increment=kin.uT, slip=slip, coords=kin.s, RF=RF, friction_work=work,
                         modes=modes)
        return new, f_int, iterations

    def hint(self, t: float) -> str:
        """Why an increment to ``t`` [s] may have no solution, when the case says so ('' if not)."""
        drive = self.drive
        if drive.tangential.control != "force" or self.modes(t)[1] != FORCE_CONTROL or drive.n != 1.0:
            return ""
        Q, N = abs(drive.tangential.target(t)), drive.normal.target(t)
        if Q > drive.mu0 * N:
            return (f"; the tangential force {Q:.4g} N exceeds mu x the normal force ({drive.mu0:g} x {N:.4g} N): under "
                    f"force control there is no equilibrium beyond gross slip (the object would accelerate): drive "
                    f"indenter.tangential by a displacement table to slide")
        return ""

    def resting(self, u: np.ndarray, d: np.ndarray) -> float:
        """The indenter's U2 [m] that puts it on the skin's surface at zero force (released)."""
        x = self.model.mesh.nodes[self.contact.nodes] + u.reshape(-1, 2)[self.contact.nodes]
        h = self.drive.shape.surface_height(x[:, 0], d)
        if self.drive.pressing > 0:
            gap = x[:, 1] - h
            return float(d[1] + np.min(gap[np.isfinite(gap)]))
        gap = h - x[:, 1]
        return float(d[1] - np.min(gap[np.isfinite(gap)]))

    def _names(self, mask: np.ndarray, k: int = 5) -> str:
        nodes = self.contact.nodes[np.flatnonzero(mask)]
        X = self.model.mesh.nodes[nodes]
        items = [f"{int(i)} at x = {x * 1e3:.3f} mm" for i, (x, _) in zip(nodes[:k], X[:k])]
        return ", ".join(items) + (f" and {len(nodes) - k} more" if len(nodes) > k else "")


def state_counts(status: np.ndarray) -> dict[str, int]:
    """How many nodes are open, stuck and slipping."""
    return {name: int(np.sum(status == code)) for code, name in zip((OPEN, STICK, SLIP), STATE_NAMES)}

r"""The quasi-static viscous step of the FE fingertip (the analogue of Abaqus' ``*VISCO``).

Unknowns: the free nodal displacements u_f [m] and the plate displacement d [m] (U2 of the
plate, negative = down); the plate is flat, rigid, frictionless, at height h0 + d. Every
increment t_n -> t_n+1 = t_n + dt solves the equilibrium of the internal force at t_n+1 (the
Prony history integrated over dt, :mod:`fingersim.materials.viscoelastic`) with the plate's
exact contact constraints (:mod:`fingersim.engine.fe.contact`) and its control: force, the
prescribed U2, or released at zero force once the force is back to zero
(:class:`~fingersim.model.fe.model.FEModel`). One increment is one Newton solve
(:mod:`fingersim.engine.fe.newton`) from a predicted start (:mod:`fingersim.engine.fe.predictor`).

Increments (this module): automatic, limited by CETOL on the viscous strain increment (see
:func:`viscous_error`, the worst over the viscoelastic materials of a layered model:
:func:`increment_error`): an increment whose error exceeds ``cetol`` is redone with
``dt * max(0.25, 0.8 sqrt(cetol / e))``, and the next one grows by that margin (at most x1.5)
within [``min_increment``, ``max_increment``]. A Newton failure cuts the increment back by 4,
down to ``min_increment``, below which the step stops. Increments land exactly on the
amplitude's breakpoints and the output frames.

What keeps the step cheap (none of it changes the exit test, so the answers stay those of
converging every active set fully; measured on the 13k-DOF fingertip: 383 -> ~145 Newton
iterations, 82 s -> ~13 s with SuperLU): the rate predictor and the predicted contact zone
(:mod:`~fingersim.engine.fe.predictor`), the active set changed between Newton iterations
(:mod:`~fingersim.engine.fe.newton`), and the linear solver with the ordering kept per pattern
and the factors recycled as a GMRES preconditioner (:mod:`~fingersim.engine.fe.linear`).
"""
from __future__ import annotations

import logging
import math
from typing import Callable

import numpy as np

from fingersim.engine.fe.newton import NewtonFailure, Solver
from fingersim.engine.fe.predictor import predict
from fingersim.engine.fe.state import FEState, Increment, IncrementRecord
from fingersim.errors import SimulationError

log = logging.getLogger(__name__)

ProgressFn = Callable[[float, float], None]


def viscous_error(material, visc_old: np.ndarray, visc_new: np.ndarray, dt: float, elements=None) -> float:
    r"""CETOL-like error of an increment: the change over the increment of the viscous strain
    rate, times dt, at the worst point and term of the Prony law ``material`` (on ``elements``
    (k,) int of the histories (ne, nq, rows, 4) [Pa]; default all)::

        e = max |dt (eps_v'(t_{n+1}) - eps_v'(t_n))|,   eps_v,i' = (g_i S0iso - Q_i) / (tau_i 2 mu0)

    the rate of the internal variable of term i (Q_i' = (g_i S0iso - Q_i)/tau_i) turned into a
    strain by the instantaneous shear modulus. For the linear-in-time stress update this is the
    size of the first neglected term, as Abaqus' CETOL bounds the creep strain increment error.
    """
    if visc_new.size == 0:
        return 0.0
    if elements is not None:
        visc_old, visc_new = visc_old[elements], visc_new[elements]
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


def increment_error(asm, visc_old: np.ndarray, visc_new: np.ndarray, dt: float) -> float:
    """The CETOL measure of an increment over every viscoelastic material of the assembler
    ``asm`` (:class:`~fingersim.engine.fe.assembly.CompositeAssembler`): the worst of their
    :func:`viscous_error` on their own elements (0 for an elastic model)."""
    if not asm.viscous:
        return 0.0
    if len(asm.parts) == 1:
        return viscous_error(asm.parts[0].material, visc_old, visc_new, dt)
    return max(viscous_error(p.material, visc_old, visc_new, dt, p.elements) for p in asm.parts if p.viscous)


def run_procedure(solver: Solver, frame_times, *, on_increment: Callable[[Increment], None] | None = None,
                  progress: ProgressFn | None = None) -> FEState:
    """Run the step of ``solver.model`` with the increments of ``solver.procedure``, landing on
    ``frame_times`` [s]; returns the final state. ``on_increment`` is called with every
    converged :class:`~fingersim.engine.fe.state.Increment` (t = 0 first), ``progress(t,
    duration)`` after each. Raises SimulationError (with the time of the failed increment) when
    Newton fails at the minimum increment."""
    model = solver.model
    state = solver.new_state()
    if on_increment is not None:
        on_increment(Increment(state, state.visc, np.zeros(model.mesh.n_dof), model.mode(0.0),
                               IncrementRecord(0.0, 0.0, 0, 0, 0, 0.0)))
    # contact reactions [N] of the state before the last increment and of the state
    lam = {"prev": None, "now": np.zeros(len(model.surface))}

    def attempt(state, prev, prev_dt, t_new, dt):
        u0, d0, active0 = predict(model, solver.contact.dist, state, prev, prev_dt, t_new, dt, lam["now"],
                                  lam["prev"])
        return solver.increment(state, t_new, dt, u0, d0, active0)

    def accepted(new, f):
        lam["prev"], lam["now"] = lam["now"], np.where(new.active, -f[2 * model.surface + 1], 0.0)

    times = np.concatenate([model.amp_time, model.prescribed_times(), np.asarray(frame_times, dtype=float)])
    return _march(solver, state, times, attempt, accepted=accepted, on_increment=on_increment, progress=progress)


def run_frictional_procedure(solver, frame_times, *, on_increment: Callable[[Increment], None] | None = None,
                             progress: ProgressFn | None = None):
    """The step of ``solver.model`` against its indenter
    (:class:`~fingersim.engine.fe.frictional.FrictionalSolver`): the increments of
    ``solver.procedure`` as in :func:`run_procedure`, landing on the tables' breakpoints and
    ``frame_times`` [s], each one semi-smooth Newton solve from the rate predictor (within a
    segment of the tables and a control mode; else from the converged state). Returns the final
    state; raises SimulationError (the time, the diagnosis, the last converged state kept) when
    Newton fails at the minimum increment."""
    model = solver.model
    state = solver.new_state()
    if on_increment is not None:
        on_increment(Increment(state, state.visc, np.zeros(model.mesh.n_dof), solver.modes(0.0)[1],
                               IncrementRecord(0.0, 0.0, 0, 0, 0, 0.0)))
    tables = np.union1d(solver.drive.breakpoints(), model.prescribed_times())

    def segment(t: float) -> int:
        return int(np.searchsorted(tables, t * (1 - 1e-12) - 1e-15, side="left"))

    def attempt(state, prev, prev_dt, t_new, dt):
        guess = None
        # the rate predictor, within one segment of the tables and one control mode: only where
        # Newton starts changes, not its exit test
        if prev is not None and segment(t_new) == segment(state.t) == segment(prev.t + 0.5 * prev_dt) \
                and solver.modes(t_new) == state.modes == prev.modes:
            rate = dt / prev_dt
            guess = tuple(a + rate * (a - b) for a, b in ((state.u, prev.u), (state.U, prev.U),
                                                           (state.lam_N, prev.lam_N), (state.lam_T, prev.lam_T)))
        new, f, its = solver.increment(state, t_new, dt, guess)
        return new, f, its, 1, new.modes[1]

    times = np.concatenate([tables, np.asarray(frame_times, dtype=float)])
    return _march(solver, state, times, attempt, hint=solver.hint, on_increment=on_increment, progress=progress)


def _march(solver, state, times, attempt, *, accepted=None, hint=None, on_increment=None, progress=None):
    """The increment loop of both procedures, from ``state`` to the end of the step.

    ``times`` [s]: the breakpoints the increments land on (with the step's end); ``attempt(state,
    prev, prev_dt, t_new, dt)`` converges one increment (new state, f_int, Newton iterations,
    contact passes, control mode) or raises NewtonFailure; ``accepted(new, f)`` sees every
    accepted one; ``hint(t)`` adds the case's reason to a failure's message. Increments: CETOL
    on the viscous strain (:func:`increment_error`: a refused increment is redone with
    ``dt * max(0.25, 0.8 sqrt(cetol / e))``, and the next grows by that margin, at most x1.5),
    a Newton failure cuts the increment back by 4 down to ``min_increment``, below which the step
    stops."""
    model = solver.model
    s = solver.procedure
    T = model.duration
    breaks = sorted({float(x) for x in times if 0 < x <= T} | {T})
    dt = s.initial_increment
    prev, prev_dt = None, 0.0  # the state before the last increment, and that increment
    while state.t < T * (1 - 1e-12):
        nxt = next(b for b in breaks if b > state.t * (1 + 1e-12) + 1e-15)
        cutbacks = 0
        while True:
            dt_try = min(dt, nxt - state.t)
            if nxt - state.t - dt_try < 1e-9 * dt_try or nxt - (state.t + dt_try) < 0.25 * s.min_increment:
                dt_try = nxt - state.t  # land on the breakpoint
            t_new = state.t + dt_try
            try:
                new, f, its, passes, mode = attempt(state, prev, prev_dt, t_new, dt_try)
                err = increment_error(solver.asm, state.visc, new.visc, dt_try)
                if err > s.cetol and dt_try > s.min_increment * 1.0001:
                    dt = max(s.min_increment, dt_try * max(0.25, 0.8 * math.sqrt(s.cetol / err)))
                    cutbacks += 1
                    continue
                break
            except NewtonFailure as why:
                cutbacks += 1
                if dt_try <= s.min_increment * 1.0001:
                    msg = (f"Newton failed at t = {t_new:.6g} s with the minimum increment "
                           f"{dt_try:.3g} s: {why}{hint(t_new) if hint is not None else ''}; the last converged "
                           f"state (t = {state.t:.6g} s) is kept")
                    log.info(msg)  # the SimulationError carries it: the caller reports it, once
                    raise SimulationError(msg, time=t_new) from None
                dt = max(s.min_increment, 0.25 * dt_try)
                log.info("cutback at t = %.6g s: %s; dt -> %.3g s", t_new, why, dt)
        rec = IncrementRecord(t_new, dt_try, its, cutbacks, passes, err)
        solver.log.increments.append(rec)
        prev, prev_dt = state, dt_try
        state = new
        if accepted is not None:
            accepted(new, f)
        if on_increment is not None:
            on_increment(Increment(state, prev.visc, f, mode, rec))
        if progress is not None:
            progress(state.t, T)
        # next increment: grow by the CETOL margin (at most x1.5), within the bounds
        grow = 1.5 if err <= 0 else min(1.5, 0.8 * math.sqrt(s.cetol / err))
        if cutbacks == 0:
            dt = dt_try * max(1.0, grow) if dt_try >= dt * 0.999 else dt
        dt = float(np.clip(dt, s.min_increment, s.max_increment))
    return state

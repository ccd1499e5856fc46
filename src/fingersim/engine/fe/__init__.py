"""The FE engine: quadratic plane-strain elements, sparse assembly, the plate contact and the
quasi-static viscous step.

* :mod:`fingersim.engine.fe.elements`: CPE8 / CPE6 shape functions, Abaqus integration rules,
  reference gradients, extrapolation of integration-point values to nodes.
* :mod:`fingersim.engine.fe.sparse`: the fixed CSR pattern of the tangent, the element scatter
  map, the reduced free-DOF system, factorisation backends.
* :mod:`fingersim.engine.fe.assembly`: total-Lagrangian internal force and consistent tangent
  (standard and F-bar), output of LE and Cauchy S at the integration points.
* :mod:`fingersim.engine.fe.linear`: the linear solver behind Newton (backend choice, factors
  recycled as a GMRES preconditioner: :mod:`~fingersim.engine.fe.krylov`,
  :mod:`~fingersim.engine.fe.reordered`).
* :mod:`fingersim.engine.fe.state`: the converged state of a run and the record of its increments.
* :mod:`fingersim.engine.fe.contact`: the plate's active set (constraint rows, reactions, the
  contact edge).
* :mod:`fingersim.engine.fe.newton`: one increment: Newton on the reduced system with the
  active set updated along the iterations.
* :mod:`fingersim.engine.fe.mortar`, :mod:`fingersim.engine.fe.friction`,
  :mod:`fingersim.engine.fe.frictional`: a shaped rigid indenter with Coulomb friction (the
  contact integrated over the surface faces, the local law, the semi-smooth Newton increment).
* :mod:`fingersim.engine.fe.predictor`: where an increment starts (rate predictor, predicted
  contact zone).
* :mod:`fingersim.engine.fe.procedure`: the increment loop (CETOL, cutbacks, breakpoints).
* :mod:`fingersim.engine.fe.record`: what a run records (histories, field frames);
  :mod:`fingersim.engine.fe.output`: what it hands over (:class:`~fingersim.engine.fe.output.FEOutput`).

The entry point is :func:`run`.
"""
from __future__ import annotations

import time as _time
from typing import Callable

import fingersim._jit  # noqa: F401  (numba cache keyed on the kernels' sources; before any @njit)
from fingersim.case.fe import Procedure
from fingersim.engine.fe.frictional import FrictionalSolver
from fingersim.engine.fe.newton import Solver
from fingersim.engine.fe.output import FEOutput
from fingersim.engine.fe.procedure import run_frictional_procedure, run_procedure
from fingersim.engine.fe.record import Recorder
from fingersim.errors import SimulationError
from fingersim.model.fe.model import FEModel


def run(model: FEModel, procedure: Procedure, frame_times, *, progress: Callable[[float, float], None] | None = None,
        backend: str = "auto") -> FEOutput:
    """Run the quasi-static viscous step of ``model`` with the case's ``procedure`` section;
    field frames at ``frame_times`` [s] (the step lands on them). ``progress(t, duration)``
    after every increment; ``backend``: the linear solver
    (:func:`fingersim.engine.fe.linear.linear_solver`).

    Raises :class:`~fingersim.errors.SimulationError` on a numerical failure, with ``time`` the
    time of the failed increment and ``partial`` the :class:`FEOutput` up to the last
    converged increment (``status = "failed"``; None if not even t = 0 was recorded).
    ``wall_time``: the solver's set-up, the procedure and its recording [s].
    """
    t0 = _time.perf_counter()
    if model.indenter is not None:
        solver = FrictionalSolver(model, procedure, backend)
        recorder = Recorder(model, frame_times, reference=solver.asm.reference, contact=solver.contact)
        step = run_frictional_procedure
    else:
        solver = Solver(model, procedure, backend)
        recorder = Recorder(model, frame_times, reference=solver.asm.reference)
        step = run_procedure

    def output(**status) -> FEOutput:
        return recorder.output(solver.log, linear_solver=solver.linear_backend,
                               factorizations=int(solver.n_factorizations),
                               wall_time=_time.perf_counter() - t0, **status)

    try:
        step(solver, frame_times, on_increment=recorder.record, progress=progress)
    except SimulationError as err:
        err.partial = output(status="failed", message=str(err)) if recorder.n_rows else None
        raise
    return output()

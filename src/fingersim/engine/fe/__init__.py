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
* :mod:`fingersim.engine.fe.predictor`: where an increment starts (rate predictor, predicted
  contact zone).
* :mod:`fingersim.engine.fe.procedure`: the increment loop (CETOL, cutbacks, breakpoints).
"""
import fingersim._jit  # noqa: F401  (numba cache keyed on the kernels' sources; before any @njit)

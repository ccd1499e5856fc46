"""The linear solver behind the FE Newton iterations: which backend, and factor recycling.

Each Newton correction solves ``A dz = -r`` with A the reduced tangent of
:mod:`fingersim.engine.fe.newton` (one CSR pattern for the whole run). The backends:

* ``"pardiso"``: MKL PARDISO (py-mkl-pardiso), the analysis kept per pattern
  (:class:`~fingersim.engine.fe.sparse.LinearSolver`);
* ``"splu"``: SuperLU with its fill-reducing ordering computed once for the pattern
  (:class:`~fingersim.engine.fe.reordered.ReorderedSplu`).

Recycling (:class:`~fingersim.engine.fe.krylov.RecycledLU`): the factors of an earlier tangent
precondition GMRES for the exact correction of the current one; the tangent is refactorised
only when they stop preconditioning well.
"""
from __future__ import annotations

from fingersim.engine.fe.krylov import RecycledLU
from fingersim.engine.fe.reordered import ReorderedSplu
from fingersim.engine.fe.sparse import PARDISO_IPARM_SADDLE, PERTURBED_OK, SPLU_OPTIONS, LinearSolver


def default_backend() -> str:
    """``"pardiso"`` where py-mkl-pardiso imports (Linux x86-64), else ``"splu"``."""
    try:
        # lazy: an optional dependency (absent off Linux x86-64), probed only when "auto" is
        # asked for; 3 ms
        import pymklpardiso  # noqa: F401, PLC0415
    except Exception:  # noqa: BLE001  (ImportError, a missing shared library)
        return "splu"
    return "pardiso"


def linear_solver(backend: str = "auto", saddle_point: bool = False) -> RecycledLU:
    """The linear solver behind Newton (``factor(A)``, ``solve(b)``, ``backend``,
    ``n_factorizations``): :class:`~fingersim.engine.fe.krylov.RecycledLU` around the backend
    ``"auto"`` (:func:`default_backend`), ``"splu"`` (SuperLU with the ordering kept per
    pattern), or another name of :class:`~fingersim.engine.fe.sparse.LinearSolver` (falling
    back to splu if absent). ``saddle_point``: for matrices with zero diagonals (the frictional
    contact's system): PARDISO with scaling and matching
    (:data:`~fingersim.engine.fe.sparse.PARDISO_IPARM_SADDLE`; perturbed pivots allowed, every
    correction then converged by GMRES on the factors, fresh ones too), SuperLU with partial
    pivoting."""
    if backend == "auto":
        backend = default_backend()
    if saddle_point:
        opts = {**SPLU_OPTIONS, "diag_pivot_thresh": 1.0, "SymmetricMode": False}
        inner = ReorderedSplu(opts) if backend == "splu" else \
            LinearSolver(backend, fallback=True, splu_options=opts,
                         pardiso_iparm={**PARDISO_IPARM_SADDLE, PERTURBED_OK: True})
        return RecycledLU(inner, verify=True)
    else:
        inner = ReorderedSplu() if backend == "splu" else LinearSolver(backend, fallback=True)
    return RecycledLU(inner)

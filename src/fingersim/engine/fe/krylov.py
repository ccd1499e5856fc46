r"""Exact Newton corrections without a factorisation per iteration: GMRES preconditioned by the
LU factors of an earlier tangent.

Newton needs ``dz = -A^-1 r`` with ``A`` the consistent tangent of the current iterate. Along a
quasi-static step the tangent changes little from one iteration (and one increment) to the
next, so the LU factors of an earlier tangent ``A0`` are an excellent preconditioner: GMRES
on the right-preconditioned system ``A M^-1 y = b``, ``x = M^-1 y``, ``M = A0``, converges in a
few iterations (each one product with ``A`` and one pair of triangular solves, a few ms at 13k
DOF, against ~80-150 ms for a SuperLU factorisation). The correction is solved to a relative
residual ``rtol`` (default 1e-12), i.e. it *is* the Newton correction of the current tangent up
to round-off: full Newton, not modified Newton (whose corrections use the old tangent itself
and converge linearly). A change of the contact active set replaces a few rows of ``A``: a
low-rank change GMRES absorbs in as many extra iterations.

The factors are refreshed (a new factorisation of the current ``A``) when GMRES does not reach
``rtol`` within ``max_krylov`` iterations, and before the next solve when the last one needed
more than ``refactor_after`` iterations, so the cost stays a few triangular solves per Newton
iteration. A singular ``A`` is caught by the factorisation (``RuntimeError``), as with the
direct solver.

Interface of :class:`fingersim.engine.fe.sparse.LinearSolver`: ``factor(A)`` (here: remember
``A``; factorise only if needed), ``solve(b)``, ``backend``, ``n_factorizations``.

Reference: Y. Saad, Iterative Methods for Sparse Linear Systems, 2nd ed., SIAM 2003, ch. 6.5
(GMRES) and 9.3 (right preconditioning); Knoll & Keyes (2004), J. Comput. Phys. 193, 357-397
(Jacobian-free Newton-Krylov, "lagged" preconditioners).
"""
from __future__ import annotations

import logging
import math

import numpy as np
from numba import njit

log = logging.getLogger(__name__)


@njit(cache=True)
def _orthogonalise(V, j, w, H):
    """Gram-Schmidt of w against V[0..j] (modified, twice), H[:j+1, j] += the coefficients.

    Serial loops: BLAS level-1 calls on ~1e4-long vectors go multi-threaded in OpenBLAS and
    cost milliseconds each on a loaded machine. Returns |w| after the orthogonalisation."""
    n = w.shape[0]
    for _ in range(2):
        for i in range(j + 1):
            h = 0.0
            for k in range(n):
                h += V[i, k] * w[k]
            H[i, j] += h
            for k in range(n):
                w[k] -= h * V[i, k]
    s = 0.0
    for k in range(n):
        s += w[k] * w[k]
    return math.sqrt(s)


@njit(cache=True)
def _norm(v):
    s = 0.0
    for k in range(v.shape[0]):
        s += v[k] * v[k]
    return math.sqrt(s)


@njit(cache=True)
def _combine(Z, y, k, out):
    """out = sum_i<k y_i Z[i]."""
    n = out.shape[0]
    for m in range(n):
        out[m] = 0.0
    for i in range(k):
        c = y[i]
        for m in range(n):
            out[m] += c * Z[i, m]


def gmres_right(matvec, psolve, b: np.ndarray, rtol: float, maxiter: int):
    """Right-preconditioned GMRES from x = 0 (no restart). Returns (x, iterations, converged).

    ``matvec(v)`` = A v, ``psolve(v)`` = M^-1 v; stops when the (Arnoldi) residual norm is
    below ``rtol |b|``.
    """
    n = b.shape[0]
    b = np.ascontiguousarray(b, dtype=float)
    beta = _norm(b)
    if beta == 0.0:
        return np.zeros(n), 0, True
    V = np.empty((maxiter + 1, n))
    Z = np.empty((maxiter, n))
    H = np.zeros((maxiter + 1, maxiter))
    cs = np.zeros(maxiter)
    sn = np.zeros(maxiter)
    g = np.zeros(maxiter + 1)
    g[0] = beta
    V[0] = b / beta
    target = rtol * beta
    k = 0
    converged = False
    for j in range(maxiter):
        Z[j] = psolve(V[j])
        w = np.ascontiguousarray(matvec(Z[j]), dtype=float)
        hn = _orthogonalise(V, j, w, H)
        H[j + 1, j] = hn
        for i in range(j):  # apply the earlier rotations
            a, c = H[i, j], H[i + 1, j]
            H[i, j] = cs[i] * a + sn[i] * c
            H[i + 1, j] = -sn[i] * a + cs[i] * c
        r = math.hypot(H[j, j], H[j + 1, j])
        if r == 0.0:
            k = j
            break
        cs[j], sn[j] = H[j, j] / r, H[j + 1, j] / r
        H[j, j] = r
        H[j + 1, j] = 0.0
        g[j + 1] = -sn[j] * g[j]
        g[j] = cs[j] * g[j]
        k = j + 1
        if abs(g[j + 1]) <= target or hn == 0.0:
            converged = True
            break
        V[j + 1] = w / hn
    if k == 0:
        return np.zeros(n), 0, False
    y = np.linalg.solve(np.triu(H[:k, :k]), g[:k])
    x = np.empty(n)
    _combine(Z, y, k, x)
    return x, k, converged


class RecycledLU:
    """A direct solver (``inner``: factor / solve) whose factors precondition GMRES on later
    matrices of the same pattern (see the module docstring)."""

    def __init__(self, inner, rtol: float = 1e-12, max_krylov: int = 30, refactor_after: int = 8,
                 verify: bool = False):
        self.inner = inner
        self.verify = bool(verify)  # fresh factors precondition GMRES too (they may be perturbed)
        self.backend = f"{inner.backend}+gmres"
        self.rtol = float(rtol)
        self.max_krylov = int(max_krylov)
        self.refactor_after = int(refactor_after)
        self._A = None
        self._have = False
        self._stale = True
        self.n_factorizations = 0
        self.n_solves = 0
        self.n_krylov = 0
        self._w = None
        self._atol = 0.0

    def set_accuracy(self, weights: np.ndarray | None, atol: float = 0.0) -> None:
        """For the next solves: row weights (n,) of the residual norm the caller converges in
        (e.g. N for force rows, a large factor on constraint rows in m), and an absolute
        tolerance on the weighted 2-norm of ``b - A x``: GMRES stops at the larger of ``atol``
        and ``rtol |b|``. ``atol`` well below the caller's own tolerance keeps the exit test of
        the nonlinear iteration the judge of the answer."""
        self._w = None if weights is None else np.asarray(weights, dtype=float)
        self._atol = float(atol)

    @property
    def reuses_analysis(self) -> bool:
        return True

    def factor(self, A) -> None:
        """Record ``A`` (CSR, its pattern fixed); factorise now if the factors are stale."""
        if self._A is not None and (A.shape != self._A.shape or A.nnz != self._A.nnz):
            self._stale = True
        self._A = A
        if self._stale or not self._have:
            self._refactor()

    def _refactor(self) -> None:
        self.inner.factor(self._A)
        self._have = True
        self._stale = False
        self.n_factorizations += 1

    def solve(self, b: np.ndarray) -> np.ndarray:
        """``x`` with ``A x = b`` for the last ``A`` given to :meth:`factor`, to ``rtol``."""
        b = np.asarray(b, dtype=float)
        A = self._A
        self.n_solves += 1
        w = self._w
        if w is None:
            mv, ps, bw = A.dot, self.inner.solve, b
        else:  # GMRES on W A x = W b, preconditioned by (W A0)^-1 = A0^-1 W^-1
            mv = lambda v: w * A.dot(v)  # noqa: E731
            ps = lambda v: self.inner.solve(v / w)  # noqa: E731
            bw = w * b
        nb = _norm(np.ascontiguousarray(bw))
        rtol = max(self.rtol, min(1.0, self._atol / nb)) if nb > 0 else self.rtol
        x, k, ok = gmres_right(mv, ps, bw, rtol, self.max_krylov)
        self.n_krylov += k
        if ok and np.all(np.isfinite(x)):
            if k > self.refactor_after:
                self._stale = True
            return x
        log.debug("GMRES did not converge in %d iterations: refactorising", k)
        self._refactor()
        if not self.verify:
            return self.inner.solve(b)
        # factors that may be perturbed (saddle-point systems): GMRES on the fresh ones too
        x, k, ok = gmres_right(mv, ps, bw, rtol, self.max_krylov)
        self.n_krylov += k
        if not (ok and np.all(np.isfinite(x))):
            raise RuntimeError(f"the correction did not converge in {k} GMRES iterations on fresh factors: "
                               f"the matrix is singular or too ill-conditioned")
        return x

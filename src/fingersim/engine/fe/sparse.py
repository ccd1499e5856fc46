r"""The sparse tangent: a fixed CSR pattern, the element scatter map, Dirichlet reduction, factorisation.

Pattern and scatter map
-----------------------
DOF ``2 i + c`` is component ``c`` (0 = x, 1 = y) of node ``i``. Two DOFs couple iff their
nodes share an element; each node row therefore holds ``2 x 2`` blocks for every neighbour node,
columns sorted. ``scatter[e, r, s]`` is the position in the CSR ``data`` of entry ``(r, s)`` of
element ``e``'s (2 nen, 2 nen) matrix (local DOF ``2 a + c``), so the assembly adds element
matrices straight into ``data``: no COO triplets, no sort, no duplicate summation per Newton
iteration, and a pattern that never changes (which lets a solver keep its symbolic analysis).

Dirichlet DOFs: the reduced free-DOF system (the choice made here)
------------------------------------------------------------------
Prescribed DOFs (``fixed``) are removed rather than replaced by unit rows and columns: the
Newton correction solves ``K_ff du_f = -(r_f + K_fc du_c)`` with ``du_c`` the increment of the
prescribed values (zero after the first iteration of a step). :class:`FreeDofSystem` precomputes
the CSR pattern of ``K_ff`` and the positions of its entries in the full ``data`` (``gather``),
so ``K_ff`` is one fancy index of ``data`` per iteration, on a pattern fixed for a given set of
fixed DOFs. Why not row/column elimination in place: the reduced matrix is smaller, it has no
artificial unit diagonal beside entries of order 1e5..1e7 N/m (which upsets the pivoting
threshold of LU and the scaling of an iterative solver), the reactions ``RF = f_int[fixed]``
come out of the full internal force directly, and ``K_fc du_c`` (the coupling a prescribed
step needs) is kept instead of being thrown away. A change of the fixed set (e.g. a plate
switching to displacement control) builds a new :class:`FreeDofSystem` (milliseconds).

Factorisation
-------------
:class:`LinearSolver` wraps a sparse direct solver behind ``factor(A)`` / ``solve(b)``, and
keeps the symbolic analysis (ordering, elimination tree) when the next matrix has the same
pattern, for the backends that allow it:

* ``"splu"`` (always available): SciPy's SuperLU. SuperLU gives no access to a stored
  analysis, so every ``factor`` redoes it. The CSR matrix is handed over as the CSC matrix of
  its transpose (no conversion) and solved with ``trans="T"``. Options: :data:`SPLU_OPTIONS`.
* ``"pardiso"`` (``py-mkl-pardiso``, a dependency on Linux x86-64; its wheel carries the MKL
  PARDISO it needs, ~70 MB): Intel MKL PARDISO, real non-symmetric (mtype 11). The symbolic
  analysis (phase 11: ordering, elimination tree, memory) runs once per pattern, and every later
  ``factor`` is the numerical factorisation alone (phase 22) on the stored analysis: the
  symbolic reuse the FE procedure relies on. Settings (:data:`PARDISO_IPARM`): minimum-degree
  ordering, no scaling or matching (the FE tangents are diagonally strong), pivot perturbation
  1e-13 with any perturbed pivot reported as a singular matrix, and no iterative refinement (the
  Newton residual test, and GMRES in :mod:`fingersim.engine.fe.krylov`, judge the solution).
  The wheel's MKL is sequential (one thread, whatever ``MKL_NUM_THREADS`` says): it does not
  compete with the numba threads of the assembly, nor oversubscribe a worker per core.

Measured on a 13k-DOF CPE8 F-bar tangent (12.8k unknowns, 388k non-zeros; 2 shared cores):
SuperLU with the ordering kept (:mod:`~fingersim.engine.fe.reordered`) 48-55 ms per
factorisation and 1.9-2.1 ms per solve (fill 1.58 M); PARDISO 14-29 ms per numerical factorisation
(by the machine's load), 50-60 ms for the analysis, 1.3-1.4 ms per solve, residual ~1e-10.
METIS ordering (iparm[1] = 2), scaling and matching were all slower here. ``pypardiso`` (the
other MKL binding) was tried before: it installs ~1 GB of MKL wheels and its solve always runs
two steps of iterative refinement (~5 ms). Looked at and not offered: ``scikit-umfpack`` (no wheel; its sdist builds against
Debian's SuiteSparse 5.12 only with a hand-made pkg-config file, then fails at run time),
``scikit-sparse`` (CHOLMOD: no wheel; 0.5 needs SuiteSparse 7, 0.4.16 builds and works, but
it is symmetric positive definite only: no F-bar, and Newton iterates away from equilibrium
are not always positive definite), ``python-mumps`` (the 0.0.2 wheel is built for NumPy 1;
0.0.4 builds against Debian's MPI MUMPS and aborts on the first factorisation, MPI not
initialised).

Heavy optional backends are imported only when selected.
"""
from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import splu

from fingersim.errors import CaseError

log = logging.getLogger(__name__)


# ----------------------------------------------------------------------------------------------
# Pattern
# ----------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class CSRPattern:
    """The fixed CSR structure of the global tangent (2 DOF per node)."""

    n_dof: int
    indptr: np.ndarray   # (n_dof + 1,) int64
    indices: np.ndarray  # (nnz,) int32, column indices, sorted within each row
    scatter: np.ndarray  # (ne, 2 nen, 2 nen) int64: element entry -> position in data
    diagonal: np.ndarray  # (n_dof,) int64: position of (i, i) in data

    @property
    def nnz(self) -> int:
        return len(self.indices)

    def new_data(self) -> np.ndarray:
        """A zeroed data array (nnz,) [N/m]."""
        return np.zeros(self.nnz)

    def matrix(self, data: np.ndarray) -> sp.csr_matrix:
        """The CSR matrix (n_dof, n_dof) on ``data`` (shared, not copied)."""
        m = sp.csr_matrix((data, self.indices, self.indptr), shape=(self.n_dof, self.n_dof), copy=False)
        m.has_sorted_indices = True
        return m


def csr_pattern(mesh) -> CSRPattern:
    """The CSR pattern of the tangent of ``mesh`` and the element scatter map (vectorised, once)."""
    conn = np.asarray(mesh.elements, dtype=np.int64)
    ne, nen = conn.shape
    n_node = int(mesh.n_node)
    a = np.repeat(conn, nen, axis=1).ravel()      # row node of each (e, a, b)
    b = np.tile(conn, (1, nen)).ravel()           # column node
    keys = a * n_node + b
    ukeys = np.unique(keys)
    rows = ukeys // n_node
    cols = ukeys - rows * n_node
    deg = np.bincount(rows, minlength=n_node)     # neighbour nodes per node (0 for unused nodes)
    node_ptr = np.zeros(n_node + 1, dtype=np.int64)
    np.cumsum(deg, out=node_ptr[1:])
    # DOF rows 2r and 2r+1 both hold 2 deg[r] entries: [2 c_k + j for k, j in (0, 1)]
    indptr = np.zeros(2 * n_node + 1, dtype=np.int64)
    row_len = np.repeat(2 * deg, 2)
    np.cumsum(row_len, out=indptr[1:])
    nnz = int(indptr[-1])
    indices = np.empty(nnz, dtype=np.int32)
    # entry k of node-row r (global index p = node_ptr[r] + k) goes to positions
    # indptr[2r + i] + 2k + j in DOF row 2r + i
    pos_in_row = np.arange(len(ukeys)) - node_ptr[rows]
    for i in (0, 1):
        start = indptr[2 * rows + i] + 2 * pos_in_row
        for j in (0, 1):
            indices[start + j] = 2 * cols + j
    # scatter map
    kglob = np.searchsorted(ukeys, keys).reshape(ne, nen, nen)
    k_in_row = kglob - node_ptr[conn][:, :, None]           # (ne, nen_a, nen_b)
    scatter = np.empty((ne, nen, 2, nen, 2), dtype=np.int64)
    for i in (0, 1):
        row_start = indptr[2 * conn + i]                     # (ne, nen)
        for j in (0, 1):
            scatter[:, :, i, :, j] = row_start[:, :, None] + 2 * k_in_row + j
    scatter = scatter.reshape(ne, 2 * nen, 2 * nen)
    diagonal = np.full(2 * n_node, -1, dtype=np.int64)
    for i in (0, 1):
        d = 2 * conn + i
        diagonal[d.ravel()] = scatter[:, np.arange(i, 2 * nen, 2), np.arange(i, 2 * nen, 2)].ravel()
    for x in (indptr, indices, scatter, diagonal):
        x.setflags(write=False)
    return CSRPattern(2 * n_node, indptr, indices, scatter, diagonal)


# ----------------------------------------------------------------------------------------------
# Dirichlet reduction
# ----------------------------------------------------------------------------------------------


class FreeDofSystem:
    """The free-DOF blocks ``K_ff`` and ``K_fc`` of a tangent on a fixed pattern.

    ``fixed``: (n_fixed,) DOF indices with prescribed values (duplicates allowed). Attributes
    ``free`` (n_free,), ``fixed`` (n_fixed,) sorted int64 arrays.
    """

    def __init__(self, pattern: CSRPattern, fixed):
        n = pattern.n_dof
        fixed = np.unique(np.asarray(fixed, dtype=np.int64))
        if fixed.size and (fixed[0] < 0 or fixed[-1] >= n):
            raise CaseError("fixed", int(fixed[0] if fixed[0] < 0 else fixed[-1]), f"DOF indices in [0, {n})")
        mask = np.ones(n, dtype=bool)
        mask[fixed] = False
        self.pattern = pattern
        self.fixed = fixed
        self.free = np.flatnonzero(mask)
        # positions of the K_ff / K_fc entries in the full data, through a matrix of positions + 1
        pos = sp.csr_matrix((np.arange(1, pattern.nnz + 1, dtype=np.int64), pattern.indices, pattern.indptr),
                            shape=(n, n))
        rows = pos[self.free]
        ff = rows[:, self.free].tocsr()
        ff.sort_indices()
        fc = rows[:, fixed].tocsr()
        fc.sort_indices()
        self._ff = (ff.indptr.astype(np.int64), ff.indices.astype(np.int32), ff.data - 1)
        self._fc = (fc.indptr.astype(np.int64), fc.indices.astype(np.int32), fc.data - 1)
        self.n_free = len(self.free)

    @property
    def ff_pattern(self) -> tuple[np.ndarray, np.ndarray]:
        """(indptr, indices) of ``K_ff``: fixed for the lifetime of this object."""
        return self._ff[0], self._ff[1]

    @property
    def ff_gather(self) -> np.ndarray:
        """(nnz(K_ff),) int: position in the full ``data`` of each ``K_ff`` entry (CSR order)."""
        return self._ff[2]

    def K_ff(self, data: np.ndarray) -> sp.csr_matrix:
        """``K_ff`` (n_free, n_free) [N/m] from the full ``data`` (a new data array, same pattern each call)."""
        indptr, indices, gather = self._ff
        m = sp.csr_matrix((data[gather], indices, indptr), shape=(self.n_free, self.n_free), copy=False)
        m.has_sorted_indices = True
        return m

    def K_fc_dot(self, data: np.ndarray, x_fixed: np.ndarray) -> np.ndarray:
        """``K_fc @ x_fixed`` (n_free,) [N] for an increment of the prescribed values (n_fixed,) [m]."""
        indptr, indices, gather = self._fc
        m = sp.csr_matrix((data[gather], indices, indptr), shape=(self.n_free, len(self.fixed)), copy=False)
        return m @ np.asarray(x_fixed, dtype=float)



# ----------------------------------------------------------------------------------------------
# Factorisation backends
# ----------------------------------------------------------------------------------------------

BACKENDS = ("splu", "pardiso")

# SuperLU options for FE tangents (structurally symmetric, diagonally strong): minimum degree on
# A^T + A and a small diagonal pivot threshold halve the fill and the time of the default
# COLAMD / threshold 1 (13k-DOF CPE8 tangent: ~80 ms instead of ~150-170 ms, same residual).
SPLU_OPTIONS = {"permc_spec": "MMD_AT_PLUS_A", "diag_pivot_thresh": 0.01, "SymmetricMode": True}


def _same_pattern(key, A) -> bool:
    """Whether A has the pattern recorded in key = (shape, indptr, indices)."""
    if key is None or key[0] != A.shape:
        return False
    return np.array_equal(key[1], A.indptr) and np.array_equal(key[2], A.indices)


class _Splu:
    reuses_analysis = False

    def __init__(self, options: dict | None = None):
        self._opts = dict(SPLU_OPTIONS if options is None else options)
        self._lu = None

    def factor(self, A: sp.csr_matrix, same_pattern: bool) -> None:
        # CSR of A == CSC of A^T: factor A^T without a format conversion, solve with trans="T"
        At = sp.csc_matrix((A.data, A.indices, A.indptr), shape=A.shape[::-1], copy=False)
        opts = dict(self._opts)
        self._lu = splu(At, permc_spec=opts.pop("permc_spec", "COLAMD"),
                        diag_pivot_thresh=opts.pop("diag_pivot_thresh", 1.0),
                        options=opts)

    def solve(self, b: np.ndarray) -> np.ndarray:
        return self._lu.solve(b, trans="T")


# PARDISO iparm (0-based) for the FE tangents: see the module docstring
PARDISO_IPARM = {1: 0, 7: 0, 9: 13, 10: 0, 12: 0}
# for saddle-point systems (the frictional contact's: zero diagonals in the rows of closed
# contact points): nonsymmetric scaling and weighted matching (iparm 11 and 13 in MKL's 1-based
# numbering), which MKL recommends for such matrices; the FE tangents' settings perturb their pivots
PARDISO_IPARM_SADDLE = {**PARDISO_IPARM, 10: 1, 12: 1}
PERTURBED_OK = "perturbed_ok"  # a key of the iparm dicts here, not PARDISO's: perturbed pivots are accepted


class _Pardiso:
    reuses_analysis = True

    def __init__(self, iparm: dict | None = None):
        import pymklpardiso  # noqa: PLC0415  # lazy: an optional backend (MKL, 70 MB): imported only when selected

        self._pm = pymklpardiso
        self._s = None
        self._iparm = dict(PARDISO_IPARM if iparm is None else iparm)
        self._perturbed_ok = bool(self._iparm.pop(PERTURBED_OK, False))

    def factor(self, A: sp.csr_matrix, same_pattern: bool) -> None:
        if self._s is None or not same_pattern:
            if self._s is not None:
                self._s.release()
            # analysis (phase 11) and the first numerical factorisation
            self._s = self._pm.PardisoSolver(A, self._pm.MTYPE_REAL_NONSYM, iparms=self._iparm)
        else:
            self._s.refactor(A.data)  # phase 22 only: the stored analysis is reused
        perturbed = int(self._s.get_iparm_value(13))
        if perturbed and not self._perturbed_ok:
            raise RuntimeError(f"pardiso: {perturbed} perturbed pivot(s): the matrix is singular to 1e-13")

    def solve(self, b: np.ndarray) -> np.ndarray:
        return self._s.solve(np.ascontiguousarray(b, dtype=float))

    def __del__(self):
        try:
            if self._s is not None:
                self._s.release()
        except Exception:  # noqa: BLE001  (interpreter shutdown)
            pass


_IMPL = {"splu": _Splu, "pardiso": _Pardiso}


def available_backends() -> list[str]:
    """The backends that import here (``"splu"`` always)."""
    out = []
    for name in BACKENDS:
        try:
            _IMPL[name]()
        except Exception:  # noqa: BLE001  (ImportError, missing shared library, ...)
            continue
        out.append(name)
    return out


class LinearSolver:
    """A sparse direct solver that keeps its symbolic analysis while the pattern stays the same.

    ``backend``: one of :data:`BACKENDS`. ``fallback=True`` falls back to ``"splu"`` (with a log
    warning) when the requested backend does not import; ``False`` raises. ``splu_options``: replaces :data:`SPLU_OPTIONS` (keys ``permc_spec``,
    ``diag_pivot_thresh`` and SuperLU options); ``pardiso_iparm``: replaces :data:`PARDISO_IPARM`.
    """

    def __init__(self, backend: str = "splu", *, fallback: bool = False, splu_options: dict | None = None,
                 pardiso_iparm: dict | None = None):
        if backend not in _IMPL:
            raise CaseError("linear_solver", backend, f"one of {', '.join(BACKENDS)}")
        try:
            self._impl = _Pardiso(pardiso_iparm) if backend == "pardiso" else _Splu(splu_options)
        except Exception as exc:  # noqa: BLE001
            if not fallback:
                raise CaseError("linear_solver", backend, f"a backend that imports here ({exc})") from exc
            log.warning("linear solver %r unavailable (%s); using splu", backend, exc)
            backend = "splu"
            self._impl = _Splu(splu_options)
        self.backend = backend
        self._key = None
        self.n_analyses = 0
        self.n_factorizations = 0

    @property
    def reuses_analysis(self) -> bool:
        return self._impl.reuses_analysis

    def factor(self, A) -> None:
        """Factorise ``A`` (n, n) (CSR; converted if not). Raises ``RuntimeError`` if singular."""
        A = A if (sp.issparse(A) and A.format == "csr") else sp.csr_matrix(A)
        if not A.has_sorted_indices:
            A.sort_indices()
        same = _same_pattern(self._key, A)
        try:
            self._impl.factor(A, same)
        except RuntimeError:
            raise
        except Exception as exc:  # noqa: BLE001  (backend-specific error types)
            raise RuntimeError(f"{self.backend}: factorisation failed: {exc}") from exc
        if not same:
            self.n_analyses += 1
            self._key = (A.shape, A.indptr.copy(), A.indices.copy())
        self.n_factorizations += 1

    def solve(self, b: np.ndarray) -> np.ndarray:
        """``x`` (n,) with ``A x = b`` for the last factorised ``A``."""
        x = self._impl.solve(np.asarray(b, dtype=float))
        return np.asarray(x).reshape(np.shape(b))

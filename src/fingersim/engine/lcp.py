r"""Contact solvers of the lumped engine: the 2D Coulomb friction-contact problem and its LCP.

One-step non-smooth problem
---------------------------
At each Moreau-Jean step a spring-mass finger touching a rigid plane at ``nc`` contact points
needs the contact impulses ``p = (p_N0, p_T0, p_N1, p_T1, ...)`` [N s] (normal then tangential,
per contact) of the 2D friction-contact problem (Siconos "FrictionContact", dimension 2;
Acary & Brogliato 2008, sec. 10.1 and 13.1)::

    u = W p + q                                          (local velocity [m/s])
    0 <= u_N  _|_  p_N >= 0                              (Signorini, velocity level)
    |p_T| <= mu p_N,   |p_T| < mu p_N  =>  u_T = 0,
                       u_T != 0        =>  p_T = -mu p_N sign(u_T)   (Coulomb)

``W = H M^-1 H^T`` [m/(N s^2)] is the Delassus operator (symmetric positive semi-definite,
rank-deficient when there are more contact directions than degrees of freedom), ``q``
[m/s] the free local velocity with the Newton restitution term folded into its normal rows,
``mu`` [-] the friction coefficients.

LCP reformulation (Glocker & Pfeiffer; Stewart & Trinkle 1996; Anitescu & Potra 1997;
Acary & Brogliato 2008, sec. 13.1.2)
-----------------------------------------------------------------------------------
Split ``p_T = p_T+ - p_T-`` and add one multiplier ``lambda`` [m/s] per contact (the sliding
speed). With, contact-major, ``z = [p_N0, p_T+0, p_T-0, lambda_0, p_N1, ...]`` (4 nc,)::

    w_N   = u_N                                   >= 0  _|_  p_N   >= 0
    w_T+  = lambda + u_T                          >= 0  _|_  p_T+  >= 0
    w_T-  = lambda - u_T                          >= 0  _|_  p_T-  >= 0
    w_lam = mu p_N - p_T+ - p_T-                  >= 0  _|_  lambda >= 0

i.e. ``w = M z + q_lcp, 0 <= z _|_ w >= 0``; every solution of this LCP gives a solution of the
2D Coulomb problem through ``p_T = p_T+ - p_T-``, and conversely (``p_T+- = max(+-p_T, 0)``,
``lambda = |u_T|``). The problem is highly degenerate: a closed contact with zero free
velocity gives zero rows of ``q_lcp``, and the ``lambda`` rows of ``q_lcp`` are always zero.

When does Lemke's method solve it?
----------------------------------
``M`` is not symmetric; ``z^T M z = p^T W p + sum_i mu_i p_Ni lambda_i >= 0`` on ``z >= 0``, so
``M`` is copositive, but not copositive-plus. The ray-termination argument for Lemke's method
(Cottle, Pang & Stone 1992, sec. 4.4) still shows that, for copositive ``M``, a secondary ray
can only occur if ``q . z_h < 0`` for some ``z_h`` in ``SOL(0, M) = {z >= 0: M z >= 0,
z^T M z = 0}``. For the FC2D matrix ``SOL(0, M)`` is made of the impulses ``p`` with
``W p = 0`` inside the friction cones (plus free ``lambda``), and ``q . z_h = q . p``. Hence:

* ``W`` positive definite (at least as many degrees of freedom as contact directions and
  ``H`` of full rank): ``SOL(0, M)`` has ``p = 0``, Lemke always ends with a solution (which
  therefore exists, for any ``mu``).
* ``W`` only semi-definite: if an impulse ``p`` in the cones changes no contact velocity
  (``W p = 0``) and does negative work on the free velocity (``q . p < 0``), Lemke may end
  on a ray (status 1). The problem may then really have no solution (an impulse-level
  Painleve jam: e.g. one degree of freedom moving the contact point along ``(1, -1)``,
  ``q = (-1, -2)`` m/s, ``mu > 1``), or have one that Lemke misses (e.g. all contacts
  separating, ``p = 0``). The engine must handle status 1.

Solvers
-------
* :func:`lemke`: Lemke's complementary pivoting method (Lemke 1965) with the covering vector
  ``d = 1`` and the lexicographic minimum-ratio test (Cottle, Pang & Stone 1992, "The Linear
  Complementarity Problem", sec. 4.4 and 4.9), so that degenerate problems never cycle. It is
  exact up to round-off and reports a ray termination instead of returning a wrong answer.
  Floating point: the problem is equilibrated (symmetric Ruiz scaling), ``B^-1`` is kept in
  revised form, and every computed quantity within its error bound (product round-off plus
  ``||B^-1_i||`` times the measured residual of the basis system) is an exact zero, so that
  the lexicographic rule sees the true degeneracy of closed contacts.
* :func:`basis_inverse`: for the warm-start fast path. The inverse of a complementary basis
  (the previous step's) gives the basic variables of a new LCP with the same matrix,
  ``x_B = B^-1 q``; if they are feasible, that basis solves the new LCP and no pivoting is
  needed (the lumped kernel's ``_cached_basis``).
* :func:`pgs_fc2d`: projected (block) Gauss-Seidel on the 2D Coulomb problem directly, one
  contact at a time, each local 2x2 problem solved exactly by enumerating its four cases
  (separation, stick, slide forward, slide backward) (Jean 1999; Acary & Brogliato 2008,
  sec. 13.3.4, "NSGS").

Residuals
---------
* :func:`fc2d_residual`: the solver-independent natural-map residual with De Saxce's modified
  velocity (De Saxce & Feng 1991; Acary & Brogliato 2008, sec. 13.2.3)::

      uhat_i = (u_Ni + mu_i |u_Ti|, u_Ti),   rho_i = 1 / W[2i, 2i]
      r_i    = p_i - Proj_{K_mu_i}(p_i - rho_i uhat_i),   K_mu = {(x_N, x_T): |x_T| <= mu x_N}
      res    = max_i ||r_i|| / (max_i ||p_i|| + max_i rho_i ||q_i|| + 1e-300)

  ``r = 0`` iff ``p`` solves the problem, since ``p in K, uhat in K*, p . uhat = 0`` is the
  De Saxce bipotential form of Signorini + Coulomb.

All functions are numba kernels over arrays. They take their work arrays as arguments and
do not allocate, except :func:`lemke_workspace` (the allocator) and :func:`basis_inverse`
(called only when the basis changes, O(n^3); one (n,) pivot record).

Accuracy: Lemke's answers satisfy the complementarity conditions to ~1e-12 relative to the
data (ties and zeros are decided within ~1e-14 relative error bounds).

References
----------
* C. E. Lemke (1965), Bimatrix equilibrium points and mathematical programming,
  Management Science 11(7), 681-689.
* R. W. Cottle, J.-S. Pang, R. E. Stone (1992), The Linear Complementarity Problem,
  Academic Press (SIAM Classics 2009), sec. 4.4 (Lemke's method), 4.9 (degeneracy resolution).
* V. Acary, B. Brogliato (2008), Numerical Methods for Nonsmooth Dynamical Systems,
  Springer LNACM 35, ch. 10 and 13 (FC2D and its LCP form, NSGS).
* F. Pfeiffer, C. Glocker (1996), Multibody Dynamics with Unilateral Contacts, Wiley.
* D. E. Stewart, J. C. Trinkle (1996), An implicit time-stepping scheme for rigid body
  dynamics with inelastic collisions and Coulomb friction, IJNME 39, 2673-2691.
* M. Anitescu, F. A. Potra (1997), Formulating dynamic multi-rigid-body contact problems with
  friction as solvable linear complementarity problems, Nonlinear Dynamics 14, 231-247.
* D. Ruiz (2001), A scaling algorithm to equilibrate both rows and columns norms in
  matrices, Rutherford Appleton Laboratory report RAL-TR-2001-034.
* G. De Saxce, Z.-Q. Feng (1991), New inequality and functional for contact with friction:
  the implicit standard material approach, Mech. Struct. Mach. 19(3), 301-325.
* M. Jean (1999), The non-smooth contact dynamics method, CMAME 177, 235-257.
"""

import numpy as np
from numba import njit

# Status codes of :func:`lemke`.
LEMKE_OK = 0
LEMKE_RAY = 1
LEMKE_MAX_PIVOTS = 2

# Error bounds of the pivoting rules (on the equilibrated problem). A computed entry
# x_i = (B^-1 y)_i of the entering column (y = A_j) or of the basic values (y = D q) is an
# exact zero when |x_i| <= _ZERO_RTOL sum_k |Binv_ik y_k| + _SAFETY ||Binv_i||_1 ||y - B x||_inf:
# the first term covers the round-off of the product, the second the error carried by
# B^-1, measured by the residual. Ratios that differ by less than their bounds are ties,
# resolved by the lexicographic rule.
_ZERO_RTOL = 1e-14
_SAFETY = 10.0
_TIE_RTOL = 1e-14
# Singularity threshold of the dense factorisations, relative to the largest entry.
_SING_RTOL = 1e-14

# numba compiles a function called from another jitted function with the caller's runtime flag
# unless the callee sets it: the lumped kernel's stages run without the NRT, and basis_inverse
# allocates, so these functions ask for it.
JIT = dict(cache=True, _nrt=True)


# --------------------------------------------------------------------------------------------
# FC2D <-> LCP
# --------------------------------------------------------------------------------------------
@njit(**JIT)
def fc2d_to_lcp(W, q, mu, M_out, q_out):
    """Build the LCP ``w = M z + q_lcp, 0 <= z _|_ w >= 0`` equivalent to the 2D Coulomb problem.

    Variables, contact-major: ``z = [p_N0, p_T+0, p_T-0, lambda_0, p_N1, ...]``.

    Parameters
    ----------
    W : (2nc, 2nc) float64 [m/(N s^2)]
        Delassus operator, rows/columns ordered (N0, T0, N1, T1, ...).
    q : (2nc,) float64 [m/s]
        Free local velocity (restitution folded into the normal rows).
    mu : (nc,) float64 [-]
        Friction coefficients, >= 0.
    M_out : (4nc, 4nc) float64, output
        LCP matrix; mixed units (W entries, and dimensionless 1, -1 and mu).
    q_out : (4nc,) float64, output
        LCP vector [m/s] in the p_N and p_T+- rows, 0 [N s] in the lambda rows.
    """
    nc = mu.shape[0]
    for i in range(nc):
        a = 4 * i
        for j in range(nc):
            b = 4 * j
            wnn = W[2 * i, 2 * j]
            wnt = W[2 * i, 2 * j + 1]
            wtn = W[2 * i + 1, 2 * j]
            wtt = W[2 * i + 1, 2 * j + 1]
            # row N: u_N
            M_out[a, b] = wnn
            M_out[a, b + 1] = wnt
            M_out[a, b + 2] = -wnt
            M_out[a, b + 3] = 0.0
            # row T+: lambda + u_T
            M_out[a + 1, b] = wtn
            M_out[a + 1, b + 1] = wtt
            M_out[a + 1, b + 2] = -wtt
            M_out[a + 1, b + 3] = 1.0 if i == j else 0.0
            # row T-: lambda - u_T
            M_out[a + 2, b] = -wtn
            M_out[a + 2, b + 1] = -wtt
            M_out[a + 2, b + 2] = wtt
            M_out[a + 2, b + 3] = 1.0 if i == j else 0.0
            # row lambda: mu p_N - p_T+ - p_T-
            if i == j:
                M_out[a + 3, b] = mu[i]
                M_out[a + 3, b + 1] = -1.0
                M_out[a + 3, b + 2] = -1.0
            else:
                M_out[a + 3, b] = 0.0
                M_out[a + 3, b + 1] = 0.0
                M_out[a + 3, b + 2] = 0.0
            M_out[a + 3, b + 3] = 0.0
        q_out[a] = q[2 * i]
        q_out[a + 1] = q[2 * i + 1]
        q_out[a + 2] = -q[2 * i + 1]
        q_out[a + 3] = 0.0


@njit(**JIT)
def lcp_to_fc2d(z, p_out):
    """Map an FC2D-LCP solution back to the contact impulses.

    Parameters
    ----------
    z : (4nc,) float64
        LCP solution ``[p_N0, p_T+0, p_T-0, lambda_0, ...]`` ([N s] x3, [m/s]).
    p_out : (2nc,) float64 [N s], output
        ``(p_N0, p_T0, ...)`` with ``p_T = p_T+ - p_T-``.
    """
    nc = z.shape[0] // 4
    for i in range(nc):
        p_out[2 * i] = z[4 * i]
        p_out[2 * i + 1] = z[4 * i + 1] - z[4 * i + 2]


# --------------------------------------------------------------------------------------------
# Lemke
# --------------------------------------------------------------------------------------------
@njit(**JIT)
def lemke_workspace(n):
    """Allocate the workspace of :func:`lemke` for an LCP of size ``n``.

    Returns
    -------
    tab : (n, n+9) float64
        Columns ``[0, n)``: inverse of the current basis matrix ``B`` of the scaled problem
        (revised form; its rows are also the lexicographic keys); ``n``: basic variable
        values ``b = B^-1 D q``; ``n+1``: entering column ``a = B^-1 A_j``; ``n+2``:
        scratch (products ``B x``, tie marks, refinement residual); ``n+3``: index of the
        basic variable of each row (``k``: ``w_k``, ``n+k``: ``z_k``, ``2n``: ``z0``; stored
        as float); ``n+4``,
        ``n+5``: error bounds of ``b`` and ``a``; ``n+6``: diagonal scaling ``D``;
        ``n+7``: scaled ``D q``; ``n+8``: row 1-norms of ``B^-1``.
    """
    return np.zeros((n, n + 9))


@njit(**JIT)
def _lemke_scaling(M, tab, n):
    # Symmetric Ruiz equilibration D of M (column n+6): the LCP (D M D, D q) has the
    # solution z' = z / D, w' = D w, and D M D has rows and columns of max-norm ~1. This
    # balances the Delassus entries [m/(N s^2)] against the unit and mu entries of the FC2D
    # matrix and keeps the basis matrices well conditioned.
    cs = n + 6
    for i in range(n):
        tab[i, cs] = 1.0
    for _ in range(6):
        for i in range(n):
            r = 0.0
            di = tab[i, cs]
            for j in range(n):
                dj = tab[j, cs]
                v = abs(M[i, j]) * di * dj
                if v > r:
                    r = v
                v = abs(M[j, i]) * di * dj
                if v > r:
                    r = v
            if r > 0.0:
                tab[i, cs] = di / np.sqrt(r)
    # Powers of two: the scaling itself is then exact.
    for i in range(n):
        tab[i, cs] = np.exp2(np.round(np.log2(tab[i, cs])))


@njit(**JIT)
def _lemke_pivot(tab, r, n):
    # Product-form update of B^-1 for the entering column in column n+1, blocking row r;
    # keeps the row 1-norms of B^-1 in column n+8.
    ca = n + 1
    cr = n + 8
    inv = 1.0 / tab[r, ca]
    nr = 0.0
    for k in range(n):
        tab[r, k] *= inv
        nr += abs(tab[r, k])
    tab[r, cr] = nr
    for i in range(n):
        if i == r:
            continue
        f = tab[i, ca]
        if f != 0.0:
            ni = 0.0
            for k in range(n):
                v = tab[i, k] - f * tab[r, k]
                tab[i, k] = v
                ni += abs(v)
            tab[i, cr] = ni


@njit(**JIT)
def _lemke_residual(tab, M, n, xcol, j):
    # ||y - B x||_inf for x in column xcol and y = A_j (j >= 0: the column of variable j)
    # or y = D q stored in column n+7 (j < 0), on the scaled problem. B x is accumulated in
    # column n+2 (scratch). This measures the error that B^-1 carries, whatever its history.
    cs = n + 2
    cd = n + 6
    for k in range(n):
        tab[k, cs] = 0.0
    for i in range(n):
        v = int(tab[i, n + 3])
        xi = tab[i, xcol]
        if xi == 0.0:
            continue
        if v < n:
            tab[v, cs] += xi
        elif v < 2 * n:
            kk = v - n
            f = xi * tab[kk, cd]
            for k in range(n):
                tab[k, cs] -= f * tab[k, cd] * M[k, kk]
        else:
            for k in range(n):
                tab[k, cs] -= xi
    rmax = 0.0
    for k in range(n):
        if j < 0:
            y = tab[k, n + 7]
        elif j < n:
            y = 1.0 if k == j else 0.0
        else:
            y = -tab[k, cd] * M[k, j - n] * tab[j - n, cd]
        r = abs(y - tab[k, cs])
        if r > rmax:
            rmax = r
    return rmax


@njit(**JIT)
def _lemke_rhs(tab, M, n):
    # b = B^-1 D q recomputed from B^-1 (not accumulated) into column n, and its error bound
    # into column n+4: product round-off plus ||B^-1_i||_1 times the measured residual.
    # Entries within their bound are snapped to exact zeros so that the lexicographic rule
    # sees the true degeneracy.
    for i in range(n):
        s = 0.0
        e = 0.0
        for k in range(n):
            t = tab[i, k] * tab[k, n + 7]
            s += t
            e += abs(t)
        tab[i, n] = s
        tab[i, n + 4] = e
    res = _SAFETY * _lemke_residual(tab, M, n, n, -1)
    for i in range(n):
        e = _ZERO_RTOL * tab[i, n + 4] + tab[i, n + 8] * res
        if abs(tab[i, n]) <= e:
            tab[i, n] = 0.0
        tab[i, n + 4] = e


@njit(**JIT)
def _lemke_column(tab, M, j, n):
    # Entering column a = B^-1 A_j of the scaled problem for variable j (w_k: A = e_k;
    # z_k: A = -D M[:, k] D_k) into column n+1 and its error bound into column n+5 (as in
    # _lemke_rhs). Entries within their bound are snapped to zero: they cannot block
    # (pivoting on them would make B numerically singular).
    cd = n + 6
    if j >= n:
        # The scaled column, once, into the scratch column n+2.
        jj = j - n
        dj = tab[jj, cd]
        for k in range(n):
            tab[k, n + 2] = tab[k, cd] * M[k, jj] * dj
    for i in range(n):
        if j < n:
            s = tab[i, j]
            e = abs(s)
        else:
            s = 0.0
            e = 0.0
            for k in range(n):
                t = tab[i, k] * tab[k, n + 2]
                s -= t
                e += abs(t)
        tab[i, n + 1] = s
        tab[i, n + 5] = e
    res = _SAFETY * _lemke_residual(tab, M, n, n + 1, j)
    for i in range(n):
        e = _ZERO_RTOL * tab[i, n + 5] + tab[i, n + 8] * res
        if abs(tab[i, n + 1]) <= e:
            tab[i, n + 1] = 0.0
        tab[i, n + 5] = e


@njit(**JIT)
def _lemke_select(tab, n, vz0):
    # Blocking row of the entering column by the lexicographic minimum-ratio test on the
    # rows of [b, B^-1] / a (a > 0), ties decided within the round-off bounds. Returns -1 if
    # no row blocks (ray). The artificial variable's row wins any tie. Basic values that
    # round-off made slightly negative count as zero (they block at once).
    cb = n
    ca = n + 1
    cs = n + 2
    cv = n + 3
    ceb = n + 4
    cea = n + 5
    theta = np.inf
    rmin = -1
    for i in range(n):
        a = tab[i, ca]
        if a > 0.0:
            ratio = max(tab[i, cb], 0.0) / a
            if ratio < theta:
                theta = ratio
                rmin = i
    if rmin < 0:
        return -1
    tmin = (tab[rmin, ceb] + theta * tab[rmin, cea]) / tab[rmin, ca]
    ncand = 0
    rsel = -1
    for i in range(n):
        a = tab[i, ca]
        mark = 0.0
        if a > 0.0:
            tol = tmin + (tab[i, ceb] + theta * tab[i, cea]) / a + _TIE_RTOL * theta
            if max(tab[i, cb], 0.0) / a <= theta + tol:
                mark = 1.0
                ncand += 1
                rsel = i
                if int(tab[i, cv]) == vz0:
                    return i
        tab[i, cs] = mark
    if ncand == 1:
        return rsel
    # Further components: columns of B^-1 scaled by 1/a, lexicographic minimum.
    for k in range(n):
        vmin = np.inf
        vabs = 0.0
        for i in range(n):
            if tab[i, cs] != 0.0:
                v = tab[i, k] / tab[i, ca]
                if v < vmin:
                    vmin = v
                if abs(v) > vabs:
                    vabs = abs(v)
        vtol = _TIE_RTOL * vabs
        ncand = 0
        for i in range(n):
            if tab[i, cs] != 0.0:
                if tab[i, k] / tab[i, ca] <= vmin + vtol:
                    ncand += 1
                    rsel = i
                else:
                    tab[i, cs] = 0.0
        if ncand == 1:
            return rsel
    # Only reachable through round-off (B^-1 has independent rows): the largest pivot.
    amax = 0.0
    for i in range(n):
        if tab[i, cs] != 0.0 and tab[i, ca] > amax:
            amax = tab[i, ca]
            rsel = i
    return rsel


@njit(**JIT)
def _lemke_extract(tab, n, z, w, zbasic):
    # Basic variable values (column n) into z, w of the scaled problem (z0 dropped), and
    # zbasic.
    for i in range(n):
        z[i] = 0.0
        w[i] = 0.0
        zbasic[i] = 0
    for i in range(n):
        v = int(tab[i, n + 3])
        x = tab[i, n]
        if v < n:
            w[v] = x
        elif v < 2 * n:
            z[v - n] = x
            zbasic[v - n] = 1


@njit(**JIT)
def lemke(M, q, z, w, zbasic, tab, max_pivots):
    """Solve ``w = M z + q, z >= 0, w >= 0, z . w = 0`` by Lemke's method, lexicographic rule.

    Complementary pivoting on ``I w - M z - d z0 = q`` with the covering vector
    ``d = (1, ..., 1)`` and the artificial variable ``z0`` (Lemke 1965), applied to the
    symmetrically equilibrated problem ``(D M D, D q)`` (Ruiz scaling; same solutions up to
    ``z = D z'``). Revised form: only ``B^-1`` is updated (product form); the entering
    column ``B^-1 A_j`` and the basic values ``B^-1 D q`` are recomputed from it at each
    pivot, with error bounds (product round-off plus ``||B^-1_i||_1`` times the measured
    residual of the basis system), and entries within their bound are exact zeros. The
    blocking row is chosen by the lexicographic minimum-ratio test on the rows of
    ``[b, B^-1] / a`` (Cottle, Pang & Stone 1992, sec. 4.9), ties decided within the
    error bounds; this keeps every basis lexico-feasible, so no basis repeats and the
    method terminates on degenerate problems (closed contacts with zero free velocity).
    The artificial variable leaves as soon as it ties in the ratio test; when its value is
    zero (within round-off) the current point is a solution and the method stops there. The
    final basic values get one step of iterative refinement; ``z`` is clipped at 0
    (round-off) and ``w = M z + q``.

    Parameters
    ----------
    M : (n, n) float64
        LCP matrix. Lemke's method finds a solution, or proves there is none, for
        copositive-plus ``M`` (e.g. positive semi-definite) and P-matrices; for a copositive
        ``M`` (the FC2D matrix of :func:`fc2d_to_lcp`) it finds one whenever
        ``q . z >= 0`` for all ``z >= 0`` with ``M z >= 0, z . M z = 0``; see the module
        docstring.
    q : (n,) float64
        LCP vector. If ``q >= 0`` the solution ``z = 0`` is returned without pivoting.
    z, w : (n,) float64, output
        Solution (on status 0). On status 1 or 2 they hold the last almost-complementary
        basic point (without ``z0``) and are not a solution.
    zbasic : (n,) uint8, output
        1 where ``z_i`` is basic in the final basis, 0 where ``w_i`` is. On success this is a
        complementary basis for :func:`basis_inverse` (except after
        a stop with ``z0`` at zero that no degenerate pivot could remove; that basis is
        singular and :func:`basis_inverse` says so).
    tab : (n, n+9) float64
        Workspace, see :func:`lemke_workspace`. Overwritten.
    max_pivots : int
        Pivot limit (the initial pivot counts). Lemke needs ~n pivots on contact problems;
        ``10 n`` is ample.

    Returns
    -------
    int
        0 on success, 1 on ray termination (no blocking row: no solution found; for a
        copositive-plus ``M`` the LCP then has none), 2 when the pivot limit is reached.
    """
    n = q.shape[0]
    cb = n
    ca = n + 1
    cs = n + 2
    cv = n + 3
    cd = n + 6
    vz0 = 2 * n

    qmin = np.inf
    for i in range(n):
        if q[i] < qmin:
            qmin = q[i]
    if n == 0 or qmin >= 0.0:
        for i in range(n):
            z[i] = 0.0
            w[i] = q[i]
            zbasic[i] = 0
        return LEMKE_OK

    _lemke_scaling(M, tab, n)
    # Initial pivot: z0 enters at -min D q; the lexicographic rule with d = 1 picks the
    # last index among the minimisers (every row of [b, B^-1] is then lexico-positive).
    qmin = np.inf
    r = -1
    for i in range(n):
        v = tab[i, cd] * q[i]
        tab[i, n + 7] = v
        if v <= qmin:
            qmin = v
            r = i
    for i in range(n):
        for k in range(n + 6):
            tab[i, k] = 0.0
        tab[i, i] = 1.0
        tab[i, ca] = -1.0
        tab[i, cv] = i
        tab[i, n + 8] = 1.0
    _lemke_pivot(tab, r, n)
    tab[r, cv] = vz0
    entering = n + r
    npiv = 1
    status = LEMKE_OK

    while True:
        if npiv >= max_pivots:
            status = LEMKE_MAX_PIVOTS
            break
        _lemke_rhs(tab, M, n)
        _lemke_column(tab, M, entering, n)
        r0 = -1
        for i in range(n):
            if int(tab[i, cv]) == vz0:
                r0 = i
        if tab[r0, cb] <= 0.0:
            # z0 is already zero (within round-off): the current point solves the LCP.
            # Make the basis complementary by a degenerate pivot (values unchanged) on z0's
            # row, with the entering variable or else its complement; if neither has a
            # nonzero entry there, the basis stays one short (zbasic then names a singular
            # basis, which basis_inverse reports).
            if tab[r0, ca] == 0.0:
                entering = entering + n if entering < n else entering - n
                _lemke_column(tab, M, entering, n)
            if tab[r0, ca] != 0.0:
                _lemke_pivot(tab, r0, n)
                tab[r0, cv] = entering
                npiv += 1
            break
        rsel = _lemke_select(tab, n, vz0)
        if rsel < 0:
            status = LEMKE_RAY
            break
        leaving = int(tab[rsel, cv])
        _lemke_pivot(tab, rsel, n)
        tab[rsel, cv] = entering
        npiv += 1
        if leaving == vz0:
            break
        entering = leaving + n if leaving < n else leaving - n

    _lemke_rhs(tab, M, n)
    _lemke_extract(tab, n, z, w, zbasic)
    if status == LEMKE_OK:
        # One step of iterative refinement of x_B on the scaled system w' - D M D z' = D q.
        for k in range(n):
            dk = tab[k, cd]
            s = dk * q[k] - w[k]
            for j in range(n):
                s += dk * M[k, j] * tab[j, cd] * z[j]
            tab[k, cs] = s
        for i in range(n):
            s = tab[i, cb]
            for k in range(n):
                s += tab[i, k] * tab[k, cs]
            tab[i, cb] = s
        _lemke_extract(tab, n, z, w, zbasic)
    # Back to the unscaled variables.
    for i in range(n):
        z[i] *= tab[i, cd]
        if status == LEMKE_OK and z[i] < 0.0:
            z[i] = 0.0
    for i in range(n):
        if status == LEMKE_OK:
            s = q[i]
            for j in range(n):
                s += M[i, j] * z[j]
            w[i] = s
        else:
            w[i] /= tab[i, cd]
    return status


# --------------------------------------------------------------------------------------------
# Warm start: complementary basis given
# --------------------------------------------------------------------------------------------
@njit(**JIT)
def basis_inverse(M, zbasic, Binv_out):
    """Inverse of the complementary basis matrix, for the cached warm-start path.

    The basis matrix ``B`` (n, n) of ``w - M z = q`` has column ``i`` equal to ``-M[:, i]``
    if ``zbasic[i]`` else ``e_i``, so that the basic variables are ``x_B = B^-1 q`` with
    ``x_B[i] = z_i`` if ``zbasic[i]`` else ``w_i``. Gauss-Jordan with partial pivoting.
    Called only when the basis changes (O(n^3)); allocates one (n,) int64 pivot record.

    Parameters
    ----------
    M : (n, n) float64
        LCP matrix.
    zbasic : (n,) uint8
        Complementary basis.
    Binv_out : (n, n) float64, output
        ``B^-1``.

    Returns
    -------
    bool
        False if ``B`` is singular (``Binv_out`` is then garbage).
    """
    n = zbasic.shape[0]
    A = Binv_out
    amax = 0.0
    for i in range(n):
        for j in range(n):
            if zbasic[j] != 0:
                v = -M[i, j]
            else:
                v = 1.0 if i == j else 0.0
            A[i, j] = v
            if abs(v) > amax:
                amax = abs(v)
    stol = _SING_RTOL * amax
    perm = np.empty(n, dtype=np.int64)
    for c in range(n):
        pr = c
        pv = abs(A[c, c])
        for a in range(c + 1, n):
            if abs(A[a, c]) > pv:
                pv = abs(A[a, c])
                pr = a
        perm[c] = pr
        if pv <= stol or pv == 0.0:
            return False
        if pr != c:
            for b in range(n):
                t = A[c, b]
                A[c, b] = A[pr, b]
                A[pr, b] = t
        inv = 1.0 / A[c, c]
        A[c, c] = 1.0
        for b in range(n):
            A[c, b] *= inv
        for a in range(n):
            if a == c:
                continue
            f = A[a, c]
            if f != 0.0:
                A[a, c] = 0.0
                for b in range(n):
                    A[a, b] -= f * A[c, b]
    # Undo the row interchanges as column interchanges, in reverse order.
    for c in range(n - 1, -1, -1):
        pr = perm[c]
        if pr != c:
            for a in range(n):
                t = A[a, c]
                A[a, c] = A[a, pr]
                A[a, pr] = t
    return True


# --------------------------------------------------------------------------------------------
# Projected Gauss-Seidel on FC2D
# --------------------------------------------------------------------------------------------
@njit(**JIT)
def _local_fc2d(a, b, c, d, rn, rt, mu):
    # Exact solution of the single-contact problem u = [[a, b], [c, d]] p + (rn, rt).
    # Cases in order: separation, stick, slide with u_T > 0, slide with u_T < 0.
    if rn >= 0.0:
        return 0.0, 0.0
    det = a * d - b * c
    scale = abs(a * d) + abs(b * c)
    if det > 1e-13 * scale:
        pn = (-d * rn + b * rt) / det
        pt = (c * rn - a * rt) / det
        if pn >= 0.0 and abs(pt) <= mu * pn * (1.0 + 1e-14):
            return pn, pt
    for k in range(2):
        s = 1.0 if k == 0 else -1.0
        den = a - s * mu * b
        if den > 0.0:
            pn = -rn / den
            ut = (c - s * mu * d) * pn + rt
            if s * ut >= -1e-14 * (abs(rt) + abs(c * pn) + mu * abs(d) * pn):
                return pn, -s * mu * pn
    # Round-off fallback: normal then tangential projection.
    pn = -rn / a if a > 0.0 else 0.0
    if d > 0.0:
        pt = -(rt + c * pn) / d
        if pt > mu * pn:
            pt = mu * pn
        elif pt < -mu * pn:
            pt = -mu * pn
    else:
        pt = 0.0
    return pn, pt


@njit(**JIT)
def pgs_fc2d(W, q, mu, p, max_iter, tol):
    """Projected (block) Gauss-Seidel on the 2D Coulomb problem (NSGS), warm-started.

    Sweeps the contacts in order; for contact ``i`` the local problem
    ``u_i = W_ii p_i + r_i`` with ``r_i = q_i + sum_{j != i} W_ij p_j`` is solved exactly by
    enumerating separation (``r_N >= 0``), stick (``p_i = -W_ii^-1 r_i`` inside the cone) and
    the two sliding cases (``u_N = 0``, ``p_T = -+mu p_N``, ``u_T`` of the matching sign).
    The first admissible case is taken. A contact with ``W[2i, 2i] <= 0`` (no normal
    mobility) gets a zero normal impulse. Converges for ``W`` positive definite and small
    ``mu``; for large ``mu`` it may stall (use :func:`lemke`).

    Parameters
    ----------
    W : (2nc, 2nc) float64 [m/(N s^2)]
        Delassus operator.
    q : (2nc,) float64 [m/s]
        Free local velocity.
    mu : (nc,) float64 [-]
        Friction coefficients.
    p : (2nc,) float64 [N s], in/out
        Initial guess (warm start), overwritten by the iterate.
    max_iter : int
        Maximum number of sweeps.
    tol : float
        Target of :func:`fc2d_residual` (dimensionless).

    Returns
    -------
    (int, float)
        Sweeps done and final :func:`fc2d_residual`.
    """
    nc = mu.shape[0]
    err = fc2d_residual(W, q, mu, p)
    it = 0
    while err >= tol and it < max_iter:
        for i in range(nc):
            iN = 2 * i
            iT = 2 * i + 1
            rn = q[iN]
            rt = q[iT]
            for j in range(2 * nc):
                rn += W[iN, j] * p[j]
                rt += W[iT, j] * p[j]
            a = W[iN, iN]
            b = W[iN, iT]
            c = W[iT, iN]
            d = W[iT, iT]
            rn -= a * p[iN] + b * p[iT]
            rt -= c * p[iN] + d * p[iT]
            if a > 0.0:
                pn, pt = _local_fc2d(a, b, c, d, rn, rt, mu[i])
            else:
                pn, pt = 0.0, 0.0
            p[iN] = pn
            p[iT] = pt
        it += 1
        err = fc2d_residual(W, q, mu, p)
    return it, err


# --------------------------------------------------------------------------------------------
# Residuals
# --------------------------------------------------------------------------------------------
@njit(**JIT)
def _proj_cone2d(xn, xt, mu):
    # Euclidean projection onto K_mu = {(x_N, x_T): |x_T| <= mu x_N}.
    axt = abs(xt)
    if xn >= 0.0 and axt <= mu * xn:
        return xn, xt
    if mu * axt <= -xn:  # polar cone
        return 0.0, 0.0
    t = (xn + mu * axt) / (1.0 + mu * mu)
    return t, (mu * t if xt >= 0.0 else -mu * t)


@njit(**JIT)
def fc2d_residual(W, q, mu, p):
    """Dimensionless natural-map residual of the 2D Coulomb problem (De Saxce form).

    For each contact ``i``: ``rho_i = 1 / W[2i, 2i]`` (1 if ``W[2i, 2i] <= 0``),
    ``uhat_i = (u_Ni + mu_i |u_Ti|, u_Ti)`` with ``u = W p + q``,
    ``r_i = p_i - Proj_{K_mu_i}(p_i - rho_i uhat_i)``. Returns
    ``max_i ||r_i|| / (max_i ||p_i|| + max_i rho_i ||q_i|| + 1e-300)`` with ``||.||`` the max-norm
    of the (normal, tangential) pair (no square roots: this runs at every time step, and it
    cannot underflow for tiny impulses): ~1e-15 for an exact solution, O(1) for a wrong one.
    Independent of the solver and of the unit of ``p``.

    Parameters
    ----------
    W : (2nc, 2nc) float64 [m/(N s^2)]
        Delassus operator.
    q : (2nc,) float64 [m/s]
        Free local velocity.
    mu : (nc,) float64 [-]
        Friction coefficients.
    p : (2nc,) float64 [N s]
        Candidate impulses.

    Returns
    -------
    float
        Residual [-].
    """
    nc = mu.shape[0]
    rmax = 0.0
    pmax = 0.0
    qmax = 0.0
    for i in range(nc):
        iN = 2 * i
        iT = 2 * i + 1
        un = q[iN]
        ut = q[iT]
        for j in range(2 * nc):
            un += W[iN, j] * p[j]
            ut += W[iT, j] * p[j]
        wii = W[iN, iN]
        rho = 1.0 / wii if wii > 0.0 else 1.0
        uhn = un + mu[i] * abs(ut)
        yn, yt = _proj_cone2d(p[iN] - rho * uhn, p[iT] - rho * ut, mu[i])
        r = max(abs(p[iN] - yn), abs(p[iT] - yt))
        if r > rmax:
            rmax = r
        pn = max(abs(p[iN]), abs(p[iT]))
        if pn > pmax:
            pmax = pn
        qn = rho * max(abs(q[iN]), abs(q[iT]))
        if qn > qmax:
            qmax = qn
    return rmax / (pmax + qmax + 1e-300)

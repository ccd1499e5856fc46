r"""Total-Lagrangian plane-strain internal force and consistent tangent: standard and F-bar.

Kinematics (plane strain, out-of-plane thickness ``t`` [m])
-----------------------------------------------------------
``F = I + Grad u`` (in-plane 2x2 block), ``F33 = 1``, ``J = det F``. The material kernels of
:mod:`fingersim.materials` return the 2nd Piola-Kirchhoff stress ``S`` and ``D = dS/dE`` in the
Voigt order (11, 22, 12) with engineering shear (``D[:3, :3]``).

``"standard"`` (full integration, CPE8 3x3, CPE6 3 points)::

    f_a = t sum_q w_q F S(F) G_a,                                  G_a = dN_a/dX   (2,)
    K_ab = t sum_q w_q [ (G_a . S G_b) I + B_a^T D B_b ],           B_b: dE = B_b du_b

``B_b`` (3, 2): column k = ``(F_k1 G_b1, F_k2 G_b2, F_k1 G_b2 + F_k2 G_b1)``. K is symmetric.

F-bar (de Souza Neto, Peric, Dutko & Owen 1996)
-----------------------------------------------
The material sees ``Fbar`` with ``det Fbar = J0``, a smoothed dilatation, and the virtual work
is theirs, ``int_phi(Omega) sigma(Fbar) : grad_x eta dv`` (current volume ``dv = J dV``).
With ``r = J0/J`` two plane-strain forms are offered:

``"fbar"`` (recommended): ``Fbar = r^(1/3) F`` on the full 3D ``F`` (``Fbar33 = r^(1/3)``).
  The isochoric part of ``Fbar`` is that of ``F`` (``Jbar^(-1/3) Fbar = J^(-1/3) F``), so the
  deviatoric response is the fully integrated one and only the volumetric part sees ``J0``
  (the mean-dilatation idea of Nagtegaal et al. 1974 and Simo, Taylor & Pister 1985). In the
  reference configuration ``sigma(Fbar) J F^-T = r^(-1/3) F Sbar``::

      f_a  = t sum_q w_q r^(-1/3) F Sbar G_a
      K_ab = t sum_q w_q r^(-1/3) [ (G_a . Sbar G_b) I + r^(2/3) B_a^T Dbar B_b
                                  + F ((2/3) r^(2/3) Dbar : c - (1/3) Sbar) G_a (x) ghat_b ]
      c = (C11/2, C22/2, C12, C33/2 = 1/2)  (Voigt, with the 33 row of Dbar)

``"fbar_inplane"``: ``Fbar = r^(1/2) F`` on the in-plane block, ``Fbar33 = 1`` (the 2D form
  of de Souza Neto et al., written for the bilinear quad). Here ``sigma(Fbar) J F^-T = F Sbar``::

      f_a  = t sum_q w_q F Sbar G_a
      K_ab = t sum_q w_q [ (G_a . Sbar G_b) I + r B_a^T Dbar B_b + r F (Dbar : c) G_a (x) ghat_b ]
      c = (C11/2, C22/2, C12)

  It replaces the whole in-plane dilatation, including its deviatoric (out-of-plane) share: a
  quadratic element can then bend at (almost) no cost through an in-plane dilatation that
  varies across it. Measured: a clamped CPE8 beam with one element through the thickness keeps
  0.2 % of its bending stiffness with the element-average J0. Kept for comparison with the
  literature form; do not use it with the element average.

In both, ``ghat_b = h_b / J0 - F^-T G_b`` and ``h_b = dJ0/du_b``; the ``ghat`` term makes K
non-symmetric. (``C`` and ``B`` are built with the compatible ``F``.)

Which J0 (``j0=``)
~~~~~~~~~~~~~~~~~~
* ``"average"``: ``J0 = (int J dV)/V0`` (current over reference area), ``h_b = (1/V0) sum_q
  w_q cof(F_q) G_qb``: one volumetric constraint per element (Q/P0, the mean dilatation).
  Independent of the element's parametrisation (distorted and curved-sided elements), and for
  CPE6 the centroid is not an integration point. Default for CPE6.
* ``"linear"`` (default for CPE8): ``J0_q = sum_p P_qp J_p``, the L2 projection (weights
  ``w det J``) of J onto the linear fields ``1, X, Y`` of the element: three volumetric
  constraints per element (Q8/P1, the constraint count of Abaqus' CPE8H with its linear
  pressure). With the element average a CPE8 layer one or two elements thick is too soft in
  bending (the volume may vary linearly across the element at deviatoric cost only: a clamped
  beam at nu = 0.499 with 2 elements through the thickness is 19 % too soft, 1 element 74 %);
  with the linear J0 it is 4 % too stiff, the standard element 11 %. In constrained
  compression (thick cylinder, nu = 0.499) both are within 0.05 % where the standard CPE8 is
  13 % too stiff. For CPE6 (3 points) the linear projection is the identity (= standard).
* ``"centroid"``: ``J0 = det F(centroid)``, ``h_b = cof(F0) G0_b`` (de Souza Neto et al.'s
  choice for the bilinear quad). Less accurate than the average on curved quadratic elements
  (thick cylinder: -0.7 % instead of +0.03 % on 2 x 4 CPE8); kept for comparison.

Stress and strain output (Abaqus names)
---------------------------------------
* ``LE = ln V`` with ``V^2 = B = F F^T`` (the compatible F, also with F-bar), Voigt
  (LE11, LE22, LE12, LE33), shear as engineering strain ``2 (ln V)_12`` (Abaqus' convention
  and the package's), LE33 = 0 (plane strain).
* ``S`` = Cauchy stress ``sigma = Fbar Sbar Fbar^T / det Fbar`` (``Fbar = F`` for
  ``"standard"``), (S11, S22, S12, S33) [Pa], ``S33 = Fbar33^2 Sbar33 / det Fbar``.

Status
------
Every kernel writes a per-point status (``(ne, nq)`` int8, 0 OK, 1 BAD_JACOBIAN: ``J <= 0``
or ``J0 <= 0`` at the point, or the material refused) and the smallest J per
element; an element with a bad point contributes nothing. The Python side reports the worst
element (smallest J) so the caller can cut the increment.

Parallelism
-----------
``parallel=True`` computes element vectors and matrices in parallel into (ne, 2 nen) and
(ne, 2 nen, 2 nen) buffers (``prange`` over chunks of elements, scratch allocated once per
chunk) and scatters them serially into ``f`` and the CSR ``data`` (race-free). The serial
kernel adds each element straight into ``f`` and ``data``. No allocation in either
per-element loop. On the project's 2-core machines (shared with other jobs) the parallel
kernel was not faster (13k-DOF CPE8, Prony 3 terms, F-bar: 20 ms serial, 20-24 ms parallel per
assembly), so it is off by default.

Viscoelasticity with F-bar: the Prony history at a point is that of ``Sbar`` (the material
sees ``Fbar``), carried in ``(ne, nq, 2n+2, 4)`` arrays, old -> new, by the caller.

References
----------
* E. A. de Souza Neto, D. Peric, M. Dutko, D. R. J. Owen (1996), Design of simple low order
  finite elements for large strain analysis of nearly incompressible solids, IJSS 33, 3277-3296.
* E. A. de Souza Neto, D. Peric, D. R. J. Owen (2008), Computational Methods for Plasticity,
  Wiley, ch. 15 (F-bar elements and their tangent).
* J. C. Nagtegaal, D. M. Parks, J. R. Rice (1974), On numerically accurate finite element
  solutions in the fully plastic range, CMAME 4, 153-177.
* J. C. Simo, R. L. Taylor, K. S. Pister (1985), Variational and projection methods for the
  volume constraint in finite deformation elasto-plasticity, CMAME 51, 177-208.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np
from numba import njit, prange

from fingersim.errors import CaseError
from fingersim.engine.fe.elements import (
    centroid_gradients,
    element_type,
    integration_point_coordinates,
    reference_gradients,
)
from fingersim.engine.fe.sparse import CSRPattern, csr_pattern
from fingersim.materials.hyperelastic import Ogden, ogden_energy, ogden_pk2_plane_weighted
from fingersim.materials.viscoelastic import Prony, prony_pk2_plane_w, prony_weight_table

FORMULATIONS = {"standard": 0, "fbar": 1, "fbar_inplane": 2}
J0_CHOICES = {"average": 0, "centroid": 1, "linear": 2}
DEFAULT_J0 = {"CPE8": "linear", "CPE6": "average"}  # see the module docstring

OK = 0
BAD_JACOBIAN = 1


# ----------------------------------------------------------------------------------------------
# Kernels
# ----------------------------------------------------------------------------------------------


@njit(cache=True)
def _kinematics(e, conn, dNdX, wdet, dNdX0, proj, u, form, j0mode, ue, Fq, Jq, J0q, h, status):
    """Gather u, F and J at every point of element e, and J0 and h = dJ0/du per point for F-bar.

    form: 0 standard (no J0), 1 fbar, 2 fbar_inplane; j0mode: 0 volume average, 1 centroid,
    2 linear (J0 = proj[e] @ J, the L2 projection of J on the linear fields).
    Writes ue (nen, 2) [m], Fq (nq, 2, 2), Jq (nq,), J0q (nq,), h (nq, nen, 2) [-] and
    status[e, :]. Returns (code, Jmin) (Jmin includes J0).
    """
    nen = conn.shape[1]
    nq = wdet.shape[1]
    for a in range(nen):
        n = conn[e, a]
        ue[a, 0] = u[2 * n]
        ue[a, 1] = u[2 * n + 1]
    jmin = math.inf
    code = OK
    for q in range(nq):
        f00 = 1.0
        f01 = 0.0
        f10 = 0.0
        f11 = 1.0
        for a in range(nen):
            g0 = dNdX[e, q, a, 0]
            g1 = dNdX[e, q, a, 1]
            f00 += ue[a, 0] * g0
            f01 += ue[a, 0] * g1
            f10 += ue[a, 1] * g0
            f11 += ue[a, 1] * g1
        Fq[q, 0, 0] = f00
        Fq[q, 0, 1] = f01
        Fq[q, 1, 0] = f10
        Fq[q, 1, 1] = f11
        jac = f00 * f11 - f01 * f10
        Jq[q] = jac
        J0q[q] = jac
        if jac < jmin:
            jmin = jac
        if jac > 0.0:
            status[e, q] = OK
        else:
            status[e, q] = BAD_JACOBIAN
            code = BAD_JACOBIAN
    if code != OK or form == 0:
        return code, jmin
    if j0mode == 0:
        # volume average: J0 = sum_p w_p J_p / V0, h = sum_p (w_p / V0) cof(F_p) G_p
        v0 = 0.0
        jv = 0.0
        for p in range(nq):
            v0 += wdet[e, p]
            jv += wdet[e, p] * Jq[p]
        for a in range(nen):
            h[0, a, 0] = 0.0
            h[0, a, 1] = 0.0
        for p in range(nq):
            w = wdet[e, p] / v0
            f00 = Fq[p, 0, 0]
            f01 = Fq[p, 0, 1]
            f10 = Fq[p, 1, 0]
            f11 = Fq[p, 1, 1]
            for a in range(nen):
                g0 = dNdX[e, p, a, 0]
                g1 = dNdX[e, p, a, 1]
                h[0, a, 0] += w * (f11 * g0 - f10 * g1)   # J F^-T G = cof(F) G
                h[0, a, 1] += w * (-f01 * g0 + f00 * g1)
        for q in range(nq):
            J0q[q] = jv / v0
            if q > 0:
                for a in range(nen):
                    h[q, a, 0] = h[0, a, 0]
                    h[q, a, 1] = h[0, a, 1]
    elif j0mode == 1:
        f00 = 1.0
        f01 = 0.0
        f10 = 0.0
        f11 = 1.0
        for a in range(nen):
            g0 = dNdX0[e, a, 0]
            g1 = dNdX0[e, a, 1]
            f00 += ue[a, 0] * g0
            f01 += ue[a, 0] * g1
            f10 += ue[a, 1] * g0
            f11 += ue[a, 1] * g1
        j0 = f00 * f11 - f01 * f10
        for q in range(nq):
            J0q[q] = j0
            for a in range(nen):
                g0 = dNdX0[e, a, 0]
                g1 = dNdX0[e, a, 1]
                h[q, a, 0] = f11 * g0 - f10 * g1
                h[q, a, 1] = -f01 * g0 + f00 * g1
    else:
        # linear projection: J0_q = sum_p P_qp J_p, h_q = sum_p P_qp cof(F_p) G_p
        for q in range(nq):
            j0 = 0.0
            for p in range(nq):
                j0 += proj[e, q, p] * Jq[p]
            J0q[q] = j0
            for a in range(nen):
                h[q, a, 0] = 0.0
                h[q, a, 1] = 0.0
        for p in range(nq):
            f00 = Fq[p, 0, 0]
            f01 = Fq[p, 0, 1]
            f10 = Fq[p, 1, 0]
            f11 = Fq[p, 1, 1]
            for a in range(nen):
                g0 = dNdX[e, p, a, 0]
                g1 = dNdX[e, p, a, 1]
                c0 = f11 * g0 - f10 * g1
                c1 = -f01 * g0 + f00 * g1
                for q in range(nq):
                    pq = proj[e, q, p]
                    h[q, a, 0] += pq * c0
                    h[q, a, 1] += pq * c1
    for q in range(nq):
        if not J0q[q] > 0.0:
            status[e, q] = BAD_JACOBIAN
            code = BAD_JACOBIAN
        if J0q[q] < jmin:
            jmin = J0q[q]
    return code, jmin


@njit(cache=True)
def _material(e, q, F3, visco, props, terms, pw, state_old, state_new, s_iso, s_vol, s, d):
    """S (4,) [Pa] and D (4, 4) [Pa] at F3 (3, 3): Ogden, or Prony with the point's history
    (``pw``: the step's Prony weights, :func:`~fingersim.materials.viscoelastic.prony_weight_table`)."""
    if visco:
        return prony_pk2_plane_w(F3, pw, props, terms, state_old[e, q], s, d, state_new[e, q])
    code = ogden_pk2_plane_weighted(F3, props, 1.0, 1.0, s_iso, s_vol, d)
    for j in range(4):
        s[j] = s_iso[j] + s_vol[j]
    return code


@njit(cache=True)
def _fbar_factors(form, r):
    """Scalings at one point, r = J0/J: (beta, beta33, pf, sc, mk, sk, c33).

    standard:      Fbar = F;                          f = F S G
    fbar:          Fbar = r^(1/3) F (3D, with F33):   f = r^(-1/3) F Sbar G
    fbar_inplane:  Fbar = r^(1/2) F (in-plane):       f = F Sbar G
    Tangent factors: dSbar = sc D B du + mk D : c (ghat . du), plus sk Sbar (ghat . du) from pf.
    """
    if form == 0:
        return 1.0, 1.0, 1.0, 1.0, 0.0, 0.0, 0.0
    if form == 1:
        be = r ** (1.0 / 3.0)
        b2 = be * be
        return be, be, 1.0 / be, b2, 2.0 / 3.0 * b2, -1.0 / 3.0, 0.5
    al = math.sqrt(r)
    return al, 1.0, 1.0, r, r, 0.0, 0.0


@njit(cache=True)
def _element(e, conn, dNdX, wdet, dNdX0, proj, u, thickness, form, j0mode, visco, props, terms, pw,
             state_old, state_new, want_k, ue, Fq, Jq, J0q, h, F3, s_iso, s_vol, s, d, B, DB,
             fe, ke, status):
    """Element internal force fe (2 nen,) [N] and tangent ke (2 nen, 2 nen) [N/m] of element e.

    Returns (code, Jmin); on code != OK fe and ke are not valid.
    """
    nen = conn.shape[1]
    nq = wdet.shape[1]
    nd = 2 * nen
    code, jmin = _kinematics(e, conn, dNdX, wdet, dNdX0, proj, u, form, j0mode, ue, Fq, Jq, J0q, h, status)
    if code != OK:
        return code, jmin
    for i in range(nd):
        fe[i] = 0.0
    if want_k:
        for i in range(nd):
            for j in range(nd):
                ke[i, j] = 0.0
    for i in range(3):
        F3[i, 2] = 0.0
        F3[2, i] = 0.0
    for q in range(nq):
        f00 = Fq[q, 0, 0]
        f01 = Fq[q, 0, 1]
        f10 = Fq[q, 1, 0]
        f11 = Fq[q, 1, 1]
        jac = Jq[q]
        # Fbar = beta F (in-plane), Fbar33 = beta33; f = pf F Sbar G; dEbar = sc sym(F^T dF) + ...
        j0 = J0q[q]
        beta, beta33, pf, sc, mk, sk, c33 = _fbar_factors(form, j0 / jac)
        F3[0, 0] = beta * f00
        F3[0, 1] = beta * f01
        F3[1, 0] = beta * f10
        F3[1, 1] = beta * f11
        F3[2, 2] = beta33
        mc = _material(e, q, F3, visco, props, terms, pw, state_old, state_new, s_iso, s_vol, s, d)
        if mc != OK:
            status[e, q] = BAD_JACOBIAN
            return BAD_JACOBIAN, jmin
        w = wdet[e, q] * thickness * pf
        s11 = s[0]
        s22 = s[1]
        s12 = s[2]
        p00 = f00 * s11 + f01 * s12
        p01 = f00 * s12 + f01 * s22
        p10 = f10 * s11 + f11 * s12
        p11 = f10 * s12 + f11 * s22
        for a in range(nen):
            g0 = dNdX[e, q, a, 0]
            g1 = dNdX[e, q, a, 1]
            fe[2 * a] += w * (p00 * g0 + p01 * g1)
            fe[2 * a + 1] += w * (p10 * g0 + p11 * g1)
        if not want_k:
            continue
        # B (3, 2 nen) and DB = sc D B
        for b in range(nen):
            g0 = dNdX[e, q, b, 0]
            g1 = dNdX[e, q, b, 1]
            B[0, 2 * b] = f00 * g0
            B[1, 2 * b] = f01 * g1
            B[2, 2 * b] = f00 * g1 + f01 * g0
            B[0, 2 * b + 1] = f10 * g0
            B[1, 2 * b + 1] = f11 * g1
            B[2, 2 * b + 1] = f10 * g1 + f11 * g0
        for c in range(nd):
            b0 = B[0, c]
            b1 = B[1, c]
            b2 = B[2, c]
            for i in range(3):
                DB[i, c] = sc * (d[i, 0] * b0 + d[i, 1] * b1 + d[i, 2] * b2)
        for c1 in range(nd):
            b0 = w * B[0, c1]
            b1 = w * B[1, c1]
            b2 = w * B[2, c1]
            for c2 in range(nd):
                ke[c1, c2] += b0 * DB[0, c2] + b1 * DB[1, c2] + b2 * DB[2, c2]
        # geometric stiffness
        for a in range(nen):
            ga0 = dNdX[e, q, a, 0]
            ga1 = dNdX[e, q, a, 1]
            t0 = w * (ga0 * s11 + ga1 * s12)
            t1 = w * (ga0 * s12 + ga1 * s22)
            for b in range(nen):
                gab = t0 * dNdX[e, q, b, 0] + t1 * dNdX[e, q, b, 1]
                ke[2 * a, 2 * b] += gab
                ke[2 * a + 1, 2 * b + 1] += gab
        if form == 0:
            continue
        # F-bar: (F T G_a) (x) ghat_b, T = mk D : c + sk Sbar, c = (C11/2, C22/2, C12, c33),
        # ghat_b = h_b/J0 - F^-T G_b  (module docstring)
        c11 = 0.5 * (f00 * f00 + f10 * f10)
        c22 = 0.5 * (f01 * f01 + f11 * f11)
        c12 = f00 * f01 + f10 * f11
        m0 = mk * (d[0, 0] * c11 + d[0, 1] * c22 + d[0, 2] * c12 + d[0, 3] * c33) + sk * s11
        m1 = mk * (d[1, 0] * c11 + d[1, 1] * c22 + d[1, 2] * c12 + d[1, 3] * c33) + sk * s22
        m2 = mk * (d[2, 0] * c11 + d[2, 1] * c22 + d[2, 2] * c12 + d[2, 3] * c33) + sk * s12
        t00 = w * (f00 * m0 + f01 * m2)
        t01 = w * (f00 * m2 + f01 * m1)
        t10 = w * (f10 * m0 + f11 * m2)
        t11 = w * (f10 * m2 + f11 * m1)
        for b in range(nen):
            g0 = dNdX[e, q, b, 0]
            g1 = dNdX[e, q, b, 1]
            # reuse B rows 0..1 of column 2b as ghat_b
            B[0, 2 * b] = h[q, b, 0] / j0 - (f11 * g0 - f10 * g1) / jac
            B[1, 2 * b] = h[q, b, 1] / j0 - (-f01 * g0 + f00 * g1) / jac
        for a in range(nen):
            g0 = dNdX[e, q, a, 0]
            g1 = dNdX[e, q, a, 1]
            v0 = t00 * g0 + t01 * g1
            v1 = t10 * g0 + t11 * g1
            for b in range(nen):
                gb0 = B[0, 2 * b]
                gb1 = B[1, 2 * b]
                ke[2 * a, 2 * b] += v0 * gb0
                ke[2 * a, 2 * b + 1] += v0 * gb1
                ke[2 * a + 1, 2 * b] += v1 * gb0
                ke[2 * a + 1, 2 * b + 1] += v1 * gb1
    return OK, jmin


@njit(cache=True)
def assemble_serial(elems, conn, dNdX, wdet, dNdX0, proj, u, thickness, form, j0mode, visco, props, terms, pw,
                    state_old, state_new, want_k, scatter, f, data, status, jmin):
    """Add the internal force into f (n_dof,) [N] and the tangent into data (nnz,) [N/m].

    elems (k,) element indices; status (ne, nq) int8 and jmin (ne,) written for them.
    Returns the number of elements with a bad point (they add nothing).
    """
    nen = conn.shape[1]
    nq = wdet.shape[1]
    nd = 2 * nen
    ue = np.empty((nen, 2))
    Fq = np.empty((nq, 2, 2))
    Jq = np.empty(nq)
    h = np.zeros((nq, nen, 2))
    J0q = np.empty(nq)
    F3 = np.zeros((3, 3))
    s_iso = np.empty(4)
    s_vol = np.empty(4)
    s = np.empty(4)
    d = np.empty((4, 4))
    B = np.empty((3, nd))
    DB = np.empty((3, nd))
    fe = np.empty(nd)
    ke = np.empty((nd, nd))
    n_bad = 0
    for idx in range(elems.shape[0]):
        e = elems[idx]
        code, jm = _element(e, conn, dNdX, wdet, dNdX0, proj, u, thickness, form, j0mode, visco, props, terms, pw,
                            state_old, state_new, want_k, ue, Fq, Jq, J0q, h, F3, s_iso, s_vol, s, d, B, DB,
                            fe, ke, status)
        jmin[e] = jm
        if code != OK:
            n_bad += 1
            continue
        for a in range(nen):
            n = conn[e, a]
            f[2 * n] += fe[2 * a]
            f[2 * n + 1] += fe[2 * a + 1]
        if want_k:
            for i in range(nd):
                for j in range(nd):
                    data[scatter[e, i, j]] += ke[i, j]
    return n_bad


@njit(cache=True, parallel=True)
def assemble_parallel(elems, conn, dNdX, wdet, dNdX0, proj, u, thickness, form, j0mode, visco, props, terms, pw,
                      state_old, state_new, want_k, scatter, f, data, status, jmin, fe_all, ke_all,
                      n_chunks):
    """As :func:`assemble_serial`; element work in parallel into fe_all (ne, 2 nen) and
    ke_all (ne, 2 nen, 2 nen) buffers, then a serial scatter."""
    nen = conn.shape[1]
    nq = wdet.shape[1]
    nd = 2 * nen
    k = elems.shape[0]
    codes = np.empty(k, dtype=np.int64)
    for c in prange(n_chunks):
        lo = (k * c) // n_chunks
        hi = (k * (c + 1)) // n_chunks
        ue = np.empty((nen, 2))
        Fq = np.empty((nq, 2, 2))
        Jq = np.empty(nq)
        h = np.zeros((nq, nen, 2))
        J0q = np.empty(nq)
        F3 = np.zeros((3, 3))
        s_iso = np.empty(4)
        s_vol = np.empty(4)
        s = np.empty(4)
        d = np.empty((4, 4))
        B = np.empty((3, nd))
        DB = np.empty((3, nd))
        for idx in range(lo, hi):
            e = elems[idx]
            code, jm = _element(e, conn, dNdX, wdet, dNdX0, proj, u, thickness, form, j0mode, visco, props, terms,
                                pw, state_old, state_new, want_k, ue, Fq, Jq, J0q, h, F3, s_iso, s_vol, s,
                                d, B, DB, fe_all[e], ke_all[e], status)
            jmin[e] = jm
            codes[idx] = code
    n_bad = 0
    for idx in range(k):
        e = elems[idx]
        if codes[idx] != OK:
            n_bad += 1
            continue
        for a in range(nen):
            n = conn[e, a]
            f[2 * n] += fe_all[e, 2 * a]
            f[2 * n + 1] += fe_all[e, 2 * a + 1]
        if want_k:
            for i in range(nd):
                for j in range(nd):
                    data[scatter[e, i, j]] += ke_all[e, i, j]
    return n_bad


@njit(cache=True)
def _log_strain(f00, f01, f10, f11, out):
    """LE = ln V (Voigt 11, 22, 12 engineering, 33) from the in-plane F, into out (4,)."""
    a11 = f00 * f00 + f01 * f01   # B = F F^T
    a22 = f10 * f10 + f11 * f11
    a12 = f00 * f10 + f01 * f11
    jac = f00 * f11 - f01 * f10
    half = 0.5 * (a11 - a22)
    rr = math.hypot(half, a12)
    b1 = 0.5 * (a11 + a22) + rr
    b2 = (jac * jac) / b1
    th = 0.5 * math.atan2(2.0 * a12, a11 - a22)
    co = math.cos(th)
    si = math.sin(th)
    l1 = 0.5 * math.log(b1)
    l2 = 0.5 * math.log(b2)
    out[0] = l1 * co * co + l2 * si * si
    out[1] = l1 * si * si + l2 * co * co
    out[2] = 2.0 * (l1 - l2) * co * si
    out[3] = 0.0


@njit(cache=True)
def output_points(elems, conn, dNdX, wdet, dNdX0, proj, u, form, j0mode, visco, props, terms, pw, state_old,
                  state_new, le, sig, status, jmin):
    """LE (ne, nq, 4) [-] and Cauchy S (ne, nq, 4) [Pa] at the points of elems; state_new is written
    (the history at t(n+1), as in the assembly). Returns the number of bad elements."""
    nen = conn.shape[1]
    nq = wdet.shape[1]
    ue = np.empty((nen, 2))
    Fq = np.empty((nq, 2, 2))
    Jq = np.empty(nq)
    h = np.zeros((nq, nen, 2))
    J0q = np.empty(nq)
    F3 = np.zeros((3, 3))
    F3[2, 2] = 1.0
    s_iso = np.empty(4)
    s_vol = np.empty(4)
    s = np.empty(4)
    d = np.empty((4, 4))
    n_bad = 0
    for idx in range(elems.shape[0]):
        e = elems[idx]
        code, jm = _kinematics(e, conn, dNdX, wdet, dNdX0, proj, u, form, j0mode, ue, Fq, Jq, J0q, h, status)
        jmin[e] = jm
        if code != OK:
            n_bad += 1
            for q in range(nq):
                for j in range(4):
                    le[e, q, j] = math.nan
                    sig[e, q, j] = math.nan
            continue
        for q in range(nq):
            f00 = Fq[q, 0, 0]
            f01 = Fq[q, 0, 1]
            f10 = Fq[q, 1, 0]
            f11 = Fq[q, 1, 1]
            _log_strain(f00, f01, f10, f11, le[e, q])
            j0 = J0q[q]
            beta, beta33, pf, sc, mk, sk, c33 = _fbar_factors(form, j0 / Jq[q])
            jb = Jq[q] if form == 0 else j0
            F3[0, 0] = beta * f00
            F3[0, 1] = beta * f01
            F3[1, 0] = beta * f10
            F3[1, 1] = beta * f11
            F3[2, 2] = beta33
            _material(e, q, F3, visco, props, terms, pw, state_old, state_new, s_iso, s_vol, s, d)
            a00 = F3[0, 0]
            a01 = F3[0, 1]
            a10 = F3[1, 0]
            a11 = F3[1, 1]
            # sigma = Fb S Fb^T / Jb
            t00 = a00 * s[0] + a01 * s[2]
            t01 = a00 * s[2] + a01 * s[1]
            t10 = a10 * s[0] + a11 * s[2]
            t11 = a10 * s[2] + a11 * s[1]
            sig[e, q, 0] = (t00 * a00 + t01 * a01) / jb
            sig[e, q, 1] = (t10 * a10 + t11 * a11) / jb
            sig[e, q, 2] = (t00 * a10 + t01 * a11) / jb
            sig[e, q, 3] = beta33 * beta33 * s[3] / jb
    return n_bad


@njit(cache=True)
def energy_density_kernel(elems, conn, dNdX, wdet, dNdX0, proj, u, form, j0mode, props, status, jmin, out):
    """Writes the Ogden energy density U(Fbar_q) [J/m^3 of reference volume] into ``out[e, q]``
    for every element of ``elems``; returns the number of elements with a bad point (left as they are)."""
    nen = conn.shape[1]
    nq = wdet.shape[1]
    ue = np.empty((nen, 2))
    Fq = np.empty((nq, 2, 2))
    Jq = np.empty(nq)
    h = np.zeros((nq, nen, 2))
    J0q = np.empty(nq)
    F3 = np.zeros((3, 3))
    F3[2, 2] = 1.0
    n_bad = 0
    for idx in range(elems.shape[0]):
        e = elems[idx]
        code, jm = _kinematics(e, conn, dNdX, wdet, dNdX0, proj, u, form, j0mode, ue, Fq, Jq, J0q, h, status)
        jmin[e] = jm
        if code != OK:
            n_bad += 1
            continue
        for q in range(nq):
            beta, beta33, pf, sc, mk, sk, c33 = _fbar_factors(form, J0q[q] / Jq[q])
            F3[0, 0] = beta * Fq[q, 0, 0]
            F3[0, 1] = beta * Fq[q, 0, 1]
            F3[1, 0] = beta * Fq[q, 1, 0]
            F3[1, 1] = beta * Fq[q, 1, 1]
            F3[2, 2] = beta33
            ui, uv = ogden_energy(F3, props)
            out[e, q] = ui + uv
    return n_bad


# ----------------------------------------------------------------------------------------------
# Python side
# ----------------------------------------------------------------------------------------------


@dataclass
class Assembled:
    """What one assembly returns (arrays are the assembler's buffers unless passed in)."""

    f_int: np.ndarray    # (n_dof,) [N] internal force
    data: np.ndarray | None  # (nnz,) [N/m] tangent on the pattern (None if not requested)
    status: np.ndarray   # (ne, nq) int8: 0 OK, 1 BAD_JACOBIAN
    jmin: np.ndarray     # (ne,) smallest J (or J0) per element [-]
    n_bad: int           # elements with a bad point (they contributed nothing)
    worst_element: int   # element with the smallest J among the assembled ones (-1 if none)

    @property
    def ok(self) -> bool:
        return self.n_bad == 0


def linear_projection(mesh, wdet: np.ndarray) -> np.ndarray:
    """(ne, nq, nq): P with (P J)_q the L2 projection (weights wdet) of point values J on the
    linear fields 1, X, Y of each element, evaluated at the points. Identity for 3 points."""
    xq = integration_point_coordinates(mesh)                       # (ne, nq, 2) [m]
    xc = np.einsum("eq,eqi->ei", wdet, xq) / wdet.sum(axis=1)[:, None]
    size = np.sqrt(wdet.sum(axis=1))[:, None, None]
    phi = np.concatenate([np.ones(xq.shape[:2] + (1,)), (xq - xc[:, None]) / size], axis=2)  # (ne, nq, 3)
    wphi = phi * wdet[..., None]
    M = np.einsum("eqi,eqj->eij", phi, wphi)                       # (ne, 3, 3)
    return np.ascontiguousarray(np.einsum("eqi,eij,epj->eqp", phi, np.linalg.inv(M), wphi))


@dataclass(frozen=True)
class Reference:
    """What an assembler computes once from the reference mesh, read-only: shareable by the
    assemblers of one mesh with the same formulation and J0 choice (:attr:`Assembler.reference`)."""

    mesh: object  # the Mesh it was computed on
    form: int  # FORMULATIONS value
    j0mode: int  # J0_CHOICES value
    dNdX: np.ndarray  # (ne, nq, nen, 2) [1/m] reference shape gradients at the points
    wdet: np.ndarray  # (ne, nq) [m^2] quadrature weight x det J
    dNdX0: np.ndarray  # (ne, nen, 2) [1/m] centroid gradients (F-bar "centroid"), else (1, 1, 2) unused
    proj: np.ndarray  # (ne, nq, nq) linear J0 projection (F-bar "linear"), else (1, 1, 1) unused
    pattern: CSRPattern  # the tangent's CSR pattern of the mesh


class Assembler:
    """Internal force, tangent and point output of one material on (a subset of) a mesh.

    ``material``: :class:`Ogden` (elastic) or :class:`Prony` (viscoelastic). ``thickness`` [m]:
    out-of-plane thickness (> 0). ``formulation``: one of :data:`FORMULATIONS`; ``j0``: the
    F-bar dilatation, one of :data:`J0_CHOICES` (default :data:`DEFAULT_J0` by element kind;
    ignored by ``"standard"``). ``elements``:
    element indices this assembler covers (default: all; give several assemblers the same
    ``pattern`` and ``accumulate=True`` to mix materials). ``parallel``: use the parallel kernel
    (default: False, see :meth:`assemble`). ``reference``: the :attr:`reference` of another
    assembler of the same mesh, formulation and J0 choice, to share instead of computing it
    again (its pattern included); ``pattern``: the CSR pattern alone.
    """

    def __init__(self, mesh, material, *, thickness: float, formulation: str = "standard",
                 j0: str | None = None, elements=None, pattern: CSRPattern | None = None,
                 parallel: bool = False, reference: Reference | None = None):
        if j0 is None:
            j0 = DEFAULT_J0.get(mesh.kind, "average")
        if formulation not in FORMULATIONS:
            raise CaseError("formulation", formulation, f"one of {', '.join(FORMULATIONS)}")
        if j0 not in J0_CHOICES:
            raise CaseError("j0", j0, f"one of {', '.join(J0_CHOICES)}")
        thickness = float(thickness)
        if not (math.isfinite(thickness) and thickness > 0.0):
            raise CaseError("thickness", thickness, "out-of-plane thickness > 0 [m]")
        # writable copies: numba types read-only arrays apart, which would compile the kernels
        # twice (once for the materials' read-only props, once for the elastic dummy terms)
        if isinstance(material, Prony):
            self.viscous = True
            self.props = np.array(material.props, dtype=float)
            self.terms = np.array(material.terms, dtype=float)
            self.state_rows = material.state_rows
        elif isinstance(material, Ogden):
            self.viscous = False
            self.props = np.array(material.props, dtype=float)
            self.terms = np.zeros((0, 3))
            self.state_rows = 0
        else:
            raise CaseError("material", type(material).__name__, "an Ogden or a Prony law")
        self.mesh = mesh
        self.material = material
        self.thickness = thickness
        self.formulation = formulation
        self.form = FORMULATIONS[formulation]
        self.j0 = j0
        self.j0mode = J0_CHOICES[j0]
        self.element = element_type(mesh.kind)
        self.conn = np.ascontiguousarray(mesh.elements, dtype=np.int64)
        if reference is None:
            dNdX, wdet = reference_gradients(mesh)
            reference = Reference(
                mesh=mesh, form=self.form, j0mode=self.j0mode, dNdX=dNdX, wdet=wdet,
                dNdX0=centroid_gradients(mesh) if (self.form != 0 and self.j0mode == 1) else np.zeros((1, 1, 2)),
                proj=linear_projection(mesh, wdet) if (self.form != 0 and self.j0mode == 2) else np.zeros((1, 1, 1)),
                pattern=pattern if pattern is not None else csr_pattern(mesh))
        elif reference.mesh is not mesh or (reference.form, reference.j0mode) != (self.form, self.j0mode):
            raise ValueError("reference: computed for another mesh, formulation or J0 choice")
        elif pattern is not None and pattern is not reference.pattern:
            raise ValueError("pattern: give the reference's pattern, or no pattern, with a reference")
        self.reference = reference
        self.dNdX, self.wdet = reference.dNdX, reference.wdet
        self.dNdX0, self.proj = reference.dNdX0, reference.proj
        self.elements = (np.arange(mesh.n_elem, dtype=np.int64) if elements is None
                         else np.ascontiguousarray(np.unique(np.asarray(elements, dtype=np.int64))))
        if self.elements.size and (self.elements[0] < 0 or self.elements[-1] >= mesh.n_elem):
            bad = int(self.elements[0] if self.elements[0] < 0 else self.elements[-1])
            raise CaseError("elements", bad, f"element indices in [0, {mesh.n_elem})")
        self.pattern = reference.pattern
        self.parallel = bool(parallel)
        ne, nq, nen = mesh.n_elem, self.element.nq, self.element.nen
        self.n_dof = mesh.n_dof
        self.status = np.zeros((ne, nq), dtype=np.int8)
        self.jmin = np.ones(ne)
        self._f = np.zeros(self.n_dof)
        self._data = self.pattern.new_data()
        self._dummy_state = np.zeros((0, 0, 0, 4))
        self._fe_all = np.zeros((ne, 2 * nen)) if self.parallel else None
        self._ke_all = np.zeros((ne, 2 * nen, 2 * nen)) if self.parallel else None
        self.reference_volume = float(self.wdet[self.elements].sum() * thickness)  # [m^3]

    # -- state -----------------------------------------------------------------------------
    @property
    def n_points(self) -> tuple[int, int]:
        return self.mesh.n_elem, self.element.nq

    def new_state(self) -> np.ndarray:
        """Zero history (ne, nq, 2n+2, 4) [Pa] for a Prony material; (0, 0, 0, 4) if elastic."""
        if not self.viscous:
            return self._dummy_state
        return np.zeros((self.mesh.n_elem, self.element.nq, self.state_rows, 4))

    def _states(self, state_old, state_new):
        if not self.viscous:
            return self._dummy_state, self._dummy_state
        ne, nq, rows = self.mesh.n_elem, self.element.nq, self.state_rows
        shape = (ne, nq, rows, 4)
        for name, st in (("state_old", state_old), ("state_new", state_new)):
            # more rows than this law's are allowed: a composite's state holds its longest Prony series
            if st is None or st.ndim != 4 or st.shape[:2] != (ne, nq) or st.shape[2] < rows or st.shape[3] != 4 \
                    or st.dtype != np.float64 or not st.flags.c_contiguous:
                raise ValueError(f"{name}: a C-contiguous float64 array {shape} is required for a Prony material")
        if state_old is state_new:
            raise ValueError("state_old and state_new must be different arrays")
        return state_old, state_new

    def _u(self, u):
        u = np.ascontiguousarray(u, dtype=float)
        if u.shape != (self.n_dof,):
            raise ValueError(f"u must be ({self.n_dof},) [m], got {u.shape}")
        return u

    def _worst(self) -> int:
        if not self.elements.size:
            return -1
        return int(self.elements[np.argmin(self.jmin[self.elements])])

    def _share_buffers(self, other: "Assembler") -> None:
        """Write into ``other``'s force and tangent buffers, point status and element J (the
        parts of a :class:`CompositeAssembler`: each writes its own elements' rows)."""
        self.status, self.jmin, self._f, self._data = other.status, other.jmin, other._f, other._data
        if self.parallel and other.parallel:
            self._fe_all, self._ke_all = other._fe_all, other._ke_all

    # -- the work ---------------------------------------------------------------------------
    def assemble(self, u, *, dt: float = 0.0, state_old=None, state_new=None, tangent: bool = True,
                 f=None, data=None, accumulate: bool = False) -> Assembled:
        """Internal force (n_dof,) [N] and tangent data (nnz,) [N/m] at displacement u (n_dof,) [m].

        Viscoelastic: ``state_old`` (history at t(n), read) and ``state_new`` (written with the
        history at t(n+1) for this u), ``dt`` = t(n+1) - t(n) [s]. ``f`` / ``data``: arrays to
        write into (default: the assembler's buffers, overwritten by the next call);
        ``accumulate=True`` adds to them instead of zeroing first.
        """
        u = self._u(u)
        so, sn = self._states(state_old, state_new)
        f = self._f if f is None else f
        data_arr = self._data if data is None else data
        if not accumulate:
            f[:] = 0.0
            if tangent:
                data_arr[:] = 0.0
        args = (self.elements, self.conn, self.dNdX, self.wdet, self.dNdX0, self.proj, u, self.thickness, self.form,
                self.j0mode, self.viscous, self.props, self.terms, prony_weight_table(float(dt), self.terms), so, sn,
                bool(tangent), self.pattern.scatter,
                f, data_arr, self.status, self.jmin)
        if self.parallel:
            n_bad = assemble_parallel(*args, self._fe_all, self._ke_all, 4 * numba.get_num_threads())
        else:
            n_bad = assemble_serial(*args)
        return Assembled(f, data_arr if tangent else None, self.status, self.jmin, int(n_bad), self._worst())

    def output(self, u, *, dt: float = 0.0, state_old=None, state_new=None, le=None, sig=None):
        """``(LE, S)`` at the integration points: (ne, nq, 4) [-] and (ne, nq, 4) [Pa] Cauchy.

        Rows of elements outside this assembler's set are NaN (or, with ``le`` / ``sig`` given,
        arrays to write this set's rows into, left as they are). Viscoelastic: as in
        :meth:`assemble` (``state_new`` is written; pass a scratch array to keep it apart).
        """
        u = self._u(u)
        so, sn = self._states(state_old, state_new if state_new is not None else
                              (None if state_old is None else np.empty_like(state_old)))
        ne, nq = self.n_points
        le = np.full((ne, nq, 4), np.nan) if le is None else le
        sig = np.full((ne, nq, 4), np.nan) if sig is None else sig
        n_bad = output_points(self.elements, self.conn, self.dNdX, self.wdet, self.dNdX0, self.proj, u, self.form,
                              self.j0mode, self.viscous, self.props, self.terms,
                              prony_weight_table(float(dt), self.terms), so, sn, le, sig,
                              self.status, self.jmin)
        if n_bad:
            raise ValueError(f"{n_bad} element(s) with J <= 0; worst: element {self._worst()}")
        return le, sig

    def strain_energy(self, u) -> float:
        """Elastic strain energy ``t sum w U(Fbar)`` [J] (Ogden only; for F-bar, Fbar is used)."""
        if self.viscous:
            raise ValueError("strain_energy is defined here for an elastic (Ogden) material only")
        ne, nq = self.n_points
        density = np.zeros((ne, nq))
        n_bad = energy_density_kernel(self.elements, self.conn, self.dNdX, self.wdet, self.dNdX0, self.proj,
                                      self._u(u), self.form, self.j0mode, self.props, self.status, self.jmin, density)
        if n_bad:
            return math.nan
        e = self.elements
        return float(self.thickness * np.sum(self.wdet[e] * density[e]))

    def energy_density(self, u, out=None) -> np.ndarray:
        """(ne, nq) [J/m^3] the Ogden strain energy density per unit reference volume at the
        integration points of this set (elastic laws only; other rows NaN, or left in ``out``)."""
        if self.viscous:
            raise ValueError("energy_density is defined here for an elastic (Ogden) material only")
        ne, nq = self.n_points
        out = np.full((ne, nq), np.nan) if out is None else out
        n_bad = energy_density_kernel(self.elements, self.conn, self.dNdX, self.wdet, self.dNdX0, self.proj,
                                      self._u(u), self.form, self.j0mode, self.props, self.status, self.jmin, out)
        if n_bad:
            raise ValueError(f"{n_bad} element(s) with J <= 0; worst: element {self._worst()}")
        return out

    def matrix(self, data=None):
        """The tangent as a CSR matrix (n_dof, n_dof) [N/m] on ``data`` (default: the last one)."""
        return self.pattern.matrix(self._data if data is None else data)


class CompositeAssembler:
    """Several materials on one mesh: one :class:`Assembler` per element set (its ``parts``),
    sharing the reference data (gradients, CSR pattern), the force and tangent buffers, the
    per-point status and the per-element J; their forces and tangents are summed on the shared
    pattern and their point output merged. The interface is the :class:`Assembler`'s.

    ``regions``: the laws per element set, objects with ``material`` (:class:`Ogden` or
    :class:`Prony`) and ``elements`` ((k,) int) (:class:`~fingersim.model.fe.model.MaterialRegion`),
    together a partition of the elements. ``elements``: cover only these elements (each part
    keeps its share; parts left with none are dropped, one kept if all are). Other arguments as
    :class:`Assembler`'s, the same for every part. One region is one :class:`Assembler` called
    straight through: no cost over it (measured: the same force, tangent and output bit for
    bit, and the same time).

    The viscous history of the composite is one array (ne, nq, rows, 4), ``rows`` the largest
    ``2n + 2`` of its Prony laws: each law reads and writes its own elements' rows ``0 .. 2n+1``
    (a law with fewer terms leaves the rest of its rows unused; an elastic law none).
    """

    def __init__(self, mesh, regions, *, thickness: float, formulation: str = "standard", j0: str | None = None,
                 elements=None, parallel: bool = False, reference: Reference | None = None):
        regions = list(regions)
        if not regions:
            raise ValueError("regions: at least one material region")
        shares = [np.asarray(r.elements, dtype=np.int64) for r in regions]
        if elements is not None:
            keep = np.asarray(elements, dtype=np.int64)
            shares = [np.intersect1d(x, keep) for x in shares]
        picked = [k for k, x in enumerate(shares) if x.size] or [0]
        parts = []
        for k in picked:
            part = Assembler(mesh, regions[k].material, thickness=thickness, formulation=formulation, j0=j0,
                             elements=None if (elements is None and len(regions) == 1) else shares[k],
                             parallel=parallel, reference=reference if not parts else parts[0].reference)
            if parts:
                part._share_buffers(parts[0])
            parts.append(part)
        self.parts = tuple(parts)
        first = parts[0]
        self.mesh = mesh
        self.reference = first.reference
        self.pattern = first.pattern
        self.n_dof = first.n_dof
        self.thickness = first.thickness
        self.formulation = formulation
        self.viscous = any(p.viscous for p in parts)
        self.state_rows = max(p.state_rows for p in parts)
        self.status, self.jmin = first.status, first.jmin
        self.elements = np.unique(np.concatenate([p.elements for p in parts]))
        self.reference_volume = float(sum(p.reference_volume for p in parts))  # [m^3]

    @property
    def n_points(self) -> tuple[int, int]:
        return self.parts[0].n_points

    def new_state(self) -> np.ndarray:
        """Zero history (ne, nq, rows, 4) [Pa] (see the class docstring); (0, 0, 0, 4) if all elastic."""
        if len(self.parts) == 1 or not self.viscous:
            return self.parts[0].new_state()
        ne, nq = self.n_points
        return np.zeros((ne, nq, self.state_rows, 4))

    def assemble(self, u, *, dt: float = 0.0, state_old=None, state_new=None, tangent: bool = True,
                 f=None, data=None, accumulate: bool = False) -> Assembled:
        """The parts' internal forces (n_dof,) [N] and tangents (nnz,) [N/m] summed; as :meth:`Assembler.assemble`."""
        if len(self.parts) == 1:
            return self.parts[0].assemble(u, dt=dt, state_old=state_old, state_new=state_new, tangent=tangent,
                                          f=f, data=data, accumulate=accumulate)
        n_bad = 0
        for k, part in enumerate(self.parts):
            res = part.assemble(u, dt=dt, state_old=state_old if part.viscous else None,
                                state_new=state_new if part.viscous else None, tangent=tangent, f=f, data=data,
                                accumulate=accumulate or k > 0)
            f, data = res.f_int, res.data if tangent else data
            n_bad += res.n_bad
        worst = int(self.elements[np.argmin(self.jmin[self.elements])]) if self.elements.size else -1
        return Assembled(f, data if tangent else None, self.status, self.jmin, n_bad, worst)

    def output(self, u, *, dt: float = 0.0, state_old=None, state_new=None):
        """``(LE, S)`` (ne, nq, 4) [-], [Pa] of every part, merged; as :meth:`Assembler.output`."""
        if len(self.parts) == 1:
            return self.parts[0].output(u, dt=dt, state_old=state_old, state_new=state_new)
        ne, nq = self.n_points
        le = np.full((ne, nq, 4), np.nan)
        sig = np.full((ne, nq, 4), np.nan)
        for part in self.parts:
            part.output(u, dt=dt, state_old=state_old if part.viscous else None,
                        state_new=state_new if part.viscous else None, le=le, sig=sig)
        return le, sig

    def strain_energy(self, u) -> float:
        """Elastic strain energy [J] of every part (elastic laws only)."""
        return float(sum(p.strain_energy(u) for p in self.parts))

    def energy_density(self, u) -> np.ndarray:
        """(ne, nq) [J/m^3] of every part merged (elastic laws only); as :meth:`Assembler.energy_density`."""
        ne, nq = self.n_points
        out = np.full((ne, nq), np.nan)
        for part in self.parts:
            part.energy_density(u, out=out)
        return out

    def matrix(self, data=None):
        """The tangent as a CSR matrix (n_dof, n_dof) [N/m] on ``data`` (default: the last one)."""
        return self.parts[0].matrix(data)

r"""Homogeneous material tests of a law, as a material-testing machine runs them (numba).

A plane-strain block, ``F = diag(l1, l2, 1)``, its lateral face free (``S22 = 0``), under a nominal
stress history ``P11(t)``. At every step Newton on ``(l1, l2)`` with the Prony point kernel
:func:`fingersim.materials.prony_pk2_plane` and its consistent tangent::

    r1 = l1 S11(l1, l2) - P11(t_n+1) = 0,     r2 = S22(l1, l2) = 0
    dE11 = l1 dl1,  dE22 = l2 dl2          (so dr1/dl1 = S11 + l1^2 D11, ...)

An elastic law is the same with no Prony terms. The driver knows nothing of meshes; the figures
of :mod:`fingersim.post.material_plots` and the verification read it.
"""
from __future__ import annotations

import numpy as np
from numba import njit

import fingersim._jit  # noqa: F401  (numba cache keyed on the kernels' sources; before any @njit)
from fingersim.materials.viscoelastic import prony_pk2_plane


@njit(cache=True)
def creep_history(props, terms, t, p11, l1_out, l2_out):
    """Homogeneous plane-strain creep: Newton on (l1, l2) with the Prony kernel at every step.

    props: Prony.props (instantaneous Ogden constants); terms: Prony.terms (n, 3)
    t:     (m,) [s] increasing times, t[0] = 0 (undeformed, no history)
    p11:   (m,) [Pa] nominal stress P11 at those times (S22 = 0 throughout)
    l1_out, l2_out: (m,) out, the stretches [-]
    Returns the largest Newton iteration count, or -1 if a step did not converge.
    """
    n = terms.shape[0]
    old = np.zeros((2 * n + 2, 4))
    new = np.zeros((2 * n + 2, 4))
    s = np.empty(4)
    d = np.empty((4, 4))
    F = np.eye(3)
    l1 = 1.0
    l2 = 1.0
    l1_out[0] = 1.0
    l2_out[0] = 1.0
    scale = 0.0
    for k in range(len(p11)):
        scale = max(scale, abs(p11[k]))
    tol = 1e-10 * max(scale, 1.0)
    worst = 0
    for k in range(1, len(t)):
        dt = t[k] - t[k - 1]
        it = 0
        while True:
            F[0, 0] = l1
            F[1, 1] = l2
            if prony_pk2_plane(F, dt, props, terms, old, s, d, new) != 0:
                return -1
            r1 = l1 * s[0] - p11[k]
            r2 = s[1]
            if abs(r1) < tol and abs(r2) < tol:
                break
            j11 = s[0] + l1 * d[0, 0] * l1
            j12 = l1 * d[0, 1] * l2
            j21 = d[1, 0] * l1
            j22 = d[1, 1] * l2
            det = j11 * j22 - j12 * j21
            l1 -= (j22 * r1 - j12 * r2) / det
            l2 -= (-j21 * r1 + j11 * r2) / det
            it += 1
            if it > 40:
                return -1
        worst = max(worst, it)
        old[:, :] = new
        l1_out[k] = l1
        l2_out[k] = l2
    return worst

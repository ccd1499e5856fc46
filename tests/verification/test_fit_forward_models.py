"""The fit's incompressible history model against the library's compressible Prony kernel.

Reference: fingersim's own constitutive code, the one the FE fingertip runs. A homogeneous
plane-strain block, ``F = diag(l1, l2, 1)`` with the lateral face free (``S22 = 0``), is the
planar (pure shear) test: the fit's planar mode has ``l2 = 1`` constrained and ``l3 = 1/l`` free,
the same state with directions 2 and 3 swapped. The library law is compressible
(``Ogden.from_poisson``), the fit's is incompressible, so they agree only in the limit
``nu -> 1/2``: the tests assert that the difference falls in proportion to ``1 - 2 nu``
(ratio 9..11 per decade of ``1 - 2 nu``), with a relative difference below ``2 (1 - 2 nu)``.
Anything else (a different recursion, a wrong frame of the constants, a wrong pressure) would
leave a difference that does not vanish with ``1 - 2 nu``.

* creep: the library's homogeneous creep driver :func:`fingersim.materials.homogeneous.creep_history`
  (Newton on ``(l1, l2)`` with :func:`fingersim.materials.prony_pk2_plane`) under a ramp, hold,
  unload and recovery; the fit's stress-controlled kernel on the same rows;
* relaxation after a ramp: a stretch-driven driver written here around the same library kernel
  (Newton on ``l2`` for ``S22 = 0`` at the imposed ``l1``); the fit's stretch-controlled kernel.
"""
from __future__ import annotations

import numpy as np
import pytest

from fingersim.fit import ModelSpec, TestData
from fingersim.fit.forward import Problem
from fingersim.materials import Ogden, Prony, prony_pk2_plane
from fingersim.materials.homogeneous import creep_history

MPa = 1e6
MU, ALPHA = np.array([0.45 * MPa, 0.04 * MPa]), np.array([1.8, 5.0])
G, TAU = np.array([0.2, 0.1]), np.array([0.4, 4.0])
SPEC = ModelSpec(2, 2)
THETA = np.concatenate([MU, ALPHA, G, TAU])  # long-term frame


def library_law(nu: float) -> Prony:
    return Prony(base=Ogden.from_poisson(tuple(MU), tuple(ALPHA), nu), g=tuple(G), tau=tuple(TAU), moduli="long_term")


def creep_times():
    return np.unique(np.concatenate([np.linspace(0, 1, 51), np.linspace(1, 10, 181), np.linspace(10, 11, 51),
                                     np.linspace(11, 20, 91)]))


def creep_load(t):
    return 0.25 * MPa * np.interp(t, [0, 1, 10, 11, 20], [0, 1, 1, 0, 0])


def library_creep(nu):
    t = creep_times()
    law = library_law(nu)
    l1, l2 = np.empty_like(t), np.empty_like(t)
    assert creep_history(law.props, law.terms, t, creep_load(t), l1, l2) >= 0
    return t, l1


def fit_creep():
    t = creep_times()
    test = TestData("c", "planar", "stress", np.ones(t.size), creep_load(t), time=t)  # row 0: t = 0, P = 0
    (strain,), _ = Problem([test], SPEC).predict(THETA)
    return 1.0 + strain


def library_relaxation(nu, t, l1):
    """Stretch-driven plane strain: Newton on l2 with S22 = 0; returns the nominal stress P11 [Pa]."""
    law = library_law(nu)
    old = law.new_state()
    new = np.empty_like(old)
    s, d = np.empty(4), np.empty((4, 4))
    F = np.eye(3)
    l2, out, tp = 1.0, np.zeros_like(t), 0.0
    for k, (tk, lk) in enumerate(zip(t, l1)):
        F[0, 0] = lk
        for _ in range(50):
            F[1, 1] = l2
            assert prony_pk2_plane(F, tk - tp, law.props, law.terms, old, s, d, new) == 0
            if abs(s[1]) < 1e-9 * MPa:
                break
            l2 -= s[1] / (d[1, 1] * l2)  # dS22/dl2 = D22 dE22/dl2 = D22 l2
        else:
            raise AssertionError("Newton did not converge")
        out[k] = lk * s[0]
        old, new, tp = new, old, tk
    return out


def relax_rows():
    t = np.concatenate([np.linspace(0.0, 0.5, 26), np.geomspace(0.55, 40.0, 60)])
    return t, np.where(t <= 0.5, 1.0 + t, 1.5)


@pytest.mark.parametrize("case", ["creep", "relaxation"])
def test_incompressible_limit_of_the_library_kernel(case):
    if case == "creep":
        ours = fit_creep()
        errs = []
        for nu in (0.495, 0.4995, 0.49995):
            _, l1 = library_creep(nu)
            errs.append(np.max(np.abs(l1 - ours)) / np.max(np.abs(ours - 1.0)))
    else:
        t, l1 = relax_rows()
        test = TestData("r", "planar", "stretch", l1, np.zeros(t.size), time=t)  # row 0: t = 0, l = 1
        (ours,), _ = Problem([test], SPEC).predict(THETA)
        errs = []
        for nu in (0.495, 0.4995, 0.49995):
            ref = library_relaxation(nu, t, l1)
            errs.append(np.max(np.abs(ref - ours)) / np.max(np.abs(ours)))
    errs = np.array(errs)
    ratios = errs[:-1] / errs[1:]
    assert np.all((ratios > 9.0) & (ratios < 11.0)), (errs, ratios)  # first order in 1 - 2 nu
    assert np.all(errs / (1.0 - 2.0 * np.array([0.495, 0.4995, 0.49995])) < 2.0), errs

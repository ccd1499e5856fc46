r"""Finite-strain Prony-series viscoelasticity on an Ogden base: Lagrangian internal variables.

Model (Simo 1987; Holzapfel 2000, ch. 6; Holzapfel & Gasser 2001)
------------------------------------------------------------------
The instantaneous (glassy) elastic response is the Ogden law of
:mod:`fingersim.materials.hyperelastic` with the *instantaneous* constants, split into
``S0 = S0vol + S0iso`` (2nd Piola-Kirchhoff [Pa]). Each Prony term i carries a stress-like
internal variable in the reference configuration, ``Q_i`` (isochoric) and ``R_i``
(volumetric), and::

    S(t)    = S0vol(t) + S0iso(t) - sum_i Q_i(t) - sum_i R_i(t)
    dQ_i/dt = (g_i S0iso(t) - Q_i) / tau_i,    dR_i/dt = (k_i S0vol(t) - R_i) / tau_i,
    Q_i(0) = R_i(0) = 0

i.e. the hereditary integral ``S = S0vol + int_0^t g_R(t-s) dS0iso/ds ds`` (plus the k analogue)
with ``g_R(t) = 1 - sum g_i (1 - exp(-t/tau_i))``: instantaneous response ``S0``, long-term
response ``S0vol (1 - sum k_i) + S0iso (1 - sum g_i)``. This is the Abaqus relaxation function
and the Abaqus meaning of g_i and k_i (ratios of the instantaneous moduli, one relaxation time
per row (g_i, k_i, tau_i)).

Integration over a step dt (exact if S0 is linear in time over the step; Simo 1987, Holzapfel
& Gasser 2001, Abaqus' "linear over the increment" assumption)::

    Q_i(n+1) = E_i Q_i(n) + g_i (a_i S0iso(n+1) + b_i S0iso(n))
    E_i = exp(-x_i),  x_i = dt/tau_i,  a_i = 1 - (1 - E_i)/x_i,  b_i = (1 - E_i)/x_i - E_i

(series in x_i below x = 1e-2, where the closed forms cancel). Second-order accurate in dt,
unconditionally stable, dt = 0 allowed (then Q is unchanged). Consistent tangent::

    dS(n+1)/dE(n+1) = (1 - sum_i g_i a_i) D0iso + (1 - sum_i k_i a_i) D0vol

Instantaneous or long-term constants (Abaqus *HYPERELASTIC, MODULI=INSTANTANEOUS | LONG TERM)
----------------------------------------------------------------------------------------------
``Prony(moduli=...)`` is required. ``"instantaneous"``: the base Ogden constants are the glassy
ones, used as given. ``"long_term"``: they are the equilibrium ones, and the instantaneous law is
``mu_i,0 = mu_i / (1 - sum g_i)`` and ``1/D_k,0 = (1/D_k) / (1 - sum k_i)`` (i.e.
``D_k,0 = D_k (1 - sum k_i)``); alpha_i are unchanged. This is the conversion of the Abaqus
Analysis User's Guide ("Time domain viscoelasticity": ``G_inf = G0 (1 - sum g_i)``,
``K_inf = K0 (1 - sum k_i)``) applied to the hyperelastic constants. With k = 0 (the artificial-skin
paper's case) only the shear part is scaled, so a Poisson's ratio given with long-term constants holds
for the long-term material and the instantaneous one is more compressible (nu0 = 0.461 for the
polyurethane substitute at nu = 0.475). Whether Abaqus computes D1 from nu with the long-term or
the instantaneous mu0 in that case was not checked. LONG TERM is Abaqus/
Standard's documented default for *ELASTIC with *VISCOELASTIC; a model file that does not state
the option most likely used it.

How this differs from Abaqus' finite-strain viscoelasticity
----------------------------------------------------------
This is the Simo (1987) / Holzapfel (2000) form: the hereditary integral acts on the
*isochoric 2nd Piola-Kirchhoff* stress in the *reference* configuration. Pushed forward,
``F Q_i F^T`` (a Kirchhoff stress) transports past Kirchhoff stresses with the full relative
deformation gradient, and the result is not re-projected onto its deviator, so the viscous
stress carries a small pressure-like part (taken up by the volumetric response).

Abaqus (Theory Manual, "Finite-strain viscoelasticity", sec. 4.8.2 in the 6.x numbering)
applies the hereditary integral to the *deviatoric instantaneous Kirchhoff* stress in the
*current* configuration, and transports each past stress to time t with the relative
*distortional* deformation gradient ``Fb_t(t - s)`` before integrating (then the same
linear-in-time recursion over the increment). The differences are therefore (i) the stress
measure and configuration, (ii) transport with ``F`` instead of ``Fb`` (a factor
``(J(t)/J(s))^(2/3)`` on past stresses, about 1 % of the viscous stress at nu = 0.475 and
0.4 MPa), and (iii) the deviatoric projection. Both reduce to linear viscoelasticity with the same g_R(t) at small
strain, and both give exactly g_R(t) for relaxation after a step to a fixed F. They differ when
the stretch changes during the memory time (the ramps, and creep during a hold), by an amount
that grows with strain; our working estimate is a few percent at 40 % strain for the
artificial-skin paper's load history. That figure, and the exact form of the Abaqus transport,
were not re-derived or checked here: a peer comparison with Abaqus (or FEBio's uncoupled viscoelastic material) is the way to pin it.

State layout (per integration point; the FE holds ``(n_points, 2 n + 2, 4)``)
----------------------------------------------------------------------------
``h[0:n]`` = Q_i, ``h[n:2n]`` = R_i, ``h[2n]`` = S0iso(n), ``h[2n+1]`` = S0vol(n), every row a
Voigt 4-vector (S11, S22, S12, S33) [Pa]. ``state_old`` is read, ``state_new`` written; they must
be different arrays (keep the converged state apart from the Newton iterate anyway). A fresh
state is all zeros (undeformed, no history).

References
----------
* J. C. Simo (1987), On a fully three-dimensional finite-strain viscoelastic damage model:
  formulation and computational aspects, CMAME 60, 153-173.
* G. A. Holzapfel (2000), Nonlinear Solid Mechanics, Wiley, ch. 6 (viscoelasticity at finite strains).
* G. A. Holzapfel, T. C. Gasser (2001), A viscoelastic model for fiber-reinforced composites
  at finite strains: continuum basis, computational aspects and applications, CMAME 190,
  4379-4403 (the recursion with the linear-in-time assumption).
* Abaqus Theory Manual, sec. 4.8.2 "Finite-strain viscoelasticity"; Abaqus Analysis User's
  Guide, "Time domain viscoelasticity" (Prony ratios, MODULI=INSTANTANEOUS | LONG TERM).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numba import njit

from fingersim.errors import CaseError
from fingersim.materials.hyperelastic import OK, Ogden, _float_tuple, ogden_pk2_plane_weighted

MODULI = ("instantaneous", "long_term")


@dataclass(frozen=True, kw_only=True)
class Prony:
    """Prony-series viscoelasticity wrapping an Ogden law.

    ``base``: the Ogden law whose constants are instantaneous or long-term, as ``moduli`` says
    (required, no default). ``g`` (n,) [-] isochoric ratios, ``k`` (n,) [-] volumetric ratios
    (default zeros), ``tau`` (n,) [s] relaxation times. ``0 <= g_i``, ``sum g < 1``, same for k,
    ``tau_i > 0``.

    Derived, for the kernels: ``props`` = the *instantaneous* Ogden's packed array and
    ``terms`` (n, 3) = rows (g_i, k_i, tau_i [s]).
    """

    base: Ogden
    g: tuple[float, ...]
    tau: tuple[float, ...]
    moduli: str
    k: tuple[float, ...] | None = None
    instantaneous: Ogden = field(init=False, repr=False, compare=False)
    long_term: Ogden = field(init=False, repr=False, compare=False)
    terms: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        if not isinstance(self.base, Ogden):
            raise CaseError("base", type(self.base).__name__, "an Ogden law")
        if self.moduli not in MODULI:
            raise CaseError("moduli", self.moduli, "\"instantaneous\" or \"long_term\" (required)")
        g = _float_tuple(self.g, "g")
        tau = _float_tuple(self.tau, "tau")
        k = (0.0,) * len(g) if self.k is None else _float_tuple(self.k, "k")
        if len(tau) != len(g):
            raise CaseError("tau", tau, f"one relaxation time per g term ({len(g)})")
        if len(k) != len(g):
            raise CaseError("k", k, f"one k per g term ({len(g)}), or none")
        for name, vals in (("g", g), ("k", k)):
            for i, v in enumerate(vals):
                if v < 0.0:
                    raise CaseError(f"{name}[{i}]", v, f"{name}_i >= 0")
            if not sum(vals) < 1.0:
                raise CaseError(name, vals, f"sum of {name}_i < 1 (the long-term modulus must stay > 0)")
        for i, v in enumerate(tau):
            if not v > 0.0:
                raise CaseError(f"tau[{i}]", v, "relaxation time > 0 [s]")
        object.__setattr__(self, "g", g)
        object.__setattr__(self, "k", k)
        object.__setattr__(self, "tau", tau)
        shear = 1.0 - sum(g)
        bulk = 1.0 - sum(k)
        if self.moduli == "instantaneous":
            inst = self.base
            lt = self.base.scaled(shear, bulk)
        else:
            inst = self.base.scaled(1.0 / shear, 1.0 / bulk)
            lt = self.base
        object.__setattr__(self, "instantaneous", inst)
        object.__setattr__(self, "long_term", lt)
        terms = np.array([g, k, tau], dtype=float).T.copy()
        terms.setflags(write=False)
        object.__setattr__(self, "terms", terms)

    @property
    def n_terms(self) -> int:
        return len(self.g)

    @property
    def props(self) -> np.ndarray:
        """Packed instantaneous Ogden constants (see :class:`Ogden`)."""
        return self.instantaneous.props

    @property
    def state_rows(self) -> int:
        return 2 * self.n_terms + 2

    def new_state(self, n_points: int | None = None) -> np.ndarray:
        """Zero history: (2n+2, 4), or (n_points, 2n+2, 4) [Pa]."""
        shape = (self.state_rows, 4) if n_points is None else (n_points, self.state_rows, 4)
        return np.zeros(shape)

    def relaxation_function(self, t) -> np.ndarray:
        """g_R(t) = 1 - sum g_i (1 - exp(-t/tau_i)) [-]."""
        t = np.asarray(t, dtype=float)
        out = np.ones_like(t)
        for gi, ti in zip(self.g, self.tau):
            out -= gi * (-np.expm1(-t / ti))
        return out

    def pk2(self, F: np.ndarray, dt: float, state_old: np.ndarray):
        """``(S (4,), D (4, 4), state_new)`` at one point (allocating; for tests and scripts)."""
        s, d, new = np.empty(4), np.empty((4, 4)), np.empty_like(state_old)
        status = prony_pk2_plane(np.ascontiguousarray(F, dtype=float), float(dt), self.props,
                                 self.terms, state_old, s, d, new)
        if status != OK:
            raise ValueError(f"J <= 0 for F = {np.asarray(F).tolist()}")
        return s, d, new


@njit(cache=True)
def prony_weights(x):
    """(E, a, b) of the linear-in-time recursion for x = dt/tau >= 0."""
    if x < 1e-2:
        e = math.exp(-x)
        x2 = x * x
        a = x * (0.5 - x / 6.0 + x2 / 24.0 - x2 * x / 120.0 + x2 * x2 / 720.0 - x2 * x2 * x / 5040.0)
        b = x * (0.5 - x / 3.0 + x2 / 8.0 - x2 * x / 30.0 + x2 * x2 / 144.0 - x2 * x2 * x / 840.0)
        return e, a, b
    e = math.exp(-x)
    f = -math.expm1(-x) / x
    return e, 1.0 - f, f - e


@njit(cache=True)
def prony_weight_table(dt, terms):
    """(n, 3): (E_i, a_i, b_i) of :func:`prony_weights` at x_i = dt / tau_i, for every term.

    They depend on dt only: the FE assembly computes them once per call, not per point."""
    n = terms.shape[0]
    out = np.empty((n, 3))
    for i in range(n):
        e, a, b = prony_weights(dt / terms[i, 2])
        out[i, 0] = e
        out[i, 1] = a
        out[i, 2] = b
    return out


@njit(cache=True)
def prony_pk2_plane(F, dt, props, terms, state_old, s, d, state_new):
    """Viscoelastic 2nd Piola-Kirchhoff stress, consistent tangent and updated history, one point.

    F:         (3, 3) deformation gradient at t(n+1) [-] (block form, see hyperelastic)
    dt:        t(n+1) - t(n) [s], >= 0
    props:     Prony.props (instantaneous Ogden constants)
    terms:     Prony.terms (n, 3): g_i [-], k_i [-], tau_i [s]
    state_old: (2n+2, 4) [Pa] history at t(n) (read only)
    s:         (4,) out, S(n+1) = (S11, S22, S12, S33) [Pa]
    d:         (4, 4) out, dS(n+1)/dE(n+1), E = (E11, E22, 2 E12, E33) [Pa]
    state_new: (2n+2, 4) out [Pa] history at t(n+1); must not be state_old
    Returns OK (0) or BAD_JACOBIAN (outputs not valid).
    """
    return prony_pk2_plane_w(F, prony_weight_table(dt, terms), props, terms, state_old, s, d, state_new)


@njit(cache=True)
def prony_pk2_plane_w(F, pw, props, terms, state_old, s, d, state_new):
    """:func:`prony_pk2_plane` with the step's weights ``pw`` = :func:`prony_weight_table` (dt, terms)."""
    n = terms.shape[0]
    w_iso = 1.0
    w_vol = 1.0
    for i in range(n):
        a = pw[i, 1]
        w_iso -= terms[i, 0] * a
        w_vol -= terms[i, 1] * a
    s0i = state_new[2 * n]
    s0v = state_new[2 * n + 1]
    status = ogden_pk2_plane_weighted(F, props, w_iso, w_vol, s0i, s0v, d)
    if status != OK:
        return status
    for j in range(4):
        s[j] = s0i[j] + s0v[j]
    p0i = state_old[2 * n]
    p0v = state_old[2 * n + 1]
    for i in range(n):
        e = pw[i, 0]
        a = pw[i, 1]
        b = pw[i, 2]
        gi = terms[i, 0]
        ki = terms[i, 1]
        for j in range(4):
            q = e * state_old[i, j] + gi * (a * s0i[j] + b * p0i[j])
            r = e * state_old[n + i, j] + ki * (a * s0v[j] + b * p0v[j])
            state_new[i, j] = q
            state_new[n + i, j] = r
            s[j] -= q + r
    return OK

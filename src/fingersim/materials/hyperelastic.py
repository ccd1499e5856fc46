r"""Compressible Ogden hyperelasticity in the Abaqus form, as numba kernels for a plane-strain FE.

Strain energy (Abaqus Theory Manual, "Hyperelastic material behavior", sec. 4.6.1; Ogden 1972)
---------------------------------------------------------------------------------------------
::

    U = sum_{i=1..N} 2 mu_i / alpha_i^2 (lb1^a_i + lb2^a_i + lb3^a_i - 3)
      + sum_{k=1..M} 1/D_k (J - 1)^(2k),          lbj = J^(-1/3) lj,   J = l1 l2 l3

``lj`` are the principal stretches (``lj^2`` the eigenvalues of ``C = F^T F``), ``mu_i`` [Pa],
``alpha_i`` [-], ``D_k`` [1/Pa]. Initial shear modulus ``mu0 = sum mu_i``, initial bulk modulus
``K0 = 2/D1``; from a Poisson's ratio, ``D1 = 3 (1 - 2 nu) / (mu0 (1 + nu))``. A ``D_k = 0`` with
``k >= 2`` is no term; ``D1 = 0`` (Abaqus' incompressible limit) needs a mixed u-p element and is
refused here: give ``nu < 0.5`` (0.499 is fine).

Special cases (exact, for any J, since ``sum lbj^2 = I1b`` and ``sum lbj^-2 = I2b``):

* neo-Hooke ``U = C10 (I1b - 3) + (J-1)^2/D1``  ->  N = 1, ``alpha = 2``, ``mu = 2 C10``;
* Mooney-Rivlin ``U = C10 (I1b - 3) + C01 (I2b - 3) + (J-1)^2/D1``  ->  N = 2,
  ``alpha = (2, -2)``, ``mu = (2 C10, 2 C01)``. (Not ``-2 C01``: in the Abaqus form the
  coefficient ``2 mu/alpha^2`` does not change sign with alpha; ``-2 C01`` is the mapping for
  Ogden's own convention ``sum mu_p/alpha_p (...)``, where ``mu_p = 2 mu_i / alpha_i``.)

Stress and tangent in principal form (Ogden 1984, ch. 4; Simo & Taylor 1991; Holzapfel 2000, ch. 6)
-------------------------------------------------------------------------------------------------
With ``Ca = la^2`` and eigenvectors ``Na`` of ``C``, the principal Kirchhoff stresses are
``tau_a = la dU/dla`` and ``S = sum_a S_a Na (x) Na`` with ``S_a = tau_a / Ca``::

    tau_a^iso = sum_i 2 mu_i/alpha_i (lba^a_i - 1/3 sum_b lbb^a_i)
    tau_a^vol = J p,     p = dU_vol/dJ = sum_k 2k/D_k (J-1)^(2k-1)

The material tangent ``CC = dS/dE = 2 dS/dC`` is::

    CC = sum_ab A_ab Ma (x) Mb + sum_{a<b} G_ab Hab (x) Hab,
    Ma = Na (x) Na,  Hab = Na (x) Nb + Nb (x) Na,
    A_ab = c_ab / (Ca Cb) - 2 delta_ab tau_a / Ca^2,   c_ab = lb d tau_a / d lb   (symmetric)
    G_ab = (S_b - S_a) / (Cb - Ca)

    c_ab^iso = sum_i 2 mu_i (delta_ab lba^a - (lba^a + lbb^a)/3 + 1/9 sum_c lbc^a)
    c_ab^vol = J (p + J dp/dJ)

``G_ab`` is the removable 0/0 of the spectral form at equal stretches (every undeformed state).
It is evaluated here without perturbation and without a switch to a limit formula, through the
exact rewriting::

    G_ab = (Ca Delta_ab - tau_a) / (Ca Cb),
    Delta_ab = (tau_b - tau_a)/(Cb - Ca)
             = sum_i 2 mu_i/alpha_i J^(-alpha_i/3) Ca^(alpha_i/2 - 1) phi(alpha_i/2, ln(Cb/Ca)),
    phi(p, t) = (e^(p t) - 1)/(e^t - 1) = expm1(p t)/expm1(t),   phi(p, 0) = p

(the volumetric part contributes nothing to ``Delta_ab``). ``phi`` is smooth and evaluated with
``expm1`` to full relative precision for every ``t``, so the tangent is continuous and accurate
at, and arbitrarily near, equal stretches (verified against finite differences down to relative
stretch gaps of 1e-9 and at exactly equal stretches). FEBio and Simo & Taylor perturb equal
eigenvalues instead, which trades some accuracy near coalescence for simplicity.

Plane strain and the Voigt convention
-------------------------------------
The kernels take ``F`` (3, 3) of the form ``[[F11, F12, 0], [F21, F22, 0], [0, 0, F33]]``: plane
strain has ``F33 = 1``; ``F33 != 1`` is allowed (homogeneous uniaxial tests, generalized plane
strain). The entries ``F13, F23, F31, F32`` are not read (they must be zero). ``C`` is then
block-diagonal: its in-plane 2x2 block is diagonalised in closed form (angle ``theta``,
``N1 = (cos, sin, 0)``, ``N2 = (-sin, cos, 0)``) and ``N3 = e3``. Only the in-plane pair has a
shear coupling in the (11, 22, 12, 33) block; the (13, 23) pairs do not enter it.

Voigt order everywhere: ``S = (S11, S22, S12, S33)`` [Pa] and ``E = (E11, E22, 2 E12, E33)``
(engineering shear), so that ``dS = D dE`` with ``D`` (4, 4) [Pa] symmetric. The plane-strain FE
uses ``D[:3, :3]`` and ``S[:3]``; ``S[3] = S33`` is the out-of-plane stress for output.

References
----------
* R. W. Ogden (1972), Large deformation isotropic elasticity - on the correlation of theory and
  experiment for incompressible rubberlike solids, Proc. R. Soc. Lond. A 326, 565-584.
* R. W. Ogden (1984), Non-Linear Elastic Deformations, Ellis Horwood (Dover 1997), ch. 4 and 6.
* J. C. Simo, R. L. Taylor (1991), Quasi-incompressible finite elasticity in principal
  stretches. Continuum basis and numerical algorithms, CMAME 85, 273-310.
* G. A. Holzapfel (2000), Nonlinear Solid Mechanics, Wiley, ch. 6 (principal-stretch
  formulation, spectral form of the elasticity tensor).
* Abaqus Theory Manual, sec. 4.6.1 "Hyperelastic material behavior" (Ogden form, Drucker
  stability); Abaqus Analysis User's Guide, "Hyperelastic behavior of rubberlike materials".
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numba import njit

from fingersim.errors import CaseError

VOIGT = ("11", "22", "12", "33")  # order of the stress/strain components in every kernel
N_VOIGT = 4

# Kernel status codes.
OK = 0
BAD_JACOBIAN = 1  # J <= 0 (or the in-plane determinant <= 0): the element is inverted


# ----------------------------------------------------------------------------------------------
# Parameters
# ----------------------------------------------------------------------------------------------


def _float_tuple(values, field_name: str, *, allow_empty: bool = False) -> tuple[float, ...]:
    if isinstance(values, (int, float)) and not isinstance(values, bool):
        values = (values,)
    try:
        out = tuple(float(v) for v in values)
    except (TypeError, ValueError):
        raise CaseError(field_name, values, "a list of numbers") from None
    if not out and not allow_empty:
        raise CaseError(field_name, values, "at least one value")
    for i, v in enumerate(out):
        if not math.isfinite(v):
            raise CaseError(f"{field_name}[{i}]", v, "a finite number")
    return out


@dataclass(frozen=True)
class Ogden:
    """Compressible N-term Ogden material, Abaqus form (see the module docstring).

    ``mu`` (N,) [Pa], ``alpha`` (N,) [-], ``D`` (M,) [1/Pa] with ``D[0] > 0`` and ``D[k] >= 0``
    (0 = no term). Individual ``mu_i`` may be negative; the initial shear modulus
    ``mu0 = sum mu_i`` must be > 0. Use :meth:`from_poisson`, :func:`neo_hooke` or
    :func:`mooney_rivlin` for the other usual inputs.

    ``props`` is the packed float64 array the kernels read::

        props = [N, M, mu_1..mu_N [Pa], alpha_1..alpha_N [-], 1/D_1..1/D_M [Pa]]   (2+2N+M,)
    """

    mu: tuple[float, ...]
    alpha: tuple[float, ...]
    D: tuple[float, ...]
    props: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        mu = _float_tuple(self.mu, "mu")
        alpha = _float_tuple(self.alpha, "alpha")
        d = _float_tuple(self.D, "D")
        if len(alpha) != len(mu):
            raise CaseError("alpha", self.alpha, f"one exponent per mu term ({len(mu)})")
        for i, a in enumerate(alpha):
            if a == 0.0:
                raise CaseError(f"alpha[{i}]", a, "a non-zero exponent")
        mu0 = sum(mu)
        if not mu0 > 0.0:
            raise CaseError("mu", mu, "initial shear modulus mu0 = sum(mu) must be > 0")
        if not d[0] > 0.0:
            raise CaseError(
                "D[0]", d[0],
                "D1 > 0 [1/Pa] (D1 = 0 is incompressible, which needs a mixed element; use nu < 0.5)",
            )
        for k, dk in enumerate(d[1:], start=1):
            if dk < 0.0:
                raise CaseError(f"D[{k}]", dk, "D_k >= 0 [1/Pa] (0 = no term)")
        object.__setattr__(self, "mu", mu)
        object.__setattr__(self, "alpha", alpha)
        object.__setattr__(self, "D", d)
        n, m = len(mu), len(d)
        props = np.empty(2 + 2 * n + m)
        props[0], props[1] = n, m
        props[2:2 + n] = mu
        props[2 + n:2 + 2 * n] = alpha
        props[2 + 2 * n:] = [1.0 / x if x > 0.0 else 0.0 for x in d]
        props.setflags(write=False)
        object.__setattr__(self, "props", props)

    # -- other ways in --------------------------------------------------------------------
    @classmethod
    def from_poisson(cls, mu, alpha, nu: float) -> "Ogden":
        """Ogden with ``D1 = 3 (1 - 2 nu) / (mu0 (1 + nu))`` (Abaqus), no higher D terms."""
        nu = float(nu)
        if not (-1.0 < nu < 0.5):
            raise CaseError("nu", nu, "Poisson's ratio in (-1, 0.5); 0.5 (incompressible) needs a mixed element")
        mu_t = _float_tuple(mu, "mu")
        mu0 = sum(mu_t)
        if not mu0 > 0.0:
            raise CaseError("mu", mu_t, "initial shear modulus mu0 = sum(mu) must be > 0")
        return cls(mu=mu_t, alpha=alpha, D=(3.0 * (1.0 - 2.0 * nu) / (mu0 * (1.0 + nu)),))

    # -- derived constants ----------------------------------------------------------------
    @property
    def n_terms(self) -> int:
        return len(self.mu)

    @property
    def mu0(self) -> float:
        """Initial shear modulus [Pa]."""
        return float(sum(self.mu))

    @property
    def K0(self) -> float:
        """Initial bulk modulus 2/D1 [Pa]."""
        return 2.0 / self.D[0]

    @property
    def nu0(self) -> float:
        """Initial Poisson's ratio [-]."""
        k, g = self.K0, self.mu0
        return (3.0 * k - 2.0 * g) / (2.0 * (3.0 * k + g))

    @property
    def E0(self) -> float:
        """Initial Young's modulus [Pa]."""
        k, g = self.K0, self.mu0
        return 9.0 * k * g / (3.0 * k + g)

    def scaled(self, shear_factor: float, bulk_factor: float) -> "Ogden":
        """The same law with ``mu_i * shear_factor`` and ``1/D_k * bulk_factor``."""
        d = tuple(x / bulk_factor for x in self.D)
        return Ogden(mu=tuple(m * shear_factor for m in self.mu), alpha=self.alpha, D=d)

    # -- convenience (allocating; for tests, scripts and post-processing) ----------------
    def pk2(self, F: np.ndarray):
        """``(S_iso, S_vol, D_iso, D_vol)`` at one ``F`` (3, 3): (4,), (4,), (4, 4), (4, 4) [Pa]."""
        s_iso, s_vol = np.empty(4), np.empty(4)
        d_iso, d_vol = np.empty((4, 4)), np.empty((4, 4))
        status = ogden_pk2_plane(np.ascontiguousarray(F, dtype=float), self.props, s_iso, s_vol, d_iso, d_vol)
        if status != OK:
            raise ValueError(f"J <= 0 for F = {np.asarray(F).tolist()}")
        return s_iso, s_vol, d_iso, d_vol

    def energy(self, F: np.ndarray) -> tuple[float, float]:
        """``(U_iso, U_vol)`` [Pa = J/m^3] at one ``F`` (3, 3)."""
        return ogden_energy(np.ascontiguousarray(F, dtype=float), self.props)

    def uniaxial_nominal_stress(self, stretch):
        return incompressible_nominal_stress("uniaxial", stretch, self.mu, self.alpha)

    def equibiaxial_nominal_stress(self, stretch):
        return incompressible_nominal_stress("equibiaxial", stretch, self.mu, self.alpha)

    def planar_nominal_stress(self, stretch):
        return incompressible_nominal_stress("planar", stretch, self.mu, self.alpha)


def neo_hooke(C10: float, D1: float) -> Ogden:
    """Abaqus neo-Hooke ``C10 (I1b - 3) + (J-1)^2/D1`` as Ogden N = 1, alpha = 2, mu = 2 C10."""
    return Ogden(mu=(2.0 * float(C10),), alpha=(2.0,), D=(D1,))


def mooney_rivlin(C10: float, C01: float, D1: float) -> Ogden:
    """Abaqus Mooney-Rivlin as Ogden N = 2, alpha = (2, -2), mu = (2 C10, 2 C01)."""
    return Ogden(mu=(2.0 * float(C10), 2.0 * float(C01)), alpha=(2.0, -2.0), D=(D1,))


# ----------------------------------------------------------------------------------------------
# Kernels
# ----------------------------------------------------------------------------------------------


@njit(cache=True)
def _phi(p, t):
    """(e^(p t) - 1)/(e^t - 1), smooth in t, = p at t = 0."""
    if t == 0.0:
        return p
    if abs(t) < 1e-12:
        return p * (1.0 + 0.5 * (p - 1.0) * t)
    return math.expm1(p * t) / math.expm1(t)


@njit(cache=True)
def _principal(F, props):
    """Principal quantities of the block-diagonal C.

    Returns (status, cos^2, sin^2, cos sin (of the principal angle), C1, C2, C3, tau1, tau2, tau3,
    c11, c22, c33, c12, c13, c23, delta12, Jp, kappa): isochoric Kirchhoff principal stresses tau_a and their stretch
    derivatives c_ab [Pa], the divided difference delta12 = (tau2 - tau1)/(C2 - C1) [Pa],
    and the volumetric J p and J (p + J dp/dJ) [Pa].
    """
    f11 = F[0, 0]
    f12 = F[0, 1]
    f21 = F[1, 0]
    f22 = F[1, 1]
    f33 = F[2, 2]
    j2 = f11 * f22 - f12 * f21
    jac = j2 * f33
    if not (j2 > 0.0 and f33 > 0.0):
        return (BAD_JACOBIAN, 1.0, 0.0, 0.0, 1.0, 1.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
                0.0, 0.0, 0.0, 0.0)
    a11 = f11 * f11 + f21 * f21
    a22 = f12 * f12 + f22 * f22
    a12 = f11 * f12 + f21 * f22
    half = 0.5 * (a11 - a22)
    r = math.hypot(half, a12)
    ca = 0.5 * (a11 + a22) + r          # larger in-plane eigenvalue
    cb = (j2 * j2) / ca                 # smaller one, from det C2 = j2^2 without cancellation
    cc = f33 * f33
    # the principal direction (cos t, sin t) of the larger eigenvalue, t = atan2(2 a12, a11 - a22)/2,
    # enters only through cos^2 t, sin^2 t and cos t sin t: from cos 2t = half/r, sin 2t = a12/r
    # without trigonometric calls (r = 0: equal eigenvalues, any basis, t = 0)
    if r > 0.0:
        c2t = half / r
        s2t = a12 / r
    else:
        c2t = 1.0
        s2t = 0.0
    cs2 = 0.5 * (1.0 + c2t)   # cos^2 t
    sn2 = 0.5 * (1.0 - c2t)   # sin^2 t
    csn = 0.5 * s2t           # cos t sin t

    n = int(props[0])
    m = int(props[1])
    lj = math.log(jac)
    la = math.log(ca)
    lb = math.log(cb)
    lc = math.log(cc)
    t21 = lb - la
    tau1 = 0.0
    tau2 = 0.0
    tau3 = 0.0
    c11 = 0.0
    c22 = 0.0
    c33 = 0.0
    c12 = 0.0
    c13 = 0.0
    c23 = 0.0
    d12 = 0.0
    for i in range(n):
        mu = props[2 + i]
        al = props[2 + n + i]
        e1 = math.exp(al * (0.5 * la - lj / 3.0))  # lb1^alpha
        e2 = math.exp(al * (0.5 * lb - lj / 3.0))
        e3 = math.exp(al * (0.5 * lc - lj / 3.0))
        s3 = (e1 + e2 + e3) / 3.0
        k = 2.0 * mu / al
        tau1 += k * (e1 - s3)
        tau2 += k * (e2 - s3)
        tau3 += k * (e3 - s3)
        tm = 2.0 * mu
        c11 += tm * (e1 / 3.0 + s3 / 3.0)            # e1 - 2 e1/3 + s/9*3
        c22 += tm * (e2 / 3.0 + s3 / 3.0)
        c33 += tm * (e3 / 3.0 + s3 / 3.0)
        c12 += tm * (s3 / 3.0 - (e1 + e2) / 3.0)
        c13 += tm * (s3 / 3.0 - (e1 + e3) / 3.0)
        c23 += tm * (s3 / 3.0 - (e2 + e3) / 3.0)
        d12 += k * (e1 / ca) * _phi(0.5 * al, t21)  # k lb1^alpha / C1 phi
    # volumetric
    p = 0.0
    dp = 0.0
    jm1 = jac - 1.0
    for kk in range(m):
        dinv = props[2 + 2 * n + kk]
        if dinv != 0.0:
            e = 2 * (kk + 1)
            p += e * dinv * jm1 ** (e - 1)
            dp += e * (e - 1) * dinv * jm1 ** (e - 2)
    jp = jac * p
    kap = jac * (p + jac * dp)
    return (OK, cs2, sn2, csn, ca, cb, cc, tau1, tau2, tau3, c11, c22, c33, c12, c13, c23, d12, jp, kap)


@njit(cache=True)
def _assemble(pr, s_iso, s_vol, d, w_iso, w_vol):
    """Write S_iso, S_vol (4,) and d = w_iso D_iso + w_vol D_vol (4, 4) from _principal's tuple."""
    (_, cs, sn, x, c1, c2, c3, tau1, tau2, tau3, c11, c22, c33, c12, c13, c23, d12, jp, kap) = pr
    # M_a in Voigt (11, 22, 12, 33): m1 = (c^2, s^2, cs, 0), m2 = (s^2, c^2, -cs, 0), m3 = e4
    s1 = tau1 / c1
    s2 = tau2 / c2
    s3 = tau3 / c3
    s_iso[0] = s1 * cs + s2 * sn
    s_iso[1] = s1 * sn + s2 * cs
    s_iso[2] = (s1 - s2) * x
    s_iso[3] = s3
    v1 = jp / c1
    v2 = jp / c2
    v3 = jp / c3
    s_vol[0] = v1 * cs + v2 * sn
    s_vol[1] = v1 * sn + v2 * cs
    s_vol[2] = (v1 - v2) * x
    s_vol[3] = v3
    # A_ab = w_iso (c_ab/(Ca Cb) - 2 d_ab tau_a/Ca^2) + w_vol (kap/(Ca Cb) - 2 d_ab jp/Ca^2)
    A11 = w_iso * (c11 / (c1 * c1) - 2.0 * tau1 / (c1 * c1)) + w_vol * (kap - 2.0 * jp) / (c1 * c1)
    A22 = w_iso * (c22 / (c2 * c2) - 2.0 * tau2 / (c2 * c2)) + w_vol * (kap - 2.0 * jp) / (c2 * c2)
    A33 = w_iso * (c33 / (c3 * c3) - 2.0 * tau3 / (c3 * c3)) + w_vol * (kap - 2.0 * jp) / (c3 * c3)
    A12 = (w_iso * c12 + w_vol * kap) / (c1 * c2)
    A13 = (w_iso * c13 + w_vol * kap) / (c1 * c3)
    A23 = (w_iso * c23 + w_vol * kap) / (c2 * c3)
    G = (w_iso * (c1 * d12 - tau1) - w_vol * jp) / (c1 * c2)
    # D = sum_ab A_ab m_a m_b^T + G h h^T, h = (-2cs, 2cs, c^2 - s^2, 0)
    m1_0 = cs
    m1_1 = sn
    m1_2 = x
    m2_0 = sn
    m2_1 = cs
    m2_2 = -x
    h0 = -2.0 * x
    h1 = 2.0 * x
    h2 = cs - sn
    # in-plane rows/cols (0, 1, 2) and the 33 row/col (3)
    u0 = A11 * m1_0 + A12 * m2_0
    u1 = A11 * m1_1 + A12 * m2_1
    u2 = A11 * m1_2 + A12 * m2_2
    w0 = A12 * m1_0 + A22 * m2_0
    w1 = A12 * m1_1 + A22 * m2_1
    w2 = A12 * m1_2 + A22 * m2_2
    m1 = (m1_0, m1_1, m1_2)
    m2 = (m2_0, m2_1, m2_2)
    u = (u0, u1, u2)
    w = (w0, w1, w2)
    h = (h0, h1, h2)
    for i in range(3):
        for j in range(3):
            d[i, j] = m1[i] * u[j] + m2[i] * w[j] + G * h[i] * h[j]
        d[i, 3] = A13 * m1[i] + A23 * m2[i]
        d[3, i] = d[i, 3]
    d[3, 3] = A33


@njit(cache=True)
def ogden_pk2_plane(F, props, s_iso, s_vol, d_iso, d_vol):
    """2nd Piola-Kirchhoff stress and material tangent of the Ogden law, split iso/vol.

    F:     (3, 3) deformation gradient [-], block form (F13 = F23 = F31 = F32 = 0)
    props: Ogden.props
    s_iso, s_vol: (4,) out, S = (S11, S22, S12, S33) [Pa]
    d_iso, d_vol: (4, 4) out, dS/dE with E = (E11, E22, 2 E12, E33) [Pa]
    Returns OK (0) or BAD_JACOBIAN (outputs untouched).
    """
    pr = _principal(F, props)
    if pr[0] != OK:
        return pr[0]
    _assemble(pr, s_iso, s_vol, d_iso, 1.0, 0.0)
    _assemble(pr, s_iso, s_vol, d_vol, 0.0, 1.0)
    return OK


@njit(cache=True)
def ogden_pk2_plane_weighted(F, props, w_iso, w_vol, s_iso, s_vol, d):
    """As :func:`ogden_pk2_plane`, but the tangent comes out combined: ``d = w_iso D_iso + w_vol D_vol``.

    The viscoelastic kernel uses it to get its consistent tangent without scratch arrays.
    """
    pr = _principal(F, props)
    if pr[0] != OK:
        return pr[0]
    _assemble(pr, s_iso, s_vol, d, w_iso, w_vol)
    return OK


@njit(cache=True)
def ogden_energy(F, props):
    """(U_iso, U_vol) [Pa] at F (3, 3), same block form as :func:`ogden_pk2_plane`; NaN if J <= 0."""
    pr = _principal(F, props)
    if pr[0] != OK:
        return math.nan, math.nan
    c1 = pr[4]
    c2 = pr[5]
    c3 = pr[6]
    jac = math.sqrt(c1 * c2 * c3)
    n = int(props[0])
    m = int(props[1])
    lj = math.log(jac)
    w_iso = 0.0
    for i in range(n):
        mu = props[2 + i]
        al = props[2 + n + i]
        # expm1 keeps the small-strain energy accurate (sum of e_a - 1 instead of sum e_a - 3)
        e1 = math.expm1(al * (0.5 * math.log(c1) - lj / 3.0))
        e2 = math.expm1(al * (0.5 * math.log(c2) - lj / 3.0))
        e3 = math.expm1(al * (0.5 * math.log(c3) - lj / 3.0))
        w_iso += 2.0 * mu / (al * al) * (e1 + e2 + e3)
    w_vol = 0.0
    for kk in range(m):
        w_vol += props[2 + 2 * n + kk] * (jac - 1.0) ** (2 * (kk + 1))
    return w_iso, w_vol


# ----------------------------------------------------------------------------------------------
# Closed forms for incompressible homogeneous tests, and Drucker stability
# ----------------------------------------------------------------------------------------------

MODES = ("uniaxial", "equibiaxial", "planar")


def _stretches(mode: str, stretch: np.ndarray):
    lam = np.asarray(stretch, dtype=float)
    if mode == "uniaxial":
        return lam, lam ** -0.5, lam ** -0.5
    if mode == "equibiaxial":
        return lam, lam, lam ** -2.0
    if mode == "planar":
        return lam, np.ones_like(lam), 1.0 / lam
    raise CaseError("mode", mode, f"one of {', '.join(MODES)}")


def incompressible_nominal_stress(mode: str, stretch, mu, alpha) -> np.ndarray:
    """Nominal (1st Piola) stress [Pa, the unit of mu] of the incompressible Ogden law, Abaqus form.

    ``stretch`` (n,) is l1, the stretch in the loaded direction(s); lateral stress free::

        uniaxial     l2 = l3 = l^-1/2:  P = sum 2 mu_i/alpha_i (l^(a_i-1) - l^(-a_i/2-1))
        equibiaxial  l2 = l, l3 = l^-2: P = sum 2 mu_i/alpha_i (l^(a_i-1) - l^(-2 a_i-1))
        planar       l2 = 1, l3 = 1/l:  P = sum 2 mu_i/alpha_i (l^(a_i-1) - l^(-a_i-1))

    (from sigma_1 - sigma_3 = sum 2 mu_i/alpha_i (l1^a_i - l3^a_i), P_1 = sigma_1 / l1).
    """
    l1, _, l3 = _stretches(mode, stretch)
    out = np.zeros_like(l1)
    for m, a in zip(np.atleast_1d(mu), np.atleast_1d(alpha)):
        out += 2.0 * m / a * (l1 ** a - l3 ** a) / l1
    return out


def uniaxial_nominal_stress(stretch, mu, alpha) -> np.ndarray:
    return incompressible_nominal_stress("uniaxial", stretch, mu, alpha)


def equibiaxial_nominal_stress(stretch, mu, alpha) -> np.ndarray:
    return incompressible_nominal_stress("equibiaxial", stretch, mu, alpha)


def planar_nominal_stress(stretch, mu, alpha) -> np.ndarray:
    return incompressible_nominal_stress("planar", stretch, mu, alpha)


@dataclass(frozen=True)
class DruckerFailure:
    """First nominal strain of a mode at which the Drucker condition fails."""

    mode: str              # "uniaxial tension", "planar compression", ...
    nominal_strain: float  # [-], l1 - 1: the first failing grid point, going out from 0


@dataclass(frozen=True)
class DruckerResult:
    stable: bool
    failures: tuple[DruckerFailure, ...]
    strain_range: tuple[float, float]

    def __str__(self) -> str:
        if self.stable:
            lo, hi = self.strain_range
            return f"stable for nominal strains {lo:g}..{hi:g} in uniaxial, equibiaxial and planar modes"
        return "; ".join(f"{f.mode}: unstable from nominal strain {f.nominal_strain:+.4g}" for f in self.failures)


def drucker_matrix(l1, l2, l3, mu, alpha):
    """Abaqus' incompressible Drucker tangent at principal stretches (arrays, broadcast).

    With sigma_a = sum 2 mu_i/alpha_i la^a_i - p, eliminating d eps_3 = -d eps_1 - d eps_2 and
    taking d(sigma_a - sigma_3) = D_ab d eps_b (a, b = 1, 2, log strains)::

        D11 = sum 2 mu_i (l1^a + l3^a),  D22 = sum 2 mu_i (l2^a + l3^a),  D12 = D21 = sum 2 mu_i l3^a

    ``d sigma : d eps > 0`` for every ``d eps`` iff ``D11 + D22 > 0`` and ``det D > 0``.
    Returns (D11, D22, D12).
    """
    d11 = 0.0
    d22 = 0.0
    d12 = 0.0
    for m, a in zip(np.atleast_1d(mu), np.atleast_1d(alpha)):
        t3 = 2.0 * m * np.asarray(l3, dtype=float) ** a
        d11 = d11 + 2.0 * m * np.asarray(l1, dtype=float) ** a + t3
        d22 = d22 + 2.0 * m * np.asarray(l2, dtype=float) ** a + t3
        d12 = d12 + t3
    return d11, d22, d12


def _principal_moduli(la, mu, alpha):
    """Pa = sum_i 2 mu_i la^alpha_i [Pa] (array over the stretches la)."""
    out = 0.0
    for m, a in zip(np.atleast_1d(mu), np.atleast_1d(alpha)):
        out = out + 2.0 * m * np.asarray(la, dtype=float) ** a
    return out


def drucker_stability(mu, alpha, strain_range: tuple[float, float] = (-0.9, 9.0),
                      n_points: int = 2000) -> DruckerResult:
    """Abaqus' Drucker stability check of an Ogden set (incompressible form).

    Checks ``D11 + D22 > 0`` and ``D11 D22 - D12^2 > 0`` (:func:`drucker_matrix`; the determinant
    is evaluated as ``P1 P2 + P1 P3 + P2 P3``, ``Pa = sum 2 mu_i la^alpha_i``) in uniaxial,
    equibiaxial and planar deformation, each in tension (nominal strain 0 .. strain_range[1])
    and compression (0 .. strain_range[0]). The default -0.9..9 (stretches 0.1..10) is the range we take
    for Abaqus' material evaluation (Abaqus Analysis User's Guide, "Hyperelastic behavior of
    rubberlike materials"; not checked against the manual here). ``n_points`` grid
    points per branch, log-spaced in stretch. Reports, per failing branch, the first failing
    nominal strain going out from 0. This is the incompressible form of the check: the
    volumetric terms (D_k) do not enter.
    """
    lo, hi = float(strain_range[0]), float(strain_range[1])
    if not (-1.0 < lo < 0.0 < hi):
        raise CaseError("strain_range", strain_range, "(compression < 0, tension > 0), compression > -1")
    failures = []
    for mode in MODES:
        for branch, eps_end in (("tension", hi), ("compression", lo)):
            lam = np.exp(np.linspace(0.0, math.log1p(eps_end), n_points)[1:])
            l1, l2, l3 = _stretches(mode, lam)
            # D11 = P1 + P3, D22 = P2 + P3, D12 = P3 with Pa = sum 2 mu_i la^alpha_i, so
            # det D = P1 P2 + P1 P3 + P2 P3: the same number without the cancellation of
            # D11 D22 - D12^2 (at large |alpha| and stretch P3 >> P1, P2 and the difference of
            # two ~P3^2 terms loses every digit)
            p1, p2, p3 = (_principal_moduli(x, mu, alpha) for x in (l1, l2, l3))
            bad = ~((p1 + p2 + 2.0 * p3 > 0.0) & (p1 * p2 + p1 * p3 + p2 * p3 > 0.0))
            if np.any(bad):
                first = int(np.argmax(bad))
                failures.append(DruckerFailure(f"{mode} {branch}", float(lam[first] - 1.0)))
    return DruckerResult(stable=not failures, failures=tuple(failures), strain_range=(lo, hi))

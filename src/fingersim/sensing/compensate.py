r"""The causal compensation of a viscoelastic skin's delay on an embedded strain sensor.

Model
-----
The skin above (and around) the sensor is taken as the 1D Prony solid of the shipped materials
(Abaqus conventions, see :mod:`fingersim.materials.viscoelastic`)::

    E(t) = E0 (1 - sum_i g_i (1 - exp(-t/tau_i))),     E_inf = E0 (1 - sum_i g_i)

with E0 the instantaneous modulus. Under a stress history sigma(t) the sensor reads the creep
strain eps(t) (delayed: it keeps growing during a hold and recovers slowly after release); the
stress is the relaxation convolution ``sigma(t) = int_0^t E(t - s) d eps(s)``. The filter estimates,
sample by sample and causally, the *undelayed* signal: the strain a purely elastic skin with the
long-term modulus would show,

    eps_e(t) = sigma(t) / E_inf,

times a static gain (1 by default; :func:`calibrate` fits the gain that maps it to the surface load
from a calibration run). E0 cancels: the filter needs only the ratios g_i and the times tau_i
(the isochoric ratios g_i: the shipped materials have k_i = 0, and a nearly incompressible skin
strains isochorically; k_i is not used).

The filter (exact for piecewise-linear strain)
----------------------------------------------
With ``x = eps`` sampled at t_n = n dt, each Prony term carries ``Q_i`` (the relaxed part of
``sigma / E0``), updated by the FE's own recursion (:func:`fingersim.materials.viscoelastic.prony_weights`)::

    Q_i(n+1) = E_i Q_i(n) + g_i (a_i x(n+1) + b_i x(n))
    E_i = exp(-dt/tau_i),  a_i = 1 - (1 - E_i)/x_i,  b_i = (1 - E_i)/x_i - E_i,  x_i = dt/tau_i
    u(n)     = gain (x(n) - sum_i Q_i(n)) / (1 - sum_i g_i)          (= gain sigma / E_inf)

It is the exact convolution when eps is linear over each sample interval (to round-off), and
second-order accurate in dt otherwise. The history starts at rest: a non-zero first sample is a
jump at t = 0 (Q_i(0) = 0).

The forward model (:func:`creep`) inverts the same recursion step by step: the update is linear
and explicit in x(n+1), so ``x(n+1) = (u(n+1) (1 - sum g)/gain + sum_i [E_i Q_i(n) + g_i b_i x(n)])
/ (1 - sum_i g_i a_i)``; the round trip creep -> compensate returns its input to round-off.

Noise
-----
The filter's high-frequency gain is E0 / E_inf = 1 / (1 - sum g_i) (:func:`high_frequency_gain`,
times the gain): a jump passes at once, multiplied by that factor, and white noise is amplified by
at most about it. The discrete filter's exact white-noise gain, ``sqrt(sum_k h_k^2)`` over its
impulse response h_k, is :func:`noise_gain` (a discrete Lyapunov sum, exact to round-off). The
optional regularisation is a first-order low-pass on the output, time constant ``tau_r`` (0:
none), discretised exactly for an input linear over each sample interval (the same weights at
dt/tau_r): ``z(n+1) = E_r z(n) + a_r u(n+1) + b_r u(n)``. It lowers the noise gain and delays the
output by tau_r (exactly tau_r on a ramp, once its transient has died out); it starts at its first
input.

Cost
----
:meth:`Compensator.run` is one numba loop (a few ns per sample for three Prony terms);
:meth:`Compensator.step` is a Python call of the compiled step: 0.4-0.5 us per sample measured on the
2-core machine, some 40 times ``run``, which is Python's call overhead, not the filter. From numba code call :func:`compensate_step` directly with
the compensator's arrays (``weights``, ``lowpass``, ``state``).
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

import fingersim._jit  # noqa: F401  (numba cache keyed on the kernels' sources; before any @njit)
from numba import njit

from fingersim.errors import CaseError
from fingersim.materials.hyperelastic import Ogden
from fingersim.materials.library import load_material
from fingersim.materials.viscoelastic import Prony, prony_weight_table, prony_weights

__all__ = ["Compensator", "calibrate", "compensate_step", "creep", "high_frequency_gain", "impulse_response",
           "noise_gain", "prony_ratios"]


# ----------------------------------------------------------------------------------------------
# the material's ratios
# ----------------------------------------------------------------------------------------------

def prony_ratios(material) -> tuple[np.ndarray, np.ndarray]:
    """``(g, tau)`` arrays of a material: a :class:`Prony` law, a library name or material file,
    Prony terms as an (n, 3) array of rows (g_i, k_i, tau_i) (``Prony.terms``) or (n, 2) rows
    (g_i, tau_i), or a pair ``(g, tau)`` of sequences. An elastic material is a
    :class:`CaseError` on ``material``."""
    if isinstance(material, (str, Path)):
        name = str(material)
        law = load_material(material)
        if not isinstance(law, Prony):
            raise CaseError("material", name, f"a material with a Prony series (viscoelastic); {name} is elastic")
        return _checked(law.g, law.tau)
    if isinstance(material, Prony):
        return _checked(material.g, material.tau)
    if isinstance(material, Ogden):
        raise CaseError("material", "Ogden", "a material with a Prony series (viscoelastic); Ogden is elastic")
    if isinstance(material, tuple) and len(material) == 2:
        return _checked(material[0], material[1])
    try:
        terms = np.asarray(material, dtype=float)
    except (TypeError, ValueError):
        terms = None
    if terms is None or terms.ndim != 2 or terms.shape[1] not in (2, 3):
        raise CaseError("material", type(material).__name__, "a Prony material, its name, an (n, 3) array of "
                        "(g, k, tau) rows, an (n, 2) array of (g, tau) rows, or a pair (g, tau)")
    return _checked(terms[:, 0], terms[:, -1])


def _checked(g, tau) -> tuple[np.ndarray, np.ndarray]:
    g = np.array(g, dtype=float).ravel()
    tau = np.array(tau, dtype=float).ravel()
    if g.size == 0:
        raise CaseError("g", [], "at least one Prony term")
    if tau.size != g.size:
        raise CaseError("tau", tau.tolist(), f"one relaxation time per g term ({g.size})")
    for i, v in enumerate(g):
        if not (math.isfinite(v) and v >= 0.0):
            raise CaseError(f"g[{i}]", float(v), "g_i >= 0, finite")
    if not g.sum() < 1.0:
        raise CaseError("g", g.tolist(), "sum of g_i < 1 (the long-term modulus must stay > 0)")
    for i, v in enumerate(tau):
        if not (math.isfinite(v) and v > 0.0):
            raise CaseError(f"tau[{i}]", float(v), "relaxation time > 0 [s], finite")
    return g, tau


def _positive(value, field: str, allowed: str, zero: bool = False) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise CaseError(field, value, allowed) from None
    if not math.isfinite(v) or v < 0.0 or (v == 0.0 and not zero):
        raise CaseError(field, value, allowed)
    return v


def _lowpass(dt: float, tau_r: float) -> np.ndarray:
    """(E_r, a_r, b_r) of the output's low-pass; (0, 1, 0) (a pass-through) for tau_r = 0."""
    if tau_r == 0.0:
        return np.array([0.0, 1.0, 0.0])
    return np.array(prony_weights(dt / tau_r))


# ----------------------------------------------------------------------------------------------
# the kernels
# ----------------------------------------------------------------------------------------------
# state (n + 4,): Q_0 .. Q_{n-1}, x(n), u(n), z(n), started (0.0 at rest, 1.0 after a sample)

@njit(cache=True)
def compensate_step(x, g, w, c, r, state):
    """One sample: the compensated (and low-passed) output for strain sample ``x``.

    g (n,) ratios, w (n, 3) the weights (E_i, a_i, b_i) at dt, c = gain / (1 - sum g),
    r (3,) the low-pass weights, state (n + 4,) updated in place."""
    n = g.shape[0]
    s = 0.0
    if state[n + 3] == 0.0:  # the first sample: a jump from rest, nothing relaxed yet
        for i in range(n):
            state[i] = 0.0
        u = c * x
        z = u  # the low-pass starts at its first input
        state[n + 3] = 1.0
    else:
        xp = state[n]
        for i in range(n):
            q = w[i, 0] * state[i] + g[i] * (w[i, 1] * x + w[i, 2] * xp)
            state[i] = q
            s += q
        u = c * (x - s)
        z = r[0] * state[n + 2] + r[1] * u + r[2] * state[n + 1]
    state[n] = x
    state[n + 1] = u
    state[n + 2] = z
    return z


@njit(cache=True)
def compensate_kernel(x, g, w, c, r, state, out):
    for k in range(x.shape[0]):
        out[k] = compensate_step(x[k], g, w, c, r, state)


@njit(cache=True)
def creep_kernel(u, g, w, c, out):
    """The strain whose compensated signal (no low-pass) is ``u``, from rest."""
    n = g.shape[0]
    q = np.zeros(n)
    ga = 0.0
    for i in range(n):
        ga += g[i] * w[i, 1]
    xp = 0.0
    for k in range(u.shape[0]):
        if k == 0:
            x = u[0] / c
        else:
            rhs = u[k] / c
            for i in range(n):
                rhs += w[i, 0] * q[i] + g[i] * w[i, 2] * xp
            x = rhs / (1.0 - ga)
            for i in range(n):
                q[i] = w[i, 0] * q[i] + g[i] * (w[i, 1] * x + w[i, 2] * xp)
        out[k] = x
        xp = x


# ----------------------------------------------------------------------------------------------
# the streaming filter
# ----------------------------------------------------------------------------------------------

class Compensator:
    """The causal compensation filter for one sensor: ``step(sample)`` or ``run(samples)``.

    ``material``: see :func:`prony_ratios`; ``dt`` [s] the sampling step (> 0); ``gain`` the static
    gain (default 1: the output is the long-term elastic strain; :func:`calibrate` gives the gain to
    a load); ``tau_r`` [s] the output low-pass's time constant (>= 0, 0: none). Both calls continue
    from the state the previous ones left; :meth:`reset` returns to rest."""

    def __init__(self, material, dt: float, gain: float = 1.0, tau_r: float = 0.0):
        self.g, self.tau = prony_ratios(material)
        self.dt = _positive(dt, "dt", "a sampling step > 0 [s], finite")
        gv = float(gain) if isinstance(gain, (int, float)) and not isinstance(gain, bool) else math.nan
        if not math.isfinite(gv) or gv == 0.0:
            raise CaseError("gain", gain, "a finite, non-zero number")
        self.gain = gv
        self.tau_r = _positive(tau_r, "tau_r", "a time constant >= 0 [s] (0: no low-pass), finite", zero=True)
        terms = np.zeros((self.g.size, 3))
        terms[:, 0] = self.g
        terms[:, 2] = self.tau
        self.weights = prony_weight_table(self.dt, terms)
        self.c = self.gain / (1.0 - float(self.g.sum()))
        self.lowpass = _lowpass(self.dt, self.tau_r)
        self.state = np.zeros(self.g.size + 4)

    def reset(self) -> None:
        self.state[:] = 0.0

    def step(self, sample: float) -> float:
        """The output for one more sample (0.4-0.5 us, measured: Python's call overhead, not the filter)."""
        return compensate_step(float(sample), self.g, self.weights, self.c, self.lowpass, self.state)

    def run(self, samples) -> np.ndarray:
        """The outputs for an array of samples (a compiled loop, a few ns per sample)."""
        x = np.ascontiguousarray(samples, dtype=float)
        if x.ndim != 1:
            raise CaseError("samples", f"an array of shape {x.shape}", "a 1D array of samples")
        out = np.empty_like(x)
        compensate_kernel(x, self.g, self.weights, self.c, self.lowpass, self.state, out)
        return out

    @property
    def high_frequency_gain(self) -> float:
        return high_frequency_gain((self.g, self.tau), self.gain)

    @property
    def noise_gain(self) -> float:
        return noise_gain((self.g, self.tau), self.dt, self.gain, self.tau_r)


def creep(material, dt: float, signal, gain: float = 1.0) -> np.ndarray:
    """The forward model: the delayed strain the sensor reads, from rest, when the undelayed signal
    (long-term elastic strain sigma / E_inf, times ``gain``) is ``signal`` sampled at ``dt``. The
    exact inverse of the filter without low-pass."""
    comp = Compensator(material, dt, gain)
    u = np.ascontiguousarray(signal, dtype=float)
    out = np.empty_like(u)
    creep_kernel(u, comp.g, comp.weights, comp.c, out)
    return out


def high_frequency_gain(material, gain: float = 1.0) -> float:
    """E0 / E_inf = 1 / (1 - sum g_i), times ``gain``: the filter's gain on a jump, and about the
    most it amplifies white noise by (without low-pass)."""
    g, _ = prony_ratios(material)
    return abs(float(gain)) / (1.0 - float(g.sum()))


def _state_space(comp: Compensator) -> tuple[np.ndarray, np.ndarray]:
    """(A, B) of the filter as s(n+1) = A s(n) + B x(n+1), s = (Q_1..Q_n, x, z), output z."""
    g, w, c = comp.g, comp.weights, comp.c
    er, ar, br = comp.lowpass
    n = g.size
    A = np.zeros((n + 2, n + 2))
    B = np.zeros(n + 2)
    for i in range(n):
        A[i, i] = w[i, 0]
        A[i, n] = g[i] * w[i, 2]
        B[i] = g[i] * w[i, 1]
    B[n] = 1.0
    # z' = E_r z + a_r u' + b_r u, u' = c (x' - sum Q'), u = c (x - sum Q)
    A[n + 1, :n] = -ar * c * w[:, 0] - br * c
    A[n + 1, n] = -ar * c * float((g * w[:, 2]).sum()) + br * c
    A[n + 1, n + 1] = er
    B[n + 1] = ar * c * (1.0 - float((g * w[:, 1]).sum()))
    return A, B


def noise_gain(material, dt: float, gain: float = 1.0, tau_r: float = 0.0) -> float:
    """The discrete filter's exact white-noise gain sqrt(sum_k h_k^2) (output std / input std for
    white noise in steady state), h_k its impulse response: the discrete Lyapunov sum
    P = sum_k A^k B B^T A^kT by doubling, exact to round-off."""
    A, B = _state_space(Compensator(material, dt, gain, tau_r))
    P = np.outer(B, B)
    Ak = A.copy()
    for _ in range(80):
        P = P + Ak @ P @ Ak.T
        Ak = Ak @ Ak
        if np.abs(Ak).max() < 1e-12:  # the rest of the sum is below round-off
            break
    return math.sqrt(P[-1, -1])


def impulse_response(material, dt: float, n: int, gain: float = 1.0, tau_r: float = 0.0) -> np.ndarray:
    """The first ``n`` coefficients h_k of the filter's impulse response (of its steady recursion:
    a unit sample at k = 0 after a zero history)."""
    comp = Compensator(material, dt, gain, tau_r)
    comp.state[-1] = 1.0  # a zero history behind: the recursion, not the start-from-rest jump
    x = np.zeros(int(n))
    x[0] = 1.0
    return comp.run(x)


def calibrate(load, signal) -> float:
    """The static gain, by least squares, that maps the compensated signal to the load:
    ``argmin_G sum (load - G signal)^2 = sum(load signal) / sum(signal^2)``.

    Give a steady-state segment of a calibration run (an FE run of the same skin and sensor): the
    samples of a hold long after the ramp (several of the longest tau_i), ``load`` the surface load
    there (e.g. the plate's reaction RF2_plate [N]) and ``signal`` the output of a
    :class:`Compensator` with gain 1 on the sensor's strain. Then ``Compensator(..., gain=G)``
    estimates the load from the strain (in the load's unit)."""
    p = np.asarray(load, dtype=float).ravel()
    s = np.asarray(signal, dtype=float).ravel()
    if p.size != s.size or p.size == 0:
        raise CaseError("load", f"{p.size} samples", f"as many samples as the signal ({s.size}), at least one")
    if not (np.isfinite(p).all() and np.isfinite(s).all()):
        raise CaseError("signal", "non-finite samples", "finite load and signal samples")
    ss = float(s @ s)
    if ss == 0.0:
        raise CaseError("signal", "all zero", "a non-zero signal over the calibration segment")
    return float(p @ s) / ss

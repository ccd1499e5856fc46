r"""Coulomb contact at a point as a semi-smooth equation: the local law the FE Newton solves.

Each contact point of the skin (a surface node, with its weighted gap and weighted tangential slip
over the increment) carries two multipliers: the normal force ``lam_N`` [N] (>= 0, compressive,
pushing the skin out along the object's outward normal n) and the tangential force ``lam_T`` [N]
(along the object's tangent t). With the gap ``g_N`` [m] (> 0 open) and the slip of the skin
relative to the object over the increment ``u_T`` [m] (along t), Signorini and Coulomb read::

    g_N >= 0,   lam_N >= 0,   g_N lam_N = 0
    |lam_T| <= mu lam_N;   |lam_T| < mu lam_N  =>  u_T = 0   (stick)
                           u_T != 0  =>  lam_T = -mu lam_N u_T / |u_T|   (slip: friction opposes it)

They are the zeros of the complementarity functions of Alart & Curnier (1991), in the primal-dual
active-set form of Hueber, Stadler & Wohlmuth (2008), with the augmented multipliers
``lam_N* = lam_N - c_N g_N`` and ``lam_T* = lam_T - c_T u_T`` (``c_N``, ``c_T`` > 0 [N/m])::

    C_N = lam_N - max(0, lam_N*)
    C_T = max(mu max(0, lam_N*), |lam_T*|) lam_T - mu max(0, lam_N*) lam_T*

Each point is in one of three states (Abaqus' CSTATUS), and on each the functions are smooth;
scaled by the positive factor of their state they are (2D: t is one direction, s = sign lam_T*)::

    open   lam_N* <= 0:                        C_N = lam_N,        C_T = lam_T
    stick  lam_N* > 0, |lam_T*| < mu lam_N*:   C_N = c_N g_N,      C_T = c_T u_T
    slip   lam_N* > 0, |lam_T*| >= mu lam_N*:  C_N = c_N g_N,      C_T = lam_T - mu(lam_N) lam_N s

the branches a semi-smooth (generalised) Newton method linearises: quadratic convergence once the
states are settled. The zeros do not depend on ``c_N``, ``c_T``: they only weigh the two parts of
the residual and steer which state a point is tried in, so the answer is exact, not a penalty
approximation.

The coefficient may depend on the contact pressure, as skin friction is usually reported:
``mu = mu0 (p / p0)^(n - 1)`` with ``p = lam_N / w`` (``w`` [m^2] the point's contact area), so the
friction force is ``mu lam_N = mu0 p0^(1 - n) w^(1 - n) lam_N^n`` and its derivative with respect
to ``lam_N`` is ``n mu`` (``n = 1``: constant mu).

A point whose state flips back and forth between Newton iterations (chattering) is found by
:func:`flips`; what to do then is the Newton iteration's (``engine/fe/newton.py``).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

OPEN, STICK, SLIP = 0, 1, 2  # CSTATUS
STATE_NAMES = ("open", "stick", "slip")


@dataclass(frozen=True)
class Friction:
    """Coulomb's law of one indenter: ``mu = mu0 (p / p0)^(n - 1)``; ``n = 1``: constant ``mu0``."""

    mu0: float  # [-]
    n: float = 1.0  # [-] pressure exponent (1: constant mu)
    p0: float = 1.0  # [Pa] reference pressure (used only when n != 1)

    def __post_init__(self):
        if not (np.isfinite(self.mu0) and self.mu0 >= 0.0):
            raise ValueError(f"mu0 = {self.mu0!r}: a finite number >= 0")
        if not (np.isfinite(self.n) and self.n > 0.0):
            raise ValueError(f"n = {self.n!r}: a finite number > 0")
        if not (np.isfinite(self.p0) and self.p0 > 0.0):
            raise ValueError(f"p0 = {self.p0!r} Pa: a finite number > 0")

    def mu(self, lam_N: np.ndarray, area: np.ndarray) -> np.ndarray:
        """(m,) [-] the coefficient at the normal forces ``lam_N`` (m,) [N] on ``area`` (m,) [m^2]."""
        lam_N = np.asarray(lam_N, dtype=float)
        if self.n == 1.0:
            return np.full(lam_N.shape, self.mu0)
        p = np.maximum(lam_N, 0.0) / np.asarray(area, dtype=float)
        ratio = np.where(p > 0.0, p / self.p0, 1.0)  # mu at zero pressure never enters: the point is open
        return self.mu0 * ratio ** (self.n - 1.0)


def states(g_N, u_T, lam_N, lam_T, mu, c_N, c_T):
    """(m,) int8 CSTATUS of each point at the given gaps (m,) [m], slips (m,) [m], forces (m,) [N]
    and coefficients ``mu`` (m,) [-]; ``c_N``, ``c_T`` [N/m] the augmentation."""
    ln = lam_N - c_N * g_N
    lt = lam_T - c_T * u_T
    out = np.full(np.shape(ln), OPEN, dtype=np.int8)
    closed = ln > 0.0
    out[closed & (np.abs(lt) < mu * ln)] = STICK
    out[closed & ~(np.abs(lt) < mu * ln)] = SLIP
    return out


@dataclass(frozen=True)
class Linearised:
    """The complementarity functions of each point, scaled by state, and their derivatives (the
    semi-smooth Newton's generalised Jacobian): ``C (m, 2)`` = (C_N, C_T) and, for each of them,
    its derivatives with respect to (g_N, u_T, lam_N, lam_T): ``dC (m, 2, 4)``."""

    state: np.ndarray  # (m,) int8 CSTATUS
    C: np.ndarray  # (m, 2) [N]: c_N g_N is a force, lam_N too
    dC: np.ndarray  # (m, 2, 4): [[dC_N/dg_N, dC_N/du_T, dC_N/dlam_N, dC_N/dlam_T], [dC_T/...]]


def linearise(g_N, u_T, lam_N, lam_T, friction: Friction, area, c_N: float, c_T: float,
              state: np.ndarray | None = None) -> Linearised:
    """The scaled complementarity functions and their generalised Jacobian at the current point.

    ``g_N`` (m,) [m] weighted gaps, ``u_T`` (m,) [m] weighted slips over the increment, ``lam_N``,
    ``lam_T`` (m,) [N], ``area`` (m,) [m^2] each point's contact area (for the pressure of a
    pressure-dependent coefficient), ``c_N``, ``c_T`` [N/m]. ``state``: the states to linearise in
    (default: those of the current point, :func:`states`)."""
    g_N, u_T, lam_N, lam_T = (np.asarray(a, dtype=float) for a in (g_N, u_T, lam_N, lam_T))
    ln = lam_N - c_N * g_N
    lt = lam_T - c_T * u_T
    mu_hat = friction.mu(np.maximum(ln, 0.0), area)
    st = states(g_N, u_T, lam_N, lam_T, mu_hat, c_N, c_T) if state is None else np.asarray(state, dtype=np.int8)
    m = len(st)
    C = np.zeros((m, 2))
    dC = np.zeros((m, 2, 4))
    o, k, s = st == OPEN, st == STICK, st == SLIP
    # open: the forces vanish
    C[o, 0], C[o, 1] = lam_N[o], lam_T[o]
    dC[o, 0, 2] = 1.0
    dC[o, 1, 3] = 1.0
    # closed: the weighted gap vanishes
    closed = k | s
    C[closed, 0] = c_N * g_N[closed]
    dC[closed, 0, 0] = c_N
    # stick: the slip vanishes
    C[k, 1] = c_T * u_T[k]
    dC[k, 1, 1] = c_T
    # slip: the friction force is on the cone's edge, opposing the slip (along lam_T*)
    sign = np.where(lt >= 0.0, 1.0, -1.0)
    # lam_N* > 0 in a slip state of its own; a state imposed by the caller (held against
    # chattering) may have lam_N* <= 0: the branch's own smooth function, unclamped, keeps the
    # Jacobian consistent there
    lns = ln[s]
    C[s, 1] = lam_T[s] - mu_hat[s] * lns * sign[s]
    slope = friction.n * mu_hat[s]  # d(mu lam_N*)/d lam_N*
    dC[s, 1, 3] = 1.0
    dC[s, 1, 2] = -slope * sign[s]
    dC[s, 1, 0] = slope * c_N * sign[s]
    return Linearised(st, C, dC)


def flips(history: list[np.ndarray], window: int = 4) -> np.ndarray:
    """Indices of the points whose state changed at least twice over the last ``window`` Newton
    iterations (``history``: the states (m,) of each iteration, oldest first): chattering."""
    if len(history) < 3:
        return np.zeros(0, dtype=np.int64)
    h = np.array(history[-(window + 1):])
    changes = (h[1:] != h[:-1]).sum(axis=0)
    return np.flatnonzero(changes >= 2)

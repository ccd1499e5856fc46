r"""Where an increment starts: the rate predictor and the predicted contact zone.

Only the starting point of Newton changes (the exit test does not), so the answers stay those
of starting every increment from the converged state; what changes is how many iterations and
active sets it takes.

Rate predictor (within one segment of the amplitude and one control mode)::

    u0 = u_n + (dt / dt_n) (u_n - u_n-1),    d0 = d_n + (dt / dt_n) (d_n - d_n-1)

its penetrating nodes held (by Newton), and the nodes held in both earlier states whose
extrapolated reaction ``lam_n + (dt / dt_n)(lam_n - lam_n-1)`` turns to tension released (the
contact edge recedes by several nodes per increment on unloading).

Contact zone under a changing plate force: the half-width of a smooth contact grows as a power
of the load, ``a ~ F^beta`` (beta = 1/2 for 2D Hertz), so the edge is extrapolated with the
exponent of the last two increments (clipped to [0.2, 1]; 1/2 without them) and the nodes
within it start held.
"""
from __future__ import annotations

import math

import numpy as np

from fingersim.engine.fe.state import FEState
from fingersim.model.fe.model import FEModel


def predict(model: FEModel, dist: np.ndarray, state: FEState, prev: FEState | None, prev_dt: float,
            t_new: float, dt: float, lam_n: np.ndarray, lam_prev: np.ndarray | None):
    """(u0, d0, active0) for the increment from ``state`` to ``t_new`` (each None: start from
    the state). ``prev``: the converged state before ``state`` and ``prev_dt`` [s] the increment
    between them; ``lam_n``, ``lam_prev`` (m,) [N]: the contact reactions of ``state`` and
    ``prev``; ``dist`` (m,) [m]: the candidates' distances from the apex."""
    u0 = d0 = active0 = None
    same_mode = model.mode(t_new) == model.mode(state.t)
    if prev is not None and model.segment(t_new) == model.segment(state.t) and same_mode:
        rate = dt / prev_dt
        u0 = state.u + rate * (state.u - prev.u)
        d0 = state.d + rate * (state.d - prev.d)
        if lam_prev is not None:
            both = state.active & prev.active
            lam_x = lam_n + rate * (lam_n - lam_prev)
            a0 = state.active & ~(both & (lam_x < 0.0))
            active0 = a0 if a0.any() else None
    if same_mode:
        grown = predicted_contact(dist, model, state, prev, t_new)
        if grown is not None:
            active0 = grown
    return u0, d0, active0


def predicted_contact(dist: np.ndarray, model: FEModel, state: FEState, prev: FEState | None,
                      t_new: float) -> np.ndarray | None:
    """(m,) bool: the contact zone predicted at ``t_new`` under a changing plate force, or None.

    The nodes within the edge extrapolated by ``a ~ F^beta`` (module docstring; ``dist`` (m,)
    [m]: their distance from the apex) start the increment held. Only the starting set
    changes: the active set is still settled by the exact test at convergence. None under
    displacement control, at a hold, and at and after the release.
    """
    if model.control != "force" or int(state.active.sum()) < 3:
        return None
    f_n, f_new = model.plate_target(state.t), model.plate_target(t_new)
    if not (f_n > 0.0 and f_new > 0.0) or abs(f_new / f_n - 1.0) < 1e-6:
        return None
    a_n = float(dist[state.active].max())
    beta = 0.5
    if prev is not None and int(prev.active.sum()) >= 3 and model.segment(prev.t) == model.segment(state.t):
        f_p = model.plate_target(prev.t)
        a_p = float(dist[prev.active].max())
        if f_p > 0.0 and a_p > 0.0 and abs(math.log(f_n / f_p)) > 1e-6:
            beta = float(np.clip(math.log(a_n / a_p) / math.log(f_n / f_p), 0.2, 1.0))
    a_pred = a_n * (f_new / f_n) ** beta
    return dist <= a_pred * (1.0 + 1e-9)

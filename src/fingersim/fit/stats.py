r"""Fit statistics shared by the material and lumped fits.

Confidence intervals from the Jacobian (the linearised least-squares model; e.g. Seber & Wild
2003, *Nonlinear Regression*, ch. 5; Bates & Watts 1988, ch. 2): with the weighted residuals
``r`` (n,) at the optimum, their Jacobian ``J`` (n, p) with respect to the parameters and
``dof = n - p``::

    s^2 = r.r / dof,     Cov = s^2 (J^T J)^-1,     CI_95 = theta +- t_{0.975, dof} sqrt(diag Cov)

``(J^T J)^-1`` is taken through the SVD of ``J``; a parameter that loads on a singular direction
(relative singular value below ``1e-10``) is not identified by the data and gets an infinite
standard error. A parameter on a bound of the fit is flagged: its interval is not meaningful.

Fit quality of one test, on the measured quantity ``y`` and the model ``m``::

    RMS = sqrt(mean((m - y)^2)),     R^2 = 1 - sum (m - y)^2 / sum (y - mean y)^2,
    relative RMS = sqrt(mean(((m - y) / y)^2))   (points with |y| < 1 % of max |y| left out)
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import stats as _st

SINGULAR = 1e-10


@dataclass(frozen=True)
class Intervals:
    """Standard errors and 95 % intervals of a least-squares fit (parameters in their units)."""

    value: np.ndarray  # (p,)
    stderr: np.ndarray  # (p,) (inf: not identified)
    low: np.ndarray  # (p,) 95 % interval
    high: np.ndarray  # (p,)
    cov: np.ndarray  # (p, p)
    s2: float  # residual variance estimate [-] (weighted residuals)
    dof: int
    t975: float
    condition: float  # of J (inf if singular)

    def half_width(self, level: float = 0.95) -> np.ndarray:
        """Half-width of the ``level`` interval (the same Student-t model)."""
        q = float(_st.t.ppf(0.5 + level / 2.0, self.dof))
        return q * self.stderr


def intervals(theta: np.ndarray, r: np.ndarray, J: np.ndarray, nuisance: int = 0) -> Intervals:
    """Jacobian confidence intervals (see the module docstring). ``J`` is d r / d theta;
    ``nuisance``: linear parameters already eliminated from ``r`` (they cost degrees of freedom)."""
    n, p = J.shape
    dof = n - p - nuisance
    if dof < 1:
        raise ValueError(f"{n} residuals for {p} parameters: no degrees of freedom left")
    s2 = float(r @ r) / dof
    # column scaling so that the SVD's threshold is about the data, not the units
    col = np.sqrt((J * J).sum(0))
    col[col == 0] = 1.0
    Js = J / col
    _, sv, vt = np.linalg.svd(Js, full_matrices=False)
    smax = float(sv[0]) if sv.size else 0.0
    good = sv > SINGULAR * smax
    inv = np.where(good, 1.0 / np.where(good, sv, 1.0) ** 2, 0.0)
    cov_s = (vt.T * inv) @ vt
    cov = s2 * cov_s / np.outer(col, col)
    stderr = np.sqrt(np.maximum(np.diag(cov), 0.0))
    if not good.all():
        null = vt[~good]  # (k, p) rows: singular directions
        loads = (null ** 2).sum(0)
        stderr = np.where(loads > 1e-6, np.inf, stderr)
    t975 = float(_st.t.ppf(0.975, dof))
    cond = float(smax / sv[-1]) if sv.size and sv[-1] > 0 else float("inf")
    return Intervals(theta.copy(), stderr, theta - t975 * stderr, theta + t975 * stderr, cov, s2, dof, t975, cond)


def quality(y: np.ndarray, m: np.ndarray) -> dict:
    """RMS, R^2, relative RMS, max |error| of model ``m`` against data ``y`` (same units)."""
    y = np.asarray(y, dtype=float)
    m = np.asarray(m, dtype=float)
    e = m - y
    ss_tot = float(((y - y.mean()) ** 2).sum())
    keep = np.abs(y) >= 0.01 * float(np.max(np.abs(y))) if y.size else np.zeros(0, bool)
    rel = float(np.sqrt(np.mean((e[keep] / y[keep]) ** 2))) if keep.any() else float("nan")
    return {
        "n": int(y.size),
        "RMS": float(np.sqrt(np.mean(e ** 2))),
        "R2": 1.0 - float((e ** 2).sum()) / ss_tot if ss_tot > 0 else float("nan"),
        "relative_RMS": rel,
        "RMS_over_RMS_data": float(np.sqrt(np.mean(e ** 2)) / np.sqrt(np.mean(y ** 2))) if np.any(y) else float("nan"),
        "max_abs_error": float(np.max(np.abs(e))) if e.size else 0.0,
    }


def test_kind(q: dict) -> str:
    """"uniaxial", "relaxation (planar)", "uniaxial (timed)" for a quality row."""
    if q["label"] != q["mode"]:
        return f"{q['label']} ({q['mode']})"
    return q["mode"] + (" (timed)" if q["kind"] != "static" else "")

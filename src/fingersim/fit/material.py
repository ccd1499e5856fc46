r"""Material identification: Ogden (+ Prony) parameters from homogeneous test data.

The problem (the forward model and residuals are in :mod:`fingersim.fit.forward`)::

    min_theta  sum_k sum_n r_kn(theta)^2 + sum_grid (w_D max(0, eps - c_D))^2
    subject to |alpha_i| <= alpha_max,  g_j >= 0,  sum g_j < 1,  tau_lo <= tau_j <= tau_hi

solved by scipy's trust-region-reflective least squares (``least_squares(method="trf")``) with
the analytic Jacobian, in the variables::

    x = (mu_i / S,  alpha_i,  y_j,  ln tau_j),     g_j = y_j / (1 + sum_k y_k),  y_j >= 0

(``S`` the RMS of the measured stresses), so that ``g_j >= 0`` and ``sum g < 1`` hold exactly,
``tau_j > 0`` always, and the Drucker condition is a penalty (``c_D``: the normalised smallest
eigenvalue of the Drucker tangent on a grid over the stated strain range, see
:func:`fingersim.fit.forward.drucker_margin`).

Several starts (Ogden fits are not unique)
------------------------------------------
1. ``candidates`` quasi-random points (scrambled Halton, fixed seed) in the nonlinear
   parameters: ``alpha`` in ``[-alpha_max, alpha_max]^N`` (``|alpha_i| >= 0.25``) and ``tau``
   log-uniform over the times of the history tests.
2. For each, the linear parameters by linear least squares: with ``alpha`` and ``tau`` fixed the
   prediction is linear in ``mu0_i`` and ``c_ij = mu0_i g_j`` (creep tests enter through their
   equation error, the stress the model needs at the measured stretch). ``g_j`` is then the
   rank-one projection ``sum_i mu0_i c_ij / sum_i mu0_i^2`` (clipped to ``g >= 0``,
   ``sum g <= 0.9``) and ``mu`` is solved again with ``g`` fixed. This is variable projection
   (Golub & Pereyra 1973) used only to rank starting points.
3. The ``starts`` best distinct candidates are refined by the full nonlinear fit. The result is
   the best one that passes the library's Drucker check over the strain range; if none does,
   the best ones are refitted with a four times denser penalty grid and ten times the weight.

Every start's end point (cost, parameters, stability) is reported: their spread shows how far
the data determine the parameters.
"""
from __future__ import annotations

import logging
import math
import time as _time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Sequence

import numpy as np
from scipy.optimize import least_squares
from scipy.stats import qmc

from fingersim.errors import CaseError, SimulationError
from fingersim.fit.data import TestData, read_tests
from fingersim.fit.forward import MODULI, WEIGHTINGS, ModelSpec, Problem, parse_model, static_basis
from fingersim.fit.kernels import MODE_EXPONENTS, OK, STRETCH, history_response
from fingersim.fit.output import write_material_fit
from fingersim.fit.stats import Intervals, intervals, quality
from fingersim.materials import Ogden, Prony, drucker_stability, incompressible_nominal_stress

log = logging.getLogger(__name__)

ProgressFn = Callable[[int, int, str], None]
DEFAULT_STRAIN_RANGE = (-0.9, 9.0)  # the range of the library's Drucker check before an FE run


@dataclass(frozen=True)
class FitSettings:
    """Options of a material fit (SI)."""

    moduli: str = "long_term"  # the frame of the Ogden constants and of the static curves
    weighting: str = "scaled"  # "scaled" | "relative" (forward.Problem)
    strain_range: tuple[float, float] = DEFAULT_STRAIN_RANGE  # Drucker stability range [-]
    alpha_max: float = 10.0  # |alpha_i| bound [-]
    starts: int = 8  # nonlinear refinements
    candidates: int = 256  # screened starting points
    seed: int = 0
    nu: float = 0.49  # Poisson's ratio written to the material file (not identified) [-]
    max_nfev: int = 400  # per start

    def check(self) -> None:
        if self.moduli not in MODULI:
            raise CaseError("--moduli", self.moduli, f"one of {', '.join(MODULI)}")
        if self.weighting not in WEIGHTINGS:
            raise CaseError("--weighting", self.weighting, f"one of {', '.join(WEIGHTINGS)}")
        lo, hi = self.strain_range
        if not (-1.0 < lo < 0.0 < hi):
            raise CaseError("--strain-range", f"{lo:g},{hi:g}", "MIN,MAX with -1 < MIN < 0 < MAX (nominal strains)")
        if not (0.5 <= self.alpha_max <= 50.0):
            raise CaseError("--alpha-max", self.alpha_max, "0.5 <= alpha_max <= 50")
        if not 1 <= self.starts <= 200:
            raise CaseError("--starts", self.starts, "1 <= starts <= 200")
        if not self.starts <= self.candidates <= 100000:
            raise CaseError("--candidates", self.candidates, f"starts ({self.starts}) <= candidates <= 100000")
        if not (-1.0 < self.nu < 0.5):
            raise CaseError("--nu", self.nu, "Poisson's ratio in (-1, 0.5); 0.5 needs a mixed element, 0.499 is fine")


@dataclass(frozen=True)
class StartResult:
    """Where one start ended."""

    theta0: np.ndarray
    theta: np.ndarray
    cost: float  # 0.5 * sum r^2 of the data rows [-]
    penalty: float  # 0.5 * sum of the penalty rows^2 [-]
    stable: bool  # the library's Drucker check over the strain range
    nfev: int
    status: int


@dataclass
class MaterialFit:
    """The result of :func:`fit_material`: parameters, intervals, quality, and the law itself."""

    spec: ModelSpec
    settings: FitSettings
    tests: list[TestData]
    theta: np.ndarray  # (p,) natural parameters (mu [Pa], alpha, g, tau [s])
    ci: Intervals
    at_bound: np.ndarray  # (p,) bool
    drucker_active: bool
    law: object  # Ogden or Prony (fingersim.materials)
    quality: list[dict]  # per test
    predictions: list[np.ndarray]  # per test, the measured quantity (stress [Pa] or stretch [-])
    starts: list[StartResult]
    drucker: object  # fingersim.materials.DruckerResult over settings.strain_range
    drucker_fe: object  # over the library's default range (what an FE run checks)
    cost: float
    n_eval: int  # model evaluations (each test predicted once)
    n_jac: int  # of them with the Jacobian
    wall_time: float  # [s]
    warnings: list[str] = field(default_factory=list)

    # -- views ---------------------------------------------------------------------------------
    @property
    def names(self) -> list[str]:
        return self.spec.names

    @property
    def units(self) -> list[str]:
        return self.spec.units

    def parameters(self) -> dict[str, float]:
        """{name: value} in SI (mu [Pa], alpha [-], g [-], tau [s])."""
        return dict(zip(self.names, map(float, self.theta)))

    def parameter_rows(self) -> list[dict]:
        rows = []
        for i, (name, unit) in enumerate(zip(self.names, self.units)):
            rows.append({"name": name, "value": float(self.theta[i]), "unit": unit,
                         "stderr": float(self.ci.stderr[i]), "ci95": [float(self.ci.low[i]), float(self.ci.high[i])],
                         "at_bound": bool(self.at_bound[i])})
        return rows

    def mu0(self) -> tuple[float, float]:
        """Initial shear modulus sum mu_i [Pa] (in the moduli frame) and its standard error [Pa]."""
        n = self.spec.n_ogden
        v = float(self.theta[:n].sum())
        c = self.ci.cov[:n, :n]
        se = float(np.sqrt(max(c.sum(), 0.0))) if np.all(np.isfinite(self.ci.stderr[:n])) else float("inf")
        return v, se

    def write(self, path: str | Path, *, name: str | None = None, figures: bool = True) -> list[Path]:
        """Write the material file ``path`` (.toml) and beside it ``<stem>.fit.json``,
        ``<stem>.fit.csv`` and (figures) ``<stem>.fit.png``. Returns the paths."""
        return write_material_fit(self, Path(path), name=name, figures=figures)


# ----------------------------------------------------------------------------------------------
# parameter transforms
# ----------------------------------------------------------------------------------------------


class _Transform:
    """theta <-> x (see the module docstring) and d theta / d x."""

    def __init__(self, spec: ModelSpec, S: float, alpha_max: float, tau_bounds: tuple[float, float]):
        self.spec, self.S = spec, S
        n, m = spec.n_ogden, spec.n_prony
        lo = np.concatenate([np.full(n, -np.inf), np.full(n, -alpha_max), np.zeros(m), np.full(m, math.log(tau_bounds[0]))])
        hi = np.concatenate([np.full(n, np.inf), np.full(n, alpha_max), np.full(m, np.inf), np.full(m, math.log(tau_bounds[1]))])
        self.bounds = (lo, hi)

    def theta(self, x: np.ndarray) -> np.ndarray:
        n, m = self.spec.n_ogden, self.spec.n_prony
        y = x[2 * n:2 * n + m]
        g = y / (1.0 + y.sum())
        return np.concatenate([x[:n] * self.S, x[n:2 * n], g, np.exp(x[2 * n + m:])])

    def x(self, theta: np.ndarray) -> np.ndarray:
        n, m = self.spec.n_ogden, self.spec.n_prony
        g = theta[2 * n:2 * n + m]
        y = g / (1.0 - g.sum())
        x = np.concatenate([theta[:n] / self.S, theta[n:2 * n], y, np.log(theta[2 * n + m:])])
        lo, hi = self.bounds
        span = np.where(np.isfinite(hi - lo), hi - lo, 1.0)
        return np.clip(x, lo + 1e-9 * span, hi - 1e-9 * span)

    def dtheta_dx(self, x: np.ndarray) -> np.ndarray:
        n, m = self.spec.n_ogden, self.spec.n_prony
        p = 2 * n + 2 * m
        T = np.zeros((p, p))
        T[np.arange(n), np.arange(n)] = self.S
        T[np.arange(n, 2 * n), np.arange(n, 2 * n)] = 1.0
        if m:
            y = x[2 * n:2 * n + m]
            Y = 1.0 + y.sum()
            g = y / Y
            T[2 * n:2 * n + m, 2 * n:2 * n + m] = (np.eye(m) - g[:, None]) / Y
            T[np.arange(2 * n + m, p), np.arange(2 * n + m, p)] = np.exp(x[2 * n + m:])
        return T


# ----------------------------------------------------------------------------------------------
# input checks
# ----------------------------------------------------------------------------------------------


def _time_bounds(tests: list[TestData]) -> tuple[float, float, float, float]:
    """(tau_lo, tau_hi, candidate lo, candidate hi) [s] from the history tests' times."""
    steps, spans = [], []
    for t in tests:
        if not t.history:
            continue
        t0 = t.time[0] if t.step_time is None else t.step_time
        tt = np.concatenate([[t0], t.time])
        d = np.diff(tt)
        d = d[d > 0]
        if d.size:
            steps.append(d.min())
        spans.append(tt[-1] - t0)
    span = max(spans) if spans else 0.0
    if span <= 0:
        return 1e-6, 1.0, 1e-6, 1.0
    dmin = min(steps) if steps else span
    return 0.1 * dmin, 10.0 * span, max(dmin, span * 1e-4), span


def _check_inputs(tests: list[TestData], spec: ModelSpec) -> None:
    if not tests:
        raise CaseError("DATA", "no tests", "at least one test file")
    names = [t.name for t in tests]
    for nm in names:
        if names.count(nm) > 1:
            raise CaseError("DATA", nm, "each test once (two files or tests with the same name)")
    n = sum(t.n for t in tests)
    p = spec.n_params
    if n <= p:
        raise CaseError("DATA", f"{n} points", f"more points than the {p} parameters of {spec} (n > {p})")
    if spec.n_prony and not any(t.history for t in tests):
        raise CaseError("--model", str(spec), "Prony terms need a relaxation, creep or timed test (a time column)")
    if spec.n_prony:
        hist = sum(t.n for t in tests if t.history)
        if hist <= 2 * spec.n_prony:
            raise CaseError("DATA", f"{hist} points in history tests",
                            f"more than the {2 * spec.n_prony} Prony parameters of {spec}")


# ----------------------------------------------------------------------------------------------
# starting points
# ----------------------------------------------------------------------------------------------


def _linear_start(problem: Problem, alpha: np.ndarray, tau: np.ndarray) -> np.ndarray | None:
    """theta with the linear parameters by linear least squares, for fixed alpha, tau."""
    spec = problem.spec
    n, m = spec.n_ogden, spec.n_prony
    lt = problem.moduli == "long_term"
    rows_A, rows_b = [], []
    rows_H = []  # per test: (H (n_k, n), Hc (n_k, n, m)) weighted
    for k, t in enumerate(problem.tests):
        if t.kind == "static":
            U, _ = static_basis(t.mode, t.stretch, alpha)
            sc = problem.scale(k)
            H = U
            Hc = -U[:, :, None] * np.ones((1, 1, m)) if lt else np.zeros((t.n, n, m))
            y = problem.observed(k)
        else:
            c2, c3 = MODE_EXPONENTS[t.mode]
            H = np.empty((t.n, n))
            Hc = np.empty((t.n, n, m))
            s_out, p_out, d_out = np.empty(t.n), np.empty(t.n), np.empty((t.n, 2 * n + 2 * m))
            step = t.time[0] if t.step_time is None else t.step_time
            for i in range(n):
                e = np.zeros(n)
                e[i] = 1.0
                code = history_response(STRETCH, np.log(t.stretch), t.stress, t.time, step, c2, c3, e,
                                        np.ascontiguousarray(alpha), np.zeros(m), np.ascontiguousarray(tau), True,
                                        s_out, p_out, d_out)
                if code != OK:
                    return None
                H[:, i] = p_out
                Hc[:, i, :] = d_out[:, 2 * n:2 * n + m]  # the column of c_ij: dP/dg_j at g = 0, mu0 = e_i
            y = t.stress
            if t.kind == "stress":  # equation error in stress
                rms = float(np.sqrt(np.mean(t.stress ** 2))) or 1.0
                sc = np.full(t.n, rms)
            else:
                sc = problem.scale(k)
        rows_H.append((H / sc[:, None], Hc / sc[:, None, None], y / sc))
    A = np.vstack([np.hstack([H, Hc.reshape(len(H), -1)]) for H, Hc, _ in rows_H])
    b = np.concatenate([y for _, _, y in rows_H])
    z, *_ = np.linalg.lstsq(A, b, rcond=None)
    mu0 = z[:n]
    g = np.zeros(m)
    if m:
        c = z[n:].reshape(n, m)
        den = float(mu0 @ mu0)
        g = np.maximum((mu0 @ c) / den if den > 0 else np.zeros(m), 1e-3)
        if g.sum() > 0.9:
            g *= 0.9 / g.sum()
        # mu0 again with g fixed
        A2 = np.vstack([H + np.einsum("kij,j->ki", Hc, g) for H, Hc, _ in rows_H])
        mu0, *_ = np.linalg.lstsq(A2, b, rcond=None)
    mu = mu0 * (1.0 - g.sum()) if lt else mu0
    if not np.all(np.isfinite(mu)):
        return None
    return np.concatenate([mu, alpha, g, tau])


def _candidates(problem: Problem, settings: FitSettings, cand_tau: tuple[float, float]) -> list[tuple[float, np.ndarray]]:
    spec = problem.spec
    n, m = spec.n_ogden, spec.n_prony
    u = qmc.Halton(d=n + m, scramble=True, seed=settings.seed).random(settings.candidates)
    out = []
    amax = settings.alpha_max
    lo, hi = math.log(cand_tau[0]), math.log(cand_tau[1])
    for row in u:
        alpha = (2.0 * row[:n] - 1.0) * amax
        alpha = np.where(np.abs(alpha) < 0.25, np.copysign(0.25, alpha + 1e-300), alpha)
        tau = np.sort(np.exp(lo + (hi - lo) * row[n:]))
        theta = _linear_start(problem, alpha, tau)
        if theta is None:
            continue
        try:
            r, _ = problem.residuals(theta)
        except FloatingPointError:
            continue
        cost = 0.5 * float(r @ r)
        if math.isfinite(cost):
            out.append((cost, theta))
    out.sort(key=lambda c: c[0])
    return out


def _distinct(cands: list[tuple[float, np.ndarray]], spec: ModelSpec, k: int) -> list[np.ndarray]:
    n, m = spec.n_ogden, spec.n_prony
    picked: list[np.ndarray] = []
    keys: list[np.ndarray] = []
    for _, th in cands:
        key = np.concatenate([np.sort(th[n:2 * n]), np.sort(np.log10(th[2 * n + m:]))])
        if any(np.max(np.abs(key - q)) < 0.5 for q in keys):
            continue
        picked.append(th)
        keys.append(key)
        if len(picked) == k:
            break
    return picked


# ----------------------------------------------------------------------------------------------
# the nonlinear fit
# ----------------------------------------------------------------------------------------------


def _refine(problem: Problem, tr: _Transform, theta0: np.ndarray, max_nfev: int):
    cache: dict[bytes, np.ndarray] = {}
    big = None

    def fun(x):
        nonlocal big
        th = tr.theta(x)
        try:
            r, J = problem.residuals(th, jac=True)
        except FloatingPointError:
            if big is None:
                raise
            cache[x.tobytes()] = np.zeros((len(big), len(x)))
            return big
        if big is None:
            big = np.full(len(r), 1e3 * max(1.0, float(np.abs(r).max())))
        cache.clear()
        cache[x.tobytes()] = J @ tr.dtheta_dx(x)
        return r

    def jac(x):
        key = x.tobytes()
        if key not in cache:
            fun(x)
        return cache[key]

    x0 = tr.x(theta0)
    res = least_squares(fun, x0, jac=jac, bounds=tr.bounds, method="trf", x_scale=1.0,
                        ftol=1e-12, xtol=1e-12, gtol=1e-10, max_nfev=max_nfev)
    return tr.theta(res.x), res


def _sort_terms(spec: ModelSpec, theta: np.ndarray) -> np.ndarray:
    """Ogden terms by alpha, Prony terms by tau (a canonical order; the law is the same)."""
    mu, alpha, g, tau = (v.copy() for v in spec.split(theta))
    io = np.argsort(alpha)
    ip = np.argsort(tau)
    return np.concatenate([mu[io], alpha[io], g[ip], tau[ip]])


def _data_cost(problem: Problem, theta: np.ndarray) -> tuple[float, float]:
    r, _ = problem.residuals(theta, penalty=False)
    rp, _ = problem.penalty(theta)
    return 0.5 * float(r @ r), 0.5 * float(rp @ rp)


def _stable(theta: np.ndarray, spec: ModelSpec, strain_range) -> object:

    mu, alpha, _, _ = spec.split(theta)
    return drucker_stability(mu, alpha, strain_range)


def fit_material(data: Sequence[str | Path | TestData], model: str | ModelSpec = "ogden:3", *,
                 settings: FitSettings | None = None, progress: ProgressFn | None = None,
                 **options) -> MaterialFit:
    """Fit Ogden (+ Prony) parameters to homogeneous tests.

    ``data``: CSV files (:func:`fingersim.fit.data.read_tests`) or :class:`TestData`;
    ``model``: ``"ogden:N"`` or ``"ogden:N+prony:M"``; options: the fields of
    :class:`FitSettings` (``moduli``, ``weighting``, ``strain_range``, ``alpha_max``,
    ``starts``, ``candidates``, ``seed``, ``nu``, ``max_nfev``), or ``settings``.
    Raises CaseError on bad input, SimulationError if no start ends Drucker-stable.
    """
    if settings is None:
        allowed = set(FitSettings.__dataclass_fields__)
        for k in options:
            if k not in allowed:
                raise CaseError(k, options[k], f"unknown option; allowed: {', '.join(sorted(allowed))}")
        settings = FitSettings(**options)
    elif options:
        raise CaseError(next(iter(options)), "given with settings", "give the options or settings, not both")
    settings.check()
    spec = parse_model(model)
    t_start = _time.perf_counter()
    if isinstance(data, (str, Path, TestData)):
        data = [data]
    tests: list[TestData] = []
    for d in data:
        tests.extend([d] if isinstance(d, TestData) else read_tests(d))
    _check_inputs(tests, spec)
    problem = Problem(tests, spec, moduli=settings.moduli, weighting=settings.weighting,
                      strain_range=settings.strain_range)
    tau_lo, tau_hi, c_lo, c_hi = _time_bounds(tests)
    tr = _Transform(spec, problem.stress_scale, settings.alpha_max, (tau_lo, tau_hi))

    cands = _candidates(problem, settings, (c_lo, c_hi))
    if not cands:
        raise SimulationError("no starting point gives a finite prediction of every test (creep loads too large?)")
    starts0 = _distinct(cands, spec, settings.starts)
    log.info("%s: %d candidates screened, %d starts", spec, len(cands), len(starts0))
    results: list[StartResult] = []
    for i, th0 in enumerate(starts0):
        if progress is not None:
            progress(i, len(starts0), f"start {i + 1}/{len(starts0)}")
        try:
            th, res = _refine(problem, tr, th0, settings.max_nfev)
        except FloatingPointError:
            continue
        th = _sort_terms(spec, th)
        cost, pen = _data_cost(problem, th)
        results.append(StartResult(th0, th, cost, pen, _stable(th, spec, settings.strain_range).stable,
                                   int(res.nfev), int(res.status)))
    if progress is not None:
        progress(len(starts0), len(starts0), "done")
    ok = [r for r in results if r.stable]
    if not ok and results:
        log.info("no start Drucker-stable: refitting the best ones with a denser, heavier penalty")
        problem.set_drucker_grid(4 * problem.n_drucker)
        problem.drucker_weight *= 10.0
        for r in sorted(results, key=lambda r: r.cost)[:3]:
            try:
                th, res = _refine(problem, tr, r.theta, settings.max_nfev)
            except FloatingPointError:
                continue
            th = _sort_terms(spec, th)
            cost, pen = _data_cost(problem, th)
            rr = StartResult(r.theta, th, cost, pen, _stable(th, spec, settings.strain_range).stable,
                             int(res.nfev), int(res.status))
            results.append(rr)
        ok = [r for r in results if r.stable]
    if not ok:
        raise SimulationError(f"no Drucker-stable fit of {spec} over nominal strains "
                              f"{settings.strain_range[0]:g}..{settings.strain_range[1]:g} was found "
                              f"({len(results)} starts); try fewer terms or a narrower --strain-range")
    best = min(ok, key=lambda r: r.cost)
    return _finish(problem, tr, spec, settings, tests, best, results, t_start)


def _finish(problem, tr, spec, settings, tests, best, results, t_start) -> MaterialFit:

    theta = best.theta
    r, J = problem.residuals(theta, jac=True, penalty=False)
    ci = intervals(theta, r, J)
    rp, _ = problem.penalty(theta)
    drucker_active = bool(np.any(rp > 0))
    n, m = spec.n_ogden, spec.n_prony
    lo, hi = tr.bounds
    x = tr.x(theta)
    at_bound = np.zeros(spec.n_params, dtype=bool)
    at_bound[n:2 * n] = np.abs(np.abs(theta[n:2 * n]) - settings.alpha_max) < 1e-6 * settings.alpha_max
    at_bound[2 * n:2 * n + m] = theta[2 * n:2 * n + m] < 1e-8
    at_bound[2 * n + m:] = (np.abs(x[2 * n + m:] - lo[2 * n + m:]) < 1e-6) | (np.abs(x[2 * n + m:] - hi[2 * n + m:]) < 1e-6)
    mu, alpha, g, tau = spec.split(theta)
    warnings = []
    base = Ogden.from_poisson(tuple(mu), tuple(alpha), settings.nu)
    law = Prony(base=base, g=tuple(g), tau=tuple(tau), moduli=settings.moduli) if m else base
    preds, qual = [], []
    for k, t in enumerate(tests):
        y, _ = problem.predict_test(k, theta)
        if t.kind == "static":
            lib = incompressible_nominal_stress(t.mode, t.stretch, mu, alpha)  # the library's closed form
            if not np.allclose(lib, y, rtol=1e-9, atol=1e-12 * problem.stress_scale):
                warnings.append(f"{t.name}: the fit's closed form and the library's differ by "
                                f"{np.max(np.abs(lib - y)):.3g} Pa")
                log.warning(warnings[-1])
            y = lib
            obs, pred = t.stress, y
            q = quality(obs, pred)
            q.update(quantity="nominal_stress", unit="Pa")
        elif t.kind == "stress":
            pred = 1.0 + y
            q = quality(t.stretch - 1.0, y)
            q.update(quantity="nominal_strain", unit="-")
        else:
            pred = y
            q = quality(t.stress, y)
            q.update(quantity="nominal_stress", unit="Pa")
        q.update(test=t.name, mode=t.mode, kind=t.kind, label=t.label, source=t.source, sha256=t.sha256)
        preds.append(pred)
        qual.append(q)
    if drucker_active:
        warnings.append("the Drucker constraint is active at the optimum: the intervals are conditional on it")
    if np.any(at_bound):
        names = [nm for nm, b in zip(spec.names, at_bound) if b]
        warnings.append(f"on a bound of the fit: {', '.join(names)} (their intervals are not meaningful)")
    if not np.all(np.isfinite(ci.stderr)):
        names = [nm for nm, s in zip(spec.names, ci.stderr) if not np.isfinite(s)]
        warnings.append(f"not identified by the data (singular Jacobian): {', '.join(names)}")
    d_range = _stable(theta, spec, settings.strain_range)
    d_fe = drucker_stability(mu, alpha)
    if not d_fe.stable:
        warnings.append(f"Drucker-unstable outside the fitted range ({d_fe}); an FE run checks -0.9..9 and will refuse it")
    for w in warnings:
        log.info(w)
    wall = _time.perf_counter() - t_start
    return MaterialFit(spec=spec, settings=settings, tests=tests, theta=theta, ci=ci, at_bound=at_bound,
                       drucker_active=drucker_active, law=law, quality=qual, predictions=preds,
                       starts=sorted(results, key=lambda r: r.cost), drucker=d_range, drucker_fe=d_fe,
                       cost=best.cost, n_eval=problem.n_eval, n_jac=problem.n_jac, wall_time=wall,
                       warnings=warnings)

"""The Python API: what the CLI does, for scripts and notebooks.

    >>> import fingersim as fs
    >>> res = fs.run(fs.shipped_case("seed000_reading_4p6N_340gf"))
    >>> res.summary["regime"]
    'stick_slip_then_stop'
"""
from __future__ import annotations

import logging
import math
from pathlib import Path
from typing import Callable

from fingersim import __version__
from fingersim.case import LumpedCase, case_hash, load_case as _load_case, resolve_case_path, shipped_case_names
from fingersim.errors import CaseError, SimulationError

log = logging.getLogger(__name__)


def load_case(path: str | Path):
    """Read and validate a case file (or a shipped case by name). Raises CaseError."""
    return _load_case(resolve_case_path(path))


def shipped_case(name: str):
    return load_case(name)


def shipped_cases() -> list[str]:
    return shipped_case_names()


def run(case, progress: Callable[[int, int], None] | None = None, *, check_stability: bool = True):
    """Run a validated case. Returns a result with ``.summary`` and ``.write(dir)``.

    On a numerical failure raises SimulationError whose ``.partial`` is a result holding the
    run up to its last good step (write it to keep the last converged state).
    """
    if isinstance(case, (str, Path)):
        case = load_case(case)
    if isinstance(case, LumpedCase):
        return _run_lumped(case, progress, check_stability)
    from fingersim.case.fe import FECase

    if isinstance(case, FECase):
        return _run_fe(case, progress)
    raise CaseError("engine", getattr(case, "engine", None), "allowed: lumped, fe")


def _run_fe(case, progress):
    """The FE fingertip: mesh, material (Drucker-checked), the VISCO procedure, the metrics."""
    from fingersim.engine.fe.procedure import StepSettings
    from fingersim.engine.fe.run import run_fe_model
    from fingersim.model.fe.build import build_fe_model
    from fingersim.post.fe_metrics import Protocol, fe_summary
    from fingersim.results.fe import FEResult

    model = build_fe_model(case)
    p = case.procedure
    settings = StepSettings(initial_increment=p.initial_increment, min_increment=p.min_increment,
                            max_increment=p.max_increment, cetol=p.cetol, max_iterations=p.max_iterations,
                            tolerance=p.tolerance, line_search=p.line_search)
    chash = case_hash(case)
    warnings: list[str] = []
    protocol = None
    if model.control == "force":
        try:
            protocol = Protocol.from_amplitude(model.amp_time, model.amp_value, t_end=model.duration,
                                               recovery_fraction=case.recovery.fraction)
        except ValueError as why:  # e.g. a ramp-and-hold: no release, no recovery to measure
            warnings.append(f"no recovery metrics: {why}")
    no_recovery = protocol is None and model.control == "force"
    if protocol is None:
        T = model.duration
        tr = min(case.recovery.t_release, T)
        protocol = (Protocol(t_load_end=T, t_unload_start=T, t_release=T, t_end=T) if no_recovery else
                    Protocol(t_load_end=min(1.0, tr), t_unload_start=min(6.0, tr), t_release=tr, t_end=T,
                             recovery_fraction=case.recovery.fraction))
    frames_t = [0.0] + list(case.output.frames)
    cb = (lambda t, T: progress(t, T)) if progress is not None else None

    def make(history, frames, info, status):
        summary = fe_summary(history, frames, protocol, wall_time=info.get("wall_time"))
        summary.update({"status": status, "case": case.name, **{k: v for k, v in info.items() if k != "wall_time"}})
        if no_recovery:  # nothing was released: recovery times and residuals would mean nothing
            for m in summary.get("sensors", {}).values():
                for k in ("recovery", "residual_LE22", "t_residual"):
                    m.pop(k, None)
        wt = info.get("wall_time") or 0.0
        if wt > 0:
            summary["assembly_share"] = info.get("assembly_time", 0.0) / wt
            summary["factorization_share"] = info.get("factor_time", 0.0) / wt
        return FEResult(case, model.mesh, history, frames, summary, chash, __version__, list(warnings))

    try:
        history, frames, info = run_fe_model(model, settings, frames_t, progress=cb)
    except SimulationError as err:
        if err.partial is not None:
            h, fr = err.partial
            err.partial = make(h, fr, {}, f"failed: {err}")
        raise
    return make(history, frames, info, "ok")


def _run_lumped(case: LumpedCase, progress, check_stability: bool):
    from fingersim.engine.lumped.simulate import simulate
    from fingersim.engine.lumped.stability import stability_limit
    from fingersim.model.lumped import build_lumped_model
    from fingersim.post.lumped_metrics import classify, load_ratio
    from fingersim.results.lumped import LumpedResult

    model = build_lumped_model(case)
    settings = case.integrator
    warnings: list[str] = []
    h_lim = math.inf
    if check_stability and case.guards.stability != "off":
        h_lim = stability_limit(model, settings.scheme, settings.theta)
        if settings.dt > h_lim:
            msg = (f"integrator.dt = {settings.dt:g} s is above the estimated stability limit "
                   f"{h_lim:.3g} s of the explicit part of {settings.scheme}")
            if case.guards.stability == "error":
                raise CaseError("integrator.dt", f"{settings.dt:g} s", f"must be <= {h_lim:.3g} s (stability limit)")
            log.warning(msg)
            warnings.append(msg)
    chash = case_hash(case)

    def make_result(traj, status: str):
        metrics = classify(model, traj, window=case.classify.window,
                           velocity_tolerance=case.classify.velocity_tolerance,
                           acceleration_tolerance=case.classify.acceleration_tolerance,
                           slip_tolerance=case.classify.slip_tolerance)
        summary = {
            "case": case.name,
            "engine": "lumped",
            "status": status,
            **metrics,
            **load_ratio(model, traj.t[-1]),
            "max_penetration": traj.max_penetration,
            "max_lcp_residual": traj.max_residual,
            "lemke_calls": traj.lemke_calls,
            "steps": traj.steps,
            "dt": settings.dt,
            "duration": float(traj.t[-1] - traj.t[0]),
            "scheme": settings.scheme,
            "lcp_solver": case.solver.lcp,
            "stability_limit": h_lim,
            "final_rotation": traj.final_rotation,
            "wall_time": traj.wall_time,
            "us_per_step": 1e6 * traj.wall_time / max(traj.steps, 1),
            "warnings": warnings,
            "case_hash": chash,
            "fingersim_version": __version__,
        }
        from fingersim.post.lumped_metrics import UNITS

        summary["units"] = {k: u for k, u in UNITS.items() if k in summary}
        return LumpedResult(case, model, traj, summary, chash, __version__, warnings)

    try:
        traj = simulate(model, case.integrator, case.solver, case.output, case.guards, progress=progress)
    except SimulationError as err:
        if err.partial is not None and len(err.partial.t) >= 2:
            err.partial = make_result(err.partial, f"failed: {err}")
        raise
    return make_result(traj, "ok")

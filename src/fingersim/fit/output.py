"""Writing a material fit: the library material file, its JSON report, the per-point CSV, the figure.

``NAME.toml`` is a material file of :mod:`fingersim.materials.library` (grade ``"fitted"``):
its ``source`` names every data file with its SHA-256, its ``notes`` give the fit quality per
test and the 95 % confidence intervals. The library's format has no other keys, so the same
record, machine-readable, is ``NAME.fit.json`` beside it (parameters with units, intervals,
quality per test, every start, the settings, the Drucker checks). ``NAME.fit.csv`` holds every
data point with the model's value, with units in the column names. Every file is written
atomically.
"""
from __future__ import annotations

import csv
import hashlib
import io
import logging
from pathlib import Path

import numpy as np

from fingersim._version import __version__
from fingersim.case.toml import dumps
from fingersim.errors import CaseError
from fingersim.fit.plots import plot_material_fit
from fingersim.fit.stats import test_kind
from fingersim.materials.library import load_material
from fingersim.results.io import atomic_path, write_json, write_text
from fingersim.units import si_text

log = logging.getLogger(__name__)
MPa = 1e6


def data_hash(t) -> str:
    """SHA-256 of a test's source file, or of its arrays when it was built in code."""
    if t.sha256:
        return t.sha256
    h = hashlib.sha256()
    for a in (t.stretch, t.stress, t.time):
        if a is not None:
            h.update(np.ascontiguousarray(a, dtype="<f8").tobytes())
    return h.hexdigest()


def _sources(fit) -> list[tuple[str, str, list[str]]]:
    """(source, sha256, [test names]) per data file (or in-memory test)."""
    seen: dict[tuple[str, str], list[str]] = {}
    for t in fit.tests:
        key = (t.source or f"<arrays of test {t.name}>", data_hash(t))
        seen.setdefault(key, []).append(t.name)
    return [(s, h, names) for (s, h), names in seen.items()]


def _fmt_q(q: dict) -> str:
    if q["unit"] == "Pa":
        rms = f"{q['RMS'] / MPa:.4g} MPa"
    else:
        rms = f"{q['RMS']:.4g} (strain)"
    return (f"{q['test']} ({test_kind(q)}, n = {q['n']}): R^2 = {q['R2']:.5f}, RMS = {rms}, "
            f"relative RMS = {100 * q['relative_RMS']:.3g} %")


def _fmt_param(row: dict) -> str:
    v, lo, hi, u = row["value"], row["ci95"][0], row["ci95"][1], row["unit"]
    scale, unit = (MPa, " MPa") if u == "Pa" else (1.0, "" if u == "-" else f" {u}")
    flag = " (on a bound)" if row["at_bound"] else ""
    if not np.isfinite(row["stderr"]):
        return f"{row['name']} = {v / scale:.6g}{unit}, not identified{flag}"
    return f"{row['name']} = {v / scale:.6g}{unit}, 95 % CI [{lo / scale:.6g}, {hi / scale:.6g}]{flag}"


def material_toml(fit, name: str, title: str | None = None) -> str:
    """The library material file of ``fit`` (text)."""
    spec, st = fit.spec, fit.settings
    mu, alpha, g, tau = spec.split(fit.theta)
    srcs = _sources(fit)
    src_lines = [f"Fitted with `fingersim fit material --model {spec}` (fingersim {__version__}) to:"]
    for s, h, names in srcs:
        src_lines.append(f"  {s}  sha256 {h}  (tests: {', '.join(names)})")
    src_lines.append(f"Least squares ({st.weighting} residuals), {len(fit.starts)} starts, Drucker-stable "
                     f"for nominal strains {st.strain_range[0]:g}..{st.strain_range[1]:g}.")
    notes = ["Fit quality per test:"] + [f"  {_fmt_q(q)}" for q in fit.quality]
    notes.append("Parameters with 95 % confidence intervals from the Jacobian:")
    notes += [f"  {_fmt_param(r)}" for r in fit.parameter_rows()]
    m0, se = fit.mu0()
    notes.append(f"  mu0 = sum mu_i = {m0 / MPa:.6g} MPa +- {fit.ci.t975 * se / MPa:.3g} MPa (95 %, "
                 f"{st.moduli.replace('_', '-')})")
    notes.append(f"Poisson's ratio nu = {st.nu:g} is stated, not fitted (the tests are incompressible).")
    if spec.n_prony:
        notes.append(f"moduli = \"{st.moduli}\": the Ogden constants and the curves without a time column are "
                     + ("the fully relaxed (long-term) response." if st.moduli == "long_term"
                        else "the instantaneous (glassy) response."))
    notes.append(f"Drucker: {fit.drucker}.")
    if not fit.drucker_fe.stable:
        notes.append(f"WARNING, outside the fitted range: {fit.drucker_fe}.")
    for w in fit.warnings:
        notes.append(f"Note: {w}.")
    title = title or f"{name}: {spec} fitted to {', '.join(Path(s).name for s, _, _ in srcs)}"
    doc = {
        "name": name, "title": title, "grade": "fitted",
        "source": "\n".join(src_lines) + "\n", "notes": "\n".join(notes) + "\n",
        "hyperelastic": {"model": "ogden", "mu": [si_text(m, "pressure") for m in mu],
                         "alpha": [float(a) for a in alpha], "nu": float(st.nu)},
    }
    if spec.n_prony:
        doc["viscoelastic"] = {"moduli": st.moduli, "g": [float(x) for x in g], "k": [0.0 for _ in g],
                               "tau": [si_text(x, "time") for x in tau]}
    return dumps(doc, header=f"Material fitted by fingersim {__version__}: {spec}. Loadable with\n"
                 "fingersim.materials.load_material(path); the full fit record is the .fit.json beside it.")


def fit_record(fit, name: str, files: dict[str, str]) -> dict:
    """The JSON report of a material fit (SI, with a units table)."""
    spec, st = fit.spec, fit.settings
    m0, se = fit.mu0()
    return {
        "material": name,
        "model": str(spec),
        "fingersim_version": __version__,
        "grade": "fitted",
        "parameters": fit.parameter_rows(),
        "mu0": {"value": m0, "stderr": se, "unit": "Pa"},
        "quality": fit.quality,
        "data": [{"source": s, "sha256": h, "tests": names} for s, h, names in _sources(fit)],
        "cost": fit.cost,
        "residual_variance": fit.ci.s2,
        "dof": fit.ci.dof,
        "jacobian_condition": fit.ci.condition,
        "drucker": {"strain_range": list(st.strain_range), "stable": fit.drucker.stable, "detail": str(fit.drucker),
                    "stable_fe_range": fit.drucker_fe.stable, "constraint_active": fit.drucker_active},
        "starts": [{"cost": r.cost, "penalty": r.penalty, "stable": r.stable, "nfev": r.nfev, "status": r.status,
                    "theta": r.theta.tolist(), "theta0": r.theta0.tolist()} for r in fit.starts],
        "settings": {"moduli": st.moduli, "weighting": st.weighting, "strain_range": list(st.strain_range),
                     "alpha_max": st.alpha_max, "starts": st.starts, "candidates": st.candidates,
                     "seed": st.seed, "nu": st.nu, "max_nfev": st.max_nfev},
        "evaluations": {"model": fit.n_eval, "with_jacobian": fit.n_jac},
        "wall_time": fit.wall_time,
        "warnings": fit.warnings,
        "files": files,
        "units": {"parameters": "per row", "mu0": "Pa", "RMS": "per test (quality[].unit)", "cost": "-",
                  "wall_time": "s", "theta": "[mu_i Pa, alpha_i -, g_j -, tau_j s]"},
    }


def points_csv(fit) -> str:
    """Every data point with the model's value: test, time [s], stretch and stress, data and model."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["test [-]", "mode [-]", "kind [-]", "time [s]", "stretch data [-]", "stretch model [-]",
                "nominal_stress data [MPa]", "nominal_stress model [MPa]"])
    for t, pred in zip(fit.tests, fit.predictions):
        for i in range(t.n):
            time = "" if t.time is None else repr(float(t.time[i]))
            if t.kind == "stress":
                lm, pm = pred[i], t.stress[i]
            else:
                lm, pm = t.stretch[i], pred[i]
            w.writerow([t.name, t.mode, t.label, time, f"{t.stretch[i]:.10g}", f"{lm:.10g}",
                        f"{t.stress[i] / MPa:.10g}", f"{pm / MPa:.10g}"])
    return buf.getvalue()


def _check_name(name: str) -> str:
    if not name or any(c in name for c in "/\\\"\n") or name.startswith("."):
        raise CaseError("--name", name, "a material name without slashes, quotes or a leading dot")
    return name


def write_material_fit(fit, path: Path, name: str | None = None, figures: bool = True) -> list[Path]:
    """Write ``path`` (.toml), ``<stem>.fit.json``, ``<stem>.fit.csv`` and ``<stem>.fit.png``."""
    path = Path(path)
    if path.suffix != ".toml":
        raise CaseError("--out", str(path), "a material file name ending in .toml")
    name = _check_name(name or path.stem)
    stem = path.with_suffix("")
    files = {"material": str(path), "report": str(stem) + ".fit.json", "points": str(stem) + ".fit.csv"}
    if figures:
        files["figure"] = str(stem) + ".fit.png"
    text = material_toml(fit, name)
    mu, alpha, g, tau = fit.spec.split(fit.theta)
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
        law = load_material(tmp)  # the file must load, and give back the fitted law, before it appears
        base = getattr(law, "base", law)
        if not (np.allclose(base.mu, mu, rtol=1e-10) and np.allclose(base.alpha, alpha, rtol=1e-10)
                and np.allclose(getattr(law, "g", ()), g, rtol=1e-10)
                and np.allclose(getattr(law, "tau", ()), tau, rtol=1e-10)):
            raise RuntimeError(f"{path}: the written material does not read back as the fitted one")
    out = [path]
    write_json(files["report"], fit_record(fit, name, files))
    out.append(Path(files["report"]))
    write_text(files["points"], points_csv(fit))
    out.append(Path(files["points"]))
    if figures:
        out.append(plot_material_fit(fit, Path(files["figure"]), title=f"{name}: {fit.spec}"))
    log.info("wrote %s", ", ".join(map(str, out)))
    return out

r"""The slide study: the FE fingertip pressed onto a flat with the lumped finger's loads and dragged
across it, the stick ratio through the tangential loading set beside the 2D Cattaneo-Mindlin curve
and the linear decrease measured on human fingertips, slip onset beside the lumped finger's regime
for the same loads, and slides over braille dots and a grating.

Set-up (``fingertip_slide_340gf`` and its variants; docs/fe.md, "The slide study"):

* the normal loads of the extended abstract "Analysis method for finger-machine non-smooth
  contact considering flexibility of skin", 280 and 340 gf, each carried whole by the 10 mm
  plane-strain slice (the lumped finger is a 2D model too): 0.27 and 0.33 N per mm of slice;
* its coefficient mu = 1.5, and a skin-like mu = 0.8;
* the skins: the artificial-skin paper's silicone and polyurethane (Cabibihan, Abu Basha &
  Sadasivuni 2016, ICSR; substitute parameters) and the two human-fingertip sets (lower and upper
  bounds), 3 mm thick on the rigid bone, full section;
* the tangential load is a displacement drive over 2 s after the press has settled (a force
  ramp beyond mu F_N has no quasi-static equilibrium): 2 mm for the artificial skins, to gross
  slip; 8 mm for the human upper set at mu = 0.8, to gross slip. The human sets are 10-25 times
  softer: at mu = 1.5 (both sets) and for the lower set at mu = 0.8 the drag stops short of gross
  slip (1 mm for the upper set, 2.5 mm for the lower), since dragged further the soft skin's
  trailing edge chatters between stick, slip and open (at 280 gf and mu = 1.5 the upper set
  stops at 1.1 mm, naming the nodes): the stick ratio is read on the partial-slip branch they
  reach.

From each run: first slip under load and gross slip (time, Q/P), the apparent coefficient in
gross slip, the stick ratio at Q/(mu P) = 0.25, 0.5, 0.75, the largest shear and von Mises
stresses in the skin (:mod:`fingersim.post.contact_metrics`). The lumped finger's regime for the
same loads: its shipped cases, the paper's Table 1 taken literally (``slide_<load>gf``) and the
reading that gives the paper's picture (``slide_reading_4p6N_<load>gf``). The textures: the
shipped ``fingertip_braille_slide`` and ``fingertip_grating_slide`` (RF1 and the stress under
the skin against the slide).

Every run goes through :func:`fingersim.sweep.run_sweep` (one plan of all of them, on a local
Dask cluster by default), each into ``<out>/runs/<case hash>/`` with its history; ``quick``
coarsens the FE meshes (element sizes x 2).
"""
from __future__ import annotations

import json
import logging
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Mapping, Sequence

import numpy as np

from fingersim.api import load_case
from fingersim.case import case_hash
from fingersim.case.paths import to_document
from fingersim.errors import CaseError
from fingersim.post.contact_plots import plot_study_stick_ratio, plot_study_textures
from fingersim.results.fe import read_history
from fingersim.results.io import write_json, write_text
from fingersim.sweep import run_sweep
from fingersim.studies.skin_recovery import write_csv as write_table
from fingersim.sweep.spec import Point, SweepPlan

log = logging.getLogger(__name__)

DRAG_BASE = "fingertip_slide_340gf"
GF = 9.80665e-3  # [N] per gram-force
LOADS_GF = (280, 340)  # [gf] the lumped finger's normal loads
MUS = (1.5, 0.8)  # [-] the lumped finger's coefficient, and a skin-like one
SKINS = {  # material -> {mu: drag distance} (module docstring)
    "gls40_silicone": {1.5: "2 mm", 0.8: "2 mm"},
    "poly74_45_polyurethane": {1.5: "2 mm", 0.8: "2 mm"},
    "human_fingertip_oprisan2016_upper": {1.5: "1 mm", 0.8: "8 mm"},
    "human_fingertip_oprisan2016_lower": {1.5: "2.5 mm", 0.8: "2.5 mm"},
}
TEXTURES = ("fingertip_braille_slide", "fingertip_grating_slide")
LUMPED = {280: ("slide_280gf", "slide_reading_4p6N_280gf"), 340: ("slide_340gf", "slide_reading_4p6N_340gf")}
QUICK_REFINEMENT = 0.5  # [-] multiplies geometry.refinement in a quick run (element sizes x 2)

# study.csv columns: (header with unit, row key)
COLUMNS = (
    ("case", "case"), ("material", "material"), ("normal_load [gf]", "load_gf"), ("normal_force [N]", "P"),
    ("mu [-]", "mu"), ("drag [m]", "drag"),
    ("first_slip_t [s]", "first_slip_t"), ("first_slip_Q_over_P [-]", "first_slip_q"),
    ("gross_slip_t [s]", "gross_slip_t"), ("gross_slip_Q_over_P [-]", "gross_slip_q"),
    ("apparent_mu [-]", "apparent_mu"),
    ("stick_ratio_at_0.25 [-]", "stick_025"), ("stick_ratio_at_0.5 [-]", "stick_050"),
    ("stick_ratio_at_0.75 [-]", "stick_075"),
    ("cattaneo_mindlin_at_0.25 [-]", "cm_025"), ("cattaneo_mindlin_at_0.5 [-]", "cm_050"),
    ("cattaneo_mindlin_at_0.75 [-]", "cm_075"),
    ("max_shear_stress [Pa]", "max_shear"), ("max_mises_stress [Pa]", "max_mises"),
    ("friction_dissipation [J]", "dissipation"),
    ("lumped_regime_literal", "lumped_literal"), ("lumped_regime_reading", "lumped_reading"),
    ("n_dof [-]", "n_dof"), ("wall_time [s]", "wall_time"), ("status", "status"), ("run_dir", "run_dir"),
)
LEVELS = (0.25, 0.5, 0.75)


@dataclass
class SlideStudy:
    """What :func:`run_study` wrote and found."""

    out: Path
    rows: list[dict]
    textures: list[dict]
    lumped: dict
    lines: list[str]
    wall_time: float  # [s]
    failures: list[str] = field(default_factory=list)


def drag_cases(quick: bool = False) -> list:
    """The validated drag cases: skins x loads x coefficients (module docstring)."""
    base = load_case(DRAG_BASE)
    out = []
    for mat, drags in SKINS.items():
        for gf in LOADS_GF:
            for mu in MUS:
                drag = drags[mu]
                changes = {"material.name": mat, "indenter.mu": mu,
                           "indenter.normal.force": ["0 gf", f"{gf} gf", f"{gf} gf"],
                           "indenter.tangential.displacement": ["0 mm", "0 mm", drag],
                           "name": f"fingertip_slide_{mat}_{gf}gf_mu{mu:g}".replace(".", "p"),
                           "description": f"slide study: {mat}, {gf} gf, mu = {mu:g}, dragged {drag} at "
                                          f"{'1 mm/s' if drag == '2 mm' else 'constant speed'}"}
                if quick:
                    changes["geometry.refinement"] = base.geometry.refinement * QUICK_REFINEMENT
                out.append(base.replace(changes))
    return out


def study_plan(quick: bool = False) -> SweepPlan:
    """Every run of the study as one sweep plan (drags, textures, the lumped finger's cases)."""
    cases = drag_cases(quick)
    for name in TEXTURES:
        c = load_case(name)
        cases.append(c.replace({"geometry.refinement": c.geometry.refinement * QUICK_REFINEMENT}) if quick else c)
    for gf in LOADS_GF:
        cases += [load_case(n) for n in LUMPED[gf]]
    points = tuple(Point(i, {}, {}, c, case_hash(c), to_document(c)) for i, c in enumerate(cases))
    base = load_case(DRAG_BASE)
    return SweepPlan(name="slide_study", description="the FE fingertip dragged over a flat, braille dots and a grating",
                     source="<python>", base_name=base.name, base_source=DRAG_BASE, engine="fe", design="cases",
                     seed=None, fields=(), fixed={}, points=points, base_hash=case_hash(base), history=True)


def _at(entries, q):
    for e in entries or ():
        if abs(e["Q_over_muP"] - q) < 1e-9:
            return e["stick_ratio"]
    return None


def drag_row(case, summary: Mapping) -> dict:
    """One drag run's row (the COLUMNS keys) from its summary."""
    c = summary.get("contact") or {}
    first = c.get("first_slip_under_load") or {}
    gross = c.get("gross_slip") or {}
    sat = c.get("stick_ratio_at") or []
    row = {"case": case.name, "material": case.material.name,
           "load_gf": round(case.indenter.normal.force[1] / GF, 6), "P": case.indenter.normal.force[1],
           "mu": case.indenter.mu, "drag": case.indenter.tangential.displacement[-1],
           "first_slip_t": first.get("t_onset"), "first_slip_q": first.get("Q_over_P"),
           "gross_slip_t": gross.get("t_onset"), "gross_slip_q": gross.get("Q_over_P"),
           "apparent_mu": c.get("apparent_mu"),
           "max_shear": (c.get("max_shear_stress") or {}).get("stress"),
           "max_mises": (c.get("max_mises_stress") or {}).get("stress"),
           "dissipation": c.get("friction_dissipation"), "n_dof": summary.get("n_dof")}
    for q in LEVELS:
        key = f"{q:.2f}".replace("0.", "0").replace(".", "")
        row[f"stick_{key}"] = _at(sat, q)
        row[f"cm_{key}"] = float(np.sqrt(1.0 - q))
    return row


def run_study(out: Path, quick: bool = False, progress: Callable | None = None, figures: bool = True,
              overwrite: bool = False, **where) -> SlideStudy:
    """Run the study into ``out``: the sweep's runs and table, then ``study.csv``,
    ``study.json``, ``study.txt``, ``study_stick_ratio.png`` and ``study_textures.png``."""
    out = Path(out)
    plan = study_plan(quick)
    t0 = time.perf_counter()
    res = run_sweep(plan, out, progress=progress, figures=figures, history=True, overwrite=overwrite, **where)
    rows, textures, branches, failures = [], [], [], []
    lumped: dict = {}
    for p in plan.points:
        rec = res.records.get(p.index)
        if rec is None:
            continue
        case = p.case
        if rec["status"] != "ok":
            failures.append(f"{case.name}: {rec.get('error', '')}")
        run_dir = out / rec.get("run_dir", "")
        summary_path = run_dir / "summary.json"
        if not rec.get("run_dir") or not summary_path.is_file():
            continue
        s = json.loads(summary_path.read_text(encoding="utf-8"))
        if case.engine == "lumped":
            lumped[case.name] = s.get("regime")
            continue
        hist_path = run_dir / "history.h5"
        history = read_history(hist_path)[0] if hist_path.is_file() else None
        if case.name in TEXTURES:
            textures.append({"case": case.name, "history": history, "summary": s, "status": rec["status"]})
            continue
        row = drag_row(case, s)
        row.update({"wall_time": rec.get("wall_time"), "status": "ok" if rec["status"] == "ok" else "failed",
                    "run_dir": rec["run_dir"]})
        for gf in LOADS_GF:
            if abs(row["load_gf"] - gf) < 1e-6:
                literal, reading = LUMPED[gf]
                row["lumped_literal"], row["lumped_reading"] = literal, reading
        rows.append(row)
        if history is not None:
            branches.append((row, history))
    for r in rows:  # the lumped cases ran in the same plan: their regimes by name
        r["lumped_literal"] = lumped.get(r.get("lumped_literal"))
        r["lumped_reading"] = lumped.get(r.get("lumped_reading"))
    total = time.perf_counter() - t0
    lines = table_lines(rows, textures, lumped, quick) + [
        f"{len(plan.points)} runs, {total:.1f} s in all on {res.executor}"
        + (f" ({res.reused} complete from an earlier run)" if res.reused else "")
        + (f"; {len(failures)} failed" if failures else "")]
    write_csv(rows, out / "study.csv")
    write_json(out / "study.json", {
        "study": "slide", "quick": quick, "rows": rows, "lumped_regimes": lumped,
        "textures": [texture_row(t) for t in textures], "failures": failures, "wall_time": total,
        "units": {h.split(" [")[0]: h.split(" [")[1].rstrip("]") for h, _ in COLUMNS if " [" in h}})
    write_text(out / "study.txt", "\n".join(lines) + "\n")
    if branches:
        plot_study_stick_ratio(branches, out / "study_stick_ratio.png")
    done = [t for t in textures if t["history"] is not None]
    if done:
        plot_study_textures(done, out / "study_textures.png")
    return SlideStudy(out, rows, [texture_row(t) for t in textures], lumped, lines, total, failures)


def texture_row(t: Mapping) -> dict:
    """A texture slide's figures: the RF1 oscillation (peak to peak over the slide, after the first
    millimetre) [N], its mean [N], the S22 range under the skin at each sensor [Pa]."""
    h = t["history"]
    out = {"case": t["case"], "status": t["status"]}
    if h is None or h.contact is None:
        return out
    c = h.contact.scalars
    U1 = c["U1"]
    sliding = U1 >= U1.min() + 1e-3  # [m] past the first millimetre of the slide
    if sliding.sum() >= 2:
        out["RF1_peak_to_peak [N]"] = float(np.ptp(c["RF1"][sliding]))
        out["RF1_mean [N]"] = float(np.mean(c["RF1"][sliding]))
        for name, q in h.sensors.items():
            out[f"S22_{name}_range [Pa]"] = float(np.ptp(q["S22"][sliding]))
    return out


def write_csv(rows: Sequence[Mapping], path: Path) -> Path:
    """study.csv: the rows with the :data:`COLUMNS` headers (units in brackets)."""
    return write_table(rows, path, COLUMNS)


def _f(v, spec=".3g", none="-"):
    return none if v is None else format(v, spec)


def table_lines(rows, textures, lumped, quick: bool = False) -> list[str]:
    """The study's table: one line per drag run, then the textures and the lumped regimes."""
    head = (f"{'skin':34s} {'load':>6s} {'mu':>4s} {'1st slip Q/P':>12s} {'gross t [s]':>11s} {'gross Q/P':>9s} "
            f"{'app. mu':>7s} {'SR .25/.5/.75 (CM .87/.71/.50)':>31s} {'max Mises [kPa]':>15s}  lumped finger")
    lines = [f"slide study{' (quick mesh)' if quick else ''}: the FE fingertip pressed onto a flat and dragged "
             "(stick ratio SR = stuck / contact width; CM = 2D Cattaneo-Mindlin)", head, "-" * len(head)]
    for r in sorted(rows, key=lambda r: (r["material"], r["load_gf"], -r["mu"])):
        sr = "/".join(_f(r.get(f"stick_{k}"), ".2f") for k in ("025", "050", "075"))
        lum = f"{r.get('lumped_literal') or '-'} (Table 1 literal), {r.get('lumped_reading') or '-'} (4.6 N reading)"
        lines.append(f"{r['material']:34s} {r['load_gf']:4.0f}gf {r['mu']:4.2g} {_f(r['first_slip_q']):>12s} "
                     f"{_f(r['gross_slip_t']):>11s} {_f(r['gross_slip_q']):>9s} {_f(r['apparent_mu']):>7s} "
                     f"{sr:>31s} {_f(None if r['max_mises'] is None else r['max_mises'] / 1e3, '.4g'):>15s}  {lum}"
                     + ("" if r["status"] == "ok" else "  [failed]"))
    for t in textures:
        tr = texture_row(t)
        lines.append(f"texture {t['case']}: RF1 {_f(tr.get('RF1_mean [N]'))} N mean, "
                     f"{_f(tr.get('RF1_peak_to_peak [N]'))} N peak to peak over the slide"
                     + "".join(f"; S22 at {k[4:-len('_range [Pa]')]} range {_f(v / 1e3)} kPa"
                               for k, v in tr.items() if k.startswith("S22_")))
    lines.append("lumped finger regimes: " + ", ".join(f"{k}: {v}" for k, v in sorted(lumped.items())))
    return lines


def study_names() -> tuple[str, ...]:
    return ("slide",)


def check_name(name: str) -> None:
    if name not in study_names():
        raise CaseError("study", name, "slide")

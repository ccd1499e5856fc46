r"""The skin-recovery study: a fixed set of shipped cases run together, tabulated and set beside the
findings of the paper they follow.

``skin_recovery`` (J.-J. Cabibihan, M. K. Abu Basha, K. Sadasivuni, "Recovery behavior of
artificial skin materials after object contact", ICSR 2016, LNCS 9979,
doi:10.1007/978-3-319-47437-3_44): the FE fingertip under the paper's creep protocol,
materials {GLS 40 silicone, Poly 74-45 polyurethane} x skin thickness {1, 3, 5} mm, the six
shipped cases ``skin_recovery_<material>_<t>mm``. From each run's summary
(:func:`fingersim.post.fe_metrics.study_row`): the recovery time for both readings of the
reference instant (LE22 at unloading start, 6 s, and at release, 7 s), the residual LE22 10 s
after release, the largest |LE22| and the LE22 change over the hold (creep).

The paper's findings are qualitative; they are judged here with explicit thresholds (stated in
:data:`CRITERIA` and printed with the table), so that "reproduced" means something checkable:

* silicone, "full recovery within ~1 s of release": recovery time (release reading) <= 1.2 s;
* silicone, "negligible residual strain at 10 s": |residual LE22| < 0.05 % (a tenth of the
  polyurethane's);
* polyurethane, "creeps visibly during the hold": |LE22 change over the hold| >= 5 % of the
  largest |LE22|;
* polyurethane, "about 0.5 % residual strain 10 s after release": 0.25 % <= |residual| <= 1 %.

A study is a sweep (:mod:`fingersim.sweep`): ``skin_recovery`` is the shipped sweep file
``data/sweeps/skin_recovery.toml``, a grid over ``material.name`` x ``geometry.skin_thickness`` on
the 3 mm silicone case, whose run cases are the six shipped ``skin_recovery_*`` cases (same name, same
fields; only the description differs). The runs go to a Dask cluster (a local one by default),
each into ``<out>/runs/<case hash>/``, with the sweep's ``results.parquet``/``results.csv``; a
rerun into the same directory reuses the complete runs. ``quick`` divides the mesh refinement by
2 (element sizes x 2) for a smoke run; the protocol is never shortened, since the recovery is
read over the whole 10 s after release.
"""
from __future__ import annotations

import csv
import io
import json
import logging
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Mapping, Sequence

from fingersim.api import load_case
from fingersim.case.toml import read_toml
from fingersim.errors import CaseError
from fingersim.post.fe_metrics import study_row
from fingersim.post.fe_plots import study_figure
from fingersim.results.io import write_json, write_text
from fingersim.sweep import parse_sweep, run_sweep, shipped_sweep_path

log = logging.getLogger(__name__)

SILICONE = "gls40_silicone"
POLYURETHANE = "poly74_45_polyurethane"
THICKNESSES_MM = (1, 3, 5)
STUDIES: dict[str, list[str]] = {
    "skin_recovery": [f"skin_recovery_{m}_{t}mm" for m in (SILICONE, POLYURETHANE) for t in THICKNESSES_MM],
}
STUDY_SWEEPS = {"skin_recovery": "skin_recovery"}  # the shipped sweep file of each study
QUICK_REFINEMENT = 0.5  # [-] multiplies geometry.refinement in a quick run (element sizes x 2)
PRIMARY_SENSOR = "surface"  # the node below the plate: the study table's row

PAPER_FINDINGS = {
    SILICONE: "full recovery within ~1 s of release; negligible residual strain at 10 s",
    POLYURETHANE: "visible creep during the hold (1-6 s); ~0.5 % residual strain 10 s after release",
}
CRITERIA = {
    "silicone_recovery_max": 1.2,  # [s] recovery time (release reading) counted as "within ~1 s"
    "silicone_residual_max": 5e-4,  # [-] |residual LE22| counted as negligible
    "creep_fraction_min": 0.05,  # [-] |hold creep| / max |LE22| counted as visible creep
    "polyurethane_residual_range": (2.5e-3, 1e-2),  # [-] |residual LE22| counted as "about 0.5 %"
}

# study.csv columns: (header with unit, row key)
COLUMNS = (
    ("case", "case"), ("material", "material"), ("sensor", "sensor"),
    ("skin_thickness [m]", "skin_thickness"),
    ("recovery_time_unload_start [s]", "recovery_time_unload_start"),
    ("recovery_time_release [s]", "recovery_time_release"),
    ("residual_LE22_10s_after_release [-]", "residual_LE22"),
    ("max_abs_LE22 [-]", "max_abs_LE22"),
    ("creep_LE22_hold [-]", "creep_LE22_hold"),
    ("n_dof [-]", "n_dof"),
    ("wall_time [s]", "wall_time"),
    ("status", "status"),
    ("run_dir", "run_dir"),
)


@dataclass
class StudyResult:
    """Rows of the primary sensor (one per case), rows of every sensor, the verdicts, the text."""

    name: str
    out: Path
    rows: list[dict]  # one per case, PRIMARY_SENSOR
    sensor_rows: list[dict]  # one per case and sensor
    verdicts: list[str]
    lines: list[str]
    wall_time: float  # [s] whole study
    failures: list[str] = field(default_factory=list)


def study_plan(name: str, quick: bool = False):
    """The study's sweep plan, every case validated (quick: meshes coarsened by QUICK_REFINEMENT)."""
    if name not in STUDIES:
        raise CaseError("study", name, f"one of: {', '.join(STUDIES)}")
    path = shipped_sweep_path(STUDY_SWEEPS[name])
    data = read_toml(path, "sweep file")
    if quick:
        base = load_case(data["base"])
        data.setdefault("set", {})["geometry.refinement"] = base.geometry.refinement * QUICK_REFINEMENT
    return parse_sweep(data, source=str(path), root=path.parent)


def study_cases(name: str, quick: bool = False):
    """The validated cases of a study, in the order of :data:`STUDIES`."""
    return [p.case for p in study_plan(name, quick).points]


def run_study(name: str, out: Path, quick: bool = False, progress: Callable | None = None,
              figures: bool = True, overwrite: bool = False, history: bool = False, **where) -> StudyResult:
    """Run the study's sweep into ``out`` and write ``study.csv``, ``study_sensors.csv``,
    ``study.json``, ``study.txt`` and ``study.png`` there, beside the sweep's table and run
    directories.

    ``progress`` gets a :class:`fingersim.sweep.SweepProgress`; ``where`` chooses the cluster as
    for :func:`fingersim.sweep.run_sweep` (default: a local cluster, one worker per core);
    ``overwrite`` replaces another sweep in ``out`` and ``history`` writes each run's history
    and fields besides its summary and figures (as there). A run that fails numerically is written up to its last converged increment and tabulated with its
    status; the others go on.
    """
    out = Path(out)
    plan = study_plan(name, quick)
    t_study = time.perf_counter()
    res = run_sweep(plan, out, progress=progress, figures=figures, history=history, overwrite=overwrite, **where)
    rows: list[dict] = []
    sensor_rows: list[dict] = []
    failures: list[str] = []
    for p in plan.points:
        rec = res.records.get(p.index)
        if rec is None:
            continue
        case = p.case
        status = "ok" if rec["status"] == "ok" else f"failed: {rec.get('error', '')}"
        if rec["status"] != "ok":
            failures.append(f"{case.name}: {rec.get('error', '')}")
            log.error("study %s: %s failed: %s", name, case.name, rec.get("error"))
        summary_path = out / rec.get("run_dir", "") / "summary.json"
        if not rec.get("run_dir") or not summary_path.is_file():
            continue  # failed before it had anything to write
        s = json.loads(summary_path.read_text(encoding="utf-8"))
        for sensor in s.get("sensors", {}):
            r = study_row(s, material=case.material.name, skin_thickness=case.geometry.skin_thickness, sensor=sensor)
            r.update({"case": case.name, "n_dof": s.get("n_dof"), "wall_time": rec.get("wall_time"),
                      "status": status, "run_dir": rec["run_dir"]})
            sensor_rows.append(r)
            if sensor == PRIMARY_SENSOR:
                rows.append(r)
    verdicts = judge(rows)
    total = time.perf_counter() - t_study
    title = f"skin-recovery study ({'quick mesh, ' if quick else ''}substitute materials), both sensors"
    lines = table_lines(rows, quick=quick) + [""] + verdicts
    lines.append(f"{len(rows)} runs, {total:.1f} s in all on {res.executor}"
                 + (f" ({res.reused} complete from an earlier run)" if res.reused else "")
                 + (f"; {len(failures)} failed" if failures else ""))
    write_csv(rows, out / "study.csv")
    write_csv(sensor_rows, out / "study_sensors.csv")
    write_json(out / "study.json", {"study": name, "quick": quick, "criteria": CRITERIA, "paper_findings": PAPER_FINDINGS,
                                    "rows": rows, "sensor_rows": sensor_rows, "verdicts": verdicts,
                                    "failures": failures, "wall_time": total,
                                    "units": {h.split(" [")[0]: h.split(" [")[1].rstrip("]")
                                              for h, _ in COLUMNS if " [" in h}})
    write_text(out / "study.txt", "\n".join(lines) + "\n")
    if sensor_rows:
        study_figure(sensor_rows, out / "study.png", title=title)
    return StudyResult(name, out, rows, sensor_rows, verdicts, lines, total, failures)


# ---------------------------------------------------------------------------------------------
# tables and verdicts
# ---------------------------------------------------------------------------------------------

def csv_text(rows: Sequence[Mapping], columns: Sequence[tuple[str, str]] = COLUMNS, spec: str = ".9g") -> str:
    """The rows as CSV text with the ``columns`` headers (header with its unit in brackets, row
    key; default :data:`COLUMNS`), floats as ``spec``; a missing value (not recovered, not
    reached) = empty cell."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow([h for h, _ in columns])
    for r in rows:
        w.writerow(["" if r.get(k) is None else (format(r[k], spec) if isinstance(r[k], float) else r[k])
                    for _, k in columns])
    return buf.getvalue()


def write_csv(rows: Sequence[Mapping], path: Path, columns: Sequence[tuple[str, str]] = COLUMNS) -> Path:
    """:func:`csv_text` of the rows, written atomically to ``path``."""
    write_text(path, csv_text(rows, columns))
    return Path(path)


def read_csv(path: Path) -> list[dict]:
    """study.csv back as rows keyed like :func:`study_row` (floats, None for empty cells)."""
    keys = dict(COLUMNS)
    out = []
    with open(path, newline="", encoding="utf-8") as fh:
        for rec in csv.DictReader(fh):
            row = {}
            for h, v in rec.items():
                k = keys[h]
                if k in ("case", "material", "sensor", "status", "run_dir"):
                    row[k] = v
                else:
                    row[k] = None if v == "" else float(v)
            out.append(row)
    return out


def _fmt(v, factor: float = 1.0, spec: str = ".3g", none: str = "not rec.") -> str:
    return none if v is None else format(factor * v, spec)


def table_lines(rows: Sequence[Mapping], quick: bool = False) -> list[str]:
    """The study table, one line per run, the paper's finding for the material beside it."""
    head = (f"{'material':24s} {'t [mm]':>6s} {'rec. 6 s [s]':>12s} {'rec. 7 s [s]':>12s} "
            f"{'resid. [%]':>10s} {'max [%]':>8s} {'creep [%]':>9s} {'wall [s]':>8s}  the paper reports")
    lines = [f"skin-recovery study (Cabibihan, Abu Basha & Sadasivuni 2016){' (quick mesh)' if quick else ''}: "
             f"LE22 at the '{PRIMARY_SENSOR}' node; "
             "recovery time after release (10 % of |LE22| at 6 s or at 7 s), residual LE22 10 s after "
             "release, max |LE22|, LE22 change over the 1-6 s hold", head, "-" * len(head)]
    last = None
    for r in sorted(rows, key=lambda r: (r["material"], r["skin_thickness"])):
        mat = r["material"]
        finding = PAPER_FINDINGS.get(mat, "") if mat != last else ""
        last = mat
        lines.append(
            f"{mat:24s} {1e3 * r['skin_thickness']:6.3g} {_fmt(r['recovery_time_unload_start']):>12s} "
            f"{_fmt(r['recovery_time_release']):>12s} {_fmt(r['residual_LE22'], 100, '.3g', 'n/a'):>10s} "
            f"{_fmt(r['max_abs_LE22'], 100, '.2f', 'n/a'):>8s} {_fmt(r['creep_LE22_hold'], 100, '.3f', 'n/a'):>9s} "
            f"{_fmt(r.get('wall_time'), 1, '.2f', 'n/a'):>8s}  {finding}")
    lines.append("'not rec.': |LE22| still above the threshold at the end of the run (17 s)")
    return lines


def judge(rows: Sequence[Mapping]) -> list[str]:
    """One sentence per finding of the paper: reproduced at every thickness, or not, with the numbers."""
    c = CRITERIA
    by = {m: sorted((r for r in rows if r["material"] == m), key=lambda r: r["skin_thickness"])
          for m in (SILICONE, POLYURETHANE)}
    out: list[str] = []

    def at(rs, key, factor=1.0, spec=".3g", unit="s"):
        return ", ".join(f"{_fmt(r[key], factor, spec, 'not recovered')}"
                         f"{'' if r[key] is None else ' ' + unit} at {1e3 * r['skin_thickness']:g} mm" for r in rs)

    si = by[SILICONE]
    if si:
        rec = [r["recovery_time_release"] for r in si]
        ok = all(v is not None and v <= c["silicone_recovery_max"] for v in rec)
        out.append(f"silicone, 'full recovery within ~1 s of release': {'reproduced' if ok else 'NOT reproduced'} "
                   f"(recovery time, release reading: {at(si, 'recovery_time_release')}; "
                   f"criterion <= {c['silicone_recovery_max']:g} s).")
        res = [abs(r["residual_LE22"]) if r["residual_LE22"] is not None else None for r in si]
        ok = all(v is not None and v < c["silicone_residual_max"] for v in res)
        out.append(f"silicone, 'negligible residual strain at 10 s': {'reproduced' if ok else 'NOT reproduced'} "
                   f"(residual LE22: {at(si, 'residual_LE22', 100, '.2g', '%')}; criterion < "
                   f"{100 * c['silicone_residual_max']:g} %).")
    pu = by[POLYURETHANE]
    if pu:
        frac = [abs(r["creep_LE22_hold"]) / r["max_abs_LE22"] if r["creep_LE22_hold"] is not None
                and r["max_abs_LE22"] else 0.0 for r in pu]
        ok = all(f >= c["creep_fraction_min"] for f in frac)
        fr = ", ".join(f"{100 * f:.0f} % at {1e3 * r['skin_thickness']:g} mm" for f, r in zip(frac, pu))
        out.append(f"polyurethane, 'visible creep during the hold': {'reproduced' if ok else 'NOT reproduced'} "
                   f"(LE22 change over the hold, as a share of max |LE22|: {fr}; criterion >= "
                   f"{100 * c['creep_fraction_min']:g} %).")
        lo, hi = c["polyurethane_residual_range"]
        res = [abs(r["residual_LE22"]) if r["residual_LE22"] is not None else None for r in pu]
        inside = [v is not None and lo <= v <= hi for v in res]
        word = "reproduced" if all(inside) else ("partly reproduced" if any(inside) else "NOT reproduced")
        sentence = (f"polyurethane, '~0.5 % residual strain 10 s after release': {word} (residual LE22: "
                    f"{at(pu, 'residual_LE22', 100, '.2f', '%')}; criterion {100 * lo:g}-{100 * hi:g} %).")
        if not all(inside):
            low = [f"{1e3 * r['skin_thickness']:g} mm" for r, v in zip(pu, res) if v is not None and v < lo]
            high = [f"{1e3 * r['skin_thickness']:g} mm" for r, v in zip(pu, res) if v is not None and v > hi]
            parts = ([f"below that band at {', '.join(low)}"] if low else []) + ([f"above it at {', '.join(high)}"] if high else [])
            sentence += (f" The substitute parameters do not reproduce the paper's ~0.5 % at every thickness: the "
                         f"residual is {' and '.join(parts)} ({100 * lo:g}-{100 * hi:g} %), and it falls with the skin thickness (a thicker skin "
                         "strains less under the same 10 N), where the paper reports about the same residual at "
                         "1, 3 and 5 mm. The paper's own material parameters (its Tables 1-2, not in the text we "
                         "could obtain) are needed to say more.")
        out.append(sentence)
        if si:
            faster = all(_faster(s, p) for s, p in zip(si, pu))
            out.append(f"ordering: the silicone recovers {'faster than' if faster else 'NOT always faster than'} the "
                       "polyurethane at every thickness (both readings), as the paper reports.")
    return out


def _faster(si: Mapping, pu: Mapping) -> bool:
    """Silicone recovers no later than polyurethane in both readings (not recovered = infinitely late)."""
    inf = float("inf")
    for key in ("recovery_time_unload_start", "recovery_time_release"):
        a = inf if si[key] is None else si[key]
        b = inf if pu[key] is None else pu[key]
        if not a <= b or a == inf:
            return False
    return True

r"""The delay compensation against sensor depth on the published creep protocol.

The protocol is the one of the shipped cases ``skin_recovery_<material>_5mm`` (Cabibihan, Abu Basha
& Sadasivuni 2016, ICSR: plate force 0 -> 10 N over 0-1 s, hold to 6 s, release over 6-7 s, free
recovery to 17 s). Each material's 5 mm case runs once with point sensors on the axis (x = 0) at
the given depths below the skin's apex (y = bone height + t - depth; 5 mm is on the bone). Each
sensor's LE22 history is resampled to a uniform step (the smallest FE increment, linear
interpolation, at most 1 ms: the
reading of the history the filter is exact for) and compensated with
:class:`fingersim.sensing.Compensator` on the material's own Prony series.

Calibration
-----------
Both signals are mapped to the plate force by :func:`fingersim.sensing.calibrate` (a least-squares
static gain) on a segment of a hold:

* ``calibration="protocol"`` (default): the last half of the protocol's own hold (3.5-6 s), the
  same run the metrics are read from. The calibration run *is* the protocol, which favours both
  signals on the hold.
* ``calibration="static"``: a separate run of the same case and sensors, 0 -> 10 N over 0-1 s then
  held for ``STATIC_HOLD`` (four times the longest relaxation time, at least 20 s), calibrated on
  its last tenth: the honest alternative, a gain known before the protocol is run.

The raw strain ("before") and the compensated signal ("after") each get their own gain, so that
both estimate the load in newtons.

Metrics (per material, depth, and before / after)
-------------------------------------------------
``P(t)`` is the plate's reaction ``RF2`` [N] (the true load), ``s(t)`` the calibrated estimate
[N]; ``ref = s(t_unload_start)``, the estimate at the end of the hold:

* ``t90_lag [s]``: ``t(s first reaches 0.9 ref) - t(P first reaches 0.9 P(t_unload_start))``, the
  loading delay against the load's own 90 % crossing (0.9 s on the protocol's ramp): 0 for a
  perfect estimate, ``tau ln 10`` for a first-order lag of a step;
* ``t10_lag [s]``: ``t(s first falls below 0.1 ref after t_unload_start) - t(P does the same)``
  (6.9 s on the protocol), the release delay likewise;
* ``peak_error [-]``: ``max_t |s - P| / max_t |P|`` over the whole protocol;
* ``recovery_time [s]``: the study's recovery metric
  (:func:`fingersim.post.fe_metrics.recovery_time`): the time after the release (7 s) at which
  ``|s|`` falls, and stays, below 10 % of ``|s(t_ref)|``, for the study's two readings of the
  reference, ``unload_start`` (6 s: the hold-end value) and ``release`` (7 s). The ``release``
  reading is ill-posed for a good estimate: the compensated signal at release is ideally zero,
  so its threshold is 10 % of a residual; the ``unload_start`` reading is the one compared.

Every crossing is read on the linear interpolant of the uniform samples; a signal that never
crosses gives ``None`` (NaN in the CSV).

What the filter can and cannot undo
-----------------------------------
The filter is exact for the 1D Prony solid. The FE sensor under a plate is not a 1D solid: the
geometry, the growing contact, finite strain and the bone make its strain a 2D, nonlinear function
of the load history. What remains after the compensation is that model mismatch; it is reported
as measured, nothing is tuned.
"""
from __future__ import annotations

import math
import time
from pathlib import Path
from typing import Sequence

import numpy as np

from fingersim.api import load_case, run
from fingersim.post.fe_metrics import recovery_time
from fingersim.post.figures import pyplot, save_png
from fingersim.results.io import write_text
from fingersim.sensing import Compensator, calibrate, prony_ratios
from fingersim.studies.skin_recovery import csv_text

MATERIALS = ("gls40_silicone", "poly74_45_polyurethane")
DEPTHS_MM = (1, 2, 3, 4, 5)
QUICK_REFINEMENT = 0.5  # [-] multiplies geometry.refinement in a quick run (element sizes x 2)
CALIBRATIONS = ("protocol", "static")
STATIC_HOLD_MIN = 20.0  # [s] the static calibration's hold, at least
MAX_SAMPLES = 2_000_000  # the uniform resampling's cap (the step is raised to keep below it)
MAX_DT = 1e-3  # [s] the uniform step, at most (the FE's smallest increment if smaller)

# compensation.csv columns: (header with unit, row key)
COLUMNS = (
    ("material", "material"), ("depth [m]", "depth"), ("sensor_y [m]", "sensor_y"),
    ("calibration", "calibration"), ("dt [s]", "dt"),
    ("gain_raw [N]", "gain_raw"), ("gain_compensated [N]", "gain_compensated"),
    ("t90_lag_raw [s]", "t90_lag_raw"), ("t90_lag_compensated [s]", "t90_lag_compensated"),
    ("t10_lag_raw [s]", "t10_lag_raw"), ("t10_lag_compensated [s]", "t10_lag_compensated"),
    ("peak_error_raw [-]", "peak_error_raw"), ("peak_error_compensated [-]", "peak_error_compensated"),
    ("recovery_time_unload_start_raw [s]", "recovery_time_unload_start_raw"),
    ("recovery_time_unload_start_compensated [s]", "recovery_time_unload_start_compensated"),
    ("recovery_time_release_raw [s]", "recovery_time_release_raw"),
    ("recovery_time_release_compensated [s]", "recovery_time_release_compensated"),
    ("max_abs_LE22 [-]", "max_abs_LE22"), ("wall_time [s]", "wall_time"),
)
UNITS = {key: head[head.index("[") + 1: head.index("]")] for head, key in COLUMNS if "[" in head}


# ----------------------------------------------------------------------------------------------
# the metrics (on any sampled signal)
# ----------------------------------------------------------------------------------------------

def first_crossing(t, y, level: float, t_from: float = -math.inf, *, rising: bool = True) -> float | None:
    """The first time >= ``t_from`` at which ``y`` reaches ``level`` (``rising``: y >= level, else
    y <= level), on the linear interpolant of the samples; ``None`` if it never does."""
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    if t_from > t[0]:
        if t_from > t[-1]:
            return None
        y0 = float(np.interp(t_from, t, y))
        keep = t > t_from
        t = np.concatenate([[t_from], t[keep]])
        y = np.concatenate([[y0], y[keep]])
    d = (y - level) if rising else (level - y)
    hit = np.flatnonzero(d >= 0.0)
    if not len(hit):
        return None
    k = int(hit[0])
    if k == 0:
        return float(t[0])
    a, b = d[k - 1], d[k]  # a < 0 <= b
    return float(t[k - 1] + (t[k] - t[k - 1]) * (-a) / (b - a))


def t90_lag(t, signal, load, t_ref: float, fraction: float = 0.9) -> float | None:
    """[s] t(signal first reaches ``fraction`` of signal(t_ref)) - t(load first reaches
    ``fraction`` of load(t_ref)). Signs are normalised by the reference values."""
    s = np.asarray(signal, dtype=float) / float(np.interp(t_ref, t, signal))
    p = np.asarray(load, dtype=float) / float(np.interp(t_ref, t, load))
    ts, tp = first_crossing(t, s, fraction), first_crossing(t, p, fraction)
    return None if ts is None or tp is None else ts - tp


def t10_lag(t, signal, load, t_ref: float, fraction: float = 0.1) -> float | None:
    """[s] t(signal first falls to ``fraction`` of signal(t_ref), after t_ref) - the same for the
    load: the release delay."""
    s = np.asarray(signal, dtype=float) / float(np.interp(t_ref, t, signal))
    p = np.asarray(load, dtype=float) / float(np.interp(t_ref, t, load))
    ts = first_crossing(t, s, fraction, t_ref, rising=False)
    tp = first_crossing(t, p, fraction, t_ref, rising=False)
    return None if ts is None or tp is None else ts - tp


def peak_error(estimate, load) -> float:
    """[-] max |estimate - load| / max |load| over the samples."""
    e = np.asarray(estimate, dtype=float)
    p = np.asarray(load, dtype=float)
    return float(np.max(np.abs(e - p)) / np.max(np.abs(p)))


def recovery(t, signal, t_release: float, t_ref: float, fraction: float = 0.1) -> float | None:
    """[s] the study's recovery time (:func:`fingersim.post.fe_metrics.recovery_time`) of a signal:
    after ``t_release``, |signal| falls and stays below ``fraction`` x |signal(t_ref)|."""
    return recovery_time(t, signal, t_release, t_ref, fraction).time


def uniform(t, y, max_dt: float = MAX_DT, max_samples: int = MAX_SAMPLES) -> tuple[np.ndarray, np.ndarray, float]:
    """(t_u, y_u, dt): ``y`` resampled by linear interpolation to a uniform step, the smallest of
    the samples' steps or ``max_dt`` if smaller (raised to keep at most ``max_samples``)."""
    t = np.asarray(t, dtype=float)
    span = float(t[-1] - t[0])
    dt = max(min(float(np.min(np.diff(t))), max_dt), span / (max_samples - 1))
    n = int(math.ceil(span / dt - 1e-9)) + 1
    dt = span / (n - 1)
    tu = t[0] + dt * np.arange(n)
    tu[-1] = t[-1]
    return tu, np.interp(tu, t, y), dt


# ----------------------------------------------------------------------------------------------
# the runs
# ----------------------------------------------------------------------------------------------

def sensor_name(depth_mm: float) -> str:
    return f"depth_{depth_mm:g}mm"


def sensor_case(material: str, thickness: str, depths_mm: Sequence[float], quick: bool):
    """The shipped case of ``material`` and ``thickness`` with one sensor on the axis per depth."""
    case = load_case(f"skin_recovery_{material}_{thickness.replace(' ', '')}")
    top = _apex(case)
    sensors = {sensor_name(d): ["0 m", f"{top - 1e-3 * d!r} m"] for d in depths_mm}
    changes = {"output.sensors": sensors}
    if quick:
        changes["geometry.refinement"] = case.geometry.refinement * QUICK_REFINEMENT
    return case.replace(changes)


def _apex(case) -> float:
    """[m] y of the skin's apex on the axis: the bone's height plus the skin thickness (checked
    against the mesh's ``surface`` sensor when the run comes back)."""
    return float(case.geometry.bone_height) + float(case.geometry.skin_thickness)


def static_case(case):
    """The static calibration run of a sensor case: its peak force reached over its loading ramp,
    then held for four times the material's longest relaxation time (at least STATIC_HOLD_MIN)."""
    _, tau = prony_ratios(case.material.name)
    t_ramp = float(case.plate.time[1])
    peak = float(max(case.plate.force))
    hold = max(STATIC_HOLD_MIN, 4.0 * float(np.max(tau)))
    end = t_ramp + hold
    return case.replace({"plate.time": ["0 s", f"{t_ramp!r} s", f"{end!r} s"],
                         "plate.force": ["0 N", f"{peak!r} N", f"{peak!r} N"], "procedure.duration": f"{end!r} s",
                         "name": f"{case.name}_static"})


def _record(result, names: Sequence[str]) -> tuple[np.ndarray, np.ndarray, dict[str, np.ndarray]]:
    h = result.history
    return (np.asarray(h.t, float), np.asarray(h.plate_RF2, float),
            {n: np.asarray(h.sensors[n]["LE22"], float) for n in names})


def compensation_report(materials: Sequence[str] = MATERIALS, thickness: str = "5 mm",
                        depths_mm: Sequence[float] = DEPTHS_MM, quick: bool = False,
                        calibration: str = "protocol") -> list[dict]:
    """One row per material and depth (keys: :data:`COLUMNS`, SI units in :data:`UNITS`): the
    metrics of the module docstring for the calibrated raw strain and the compensated signal.
    ``quick`` halves the mesh refinement; ``calibration`` is ``"protocol"`` or ``"static"``."""
    if calibration not in CALIBRATIONS:
        raise ValueError(f"calibration {calibration!r}: one of {CALIBRATIONS}")
    rows: list[dict] = []
    for material in materials:
        case = sensor_case(material, thickness, depths_mm, quick)
        names = [sensor_name(d) for d in depths_mm]
        t0 = time.perf_counter()
        res = run(case)
        wall = time.perf_counter() - t0
        surface = res.mesh.nodes[res.mesh.sensors["surface"]]
        if abs(float(surface[1]) - _apex(case)) > 1e-9 or abs(float(surface[0])) > 1e-12:
            raise RuntimeError(f"{case.name}: the surface sensor is at {surface.tolist()}, not at the apex "
                               f"(0, {_apex(case)})")
        t, P, le = _record(res, names)
        ph = case.plate.phases()
        t_load_end, t_unload, t_release = ph.t_load_end, ph.t_unload_start, case.release_time()
        fraction = case.recovery.fraction
        tu, Pu, dt = uniform(t, P)
        if calibration == "static":
            t1 = time.perf_counter()
            sres = run(static_case(case))
            wall += time.perf_counter() - t1
            ts, Ps, les = _record(sres, names)
            ts_u, Ps_u, dts = uniform(ts, Ps)
            seg_s = ts_u >= ts_u[-1] - 0.1 * (ts_u[-1] - float(case.plate.time[1]))
        else:
            seg = (tu >= 0.5 * (t_load_end + t_unload)) & (tu <= t_unload)
        for d, n in zip(depths_mm, names):
            node = res.mesh.sensors[n]
            _, xu, _ = uniform(t, le[n])
            comp = Compensator(material, dt).run(xu)
            if calibration == "static":
                _, xs, _ = uniform(ts, les[n])
                cs = Compensator(material, dts).run(xs)
                g_raw = calibrate(Ps_u[seg_s], xs[seg_s])
                g_comp = calibrate(Ps_u[seg_s], cs[seg_s])
            else:
                g_raw = calibrate(Pu[seg], xu[seg])
                g_comp = calibrate(Pu[seg], comp[seg])
            row = {"material": material, "depth": 1e-3 * float(d), "sensor_y": float(res.mesh.nodes[node, 1]),
                   "calibration": calibration, "dt": dt, "gain_raw": g_raw, "gain_compensated": g_comp,
                   "max_abs_LE22": float(np.max(np.abs(le[n]))), "wall_time": wall}
            for kind, sig in (("raw", g_raw * xu), ("compensated", g_comp * comp)):
                row[f"t90_lag_{kind}"] = t90_lag(tu, sig, Pu, t_unload)
                row[f"t10_lag_{kind}"] = t10_lag(tu, sig, Pu, t_unload)
                row[f"peak_error_{kind}"] = peak_error(sig, Pu)
                row[f"recovery_time_unload_start_{kind}"] = recovery(tu, sig, t_release, t_unload, fraction)
                row[f"recovery_time_release_{kind}"] = recovery(tu, sig, t_release, t_release, fraction)
            rows.append(row)
    return rows


# ----------------------------------------------------------------------------------------------
# the files
# ----------------------------------------------------------------------------------------------

def table_text(rows: Sequence[dict]) -> str:
    """compensation.csv's text: one row per material and depth, headers with units, None empty."""
    return csv_text(rows, COLUMNS, ".6g")


PANELS = (("t90_lag", "t90 lag after the load [s]", "loading delay (90 %)"),
          ("peak_error", "max |estimate - load| / max load [-]", "peak error over the protocol"),
          ("recovery_time_unload_start", "recovery time [s]", "recovery (10 % of the hold-end value)"))


def write_report(rows: Sequence[dict], out: str | Path) -> list[Path]:
    """Write ``compensation.csv`` and ``compensation.png`` (before / after against depth) into
    ``out``, each atomically. Returns their paths."""
    out = Path(out)
    rows = list(rows)
    if not rows:
        raise ValueError("write_report: no rows")
    csv_path = out / "compensation.csv"
    write_text(csv_path, table_text(rows))
    plt = pyplot()
    fig, axes = plt.subplots(1, len(PANELS), figsize=(13.0, 4.0))
    materials = list(dict.fromkeys(r["material"] for r in rows))
    for ax, (key, ylabel, head) in zip(axes, PANELS):
        for i, m in enumerate(materials):
            rs = sorted((r for r in rows if r["material"] == m), key=lambda r: r["depth"])
            x = [1e3 * r["depth"] for r in rs]
            for kind, style, mark in (("raw", "--", "o"), ("compensated", "-", "s")):
                y = [np.nan if r.get(f"{key}_{kind}") is None else r[f"{key}_{kind}"] for r in rs]
                ax.plot(x, y, style, marker=mark, color=f"C{i}", label=f"{m}, {kind}")
        ax.axhline(0.0, color="0.6", lw=0.8)
        ax.set_xlabel("sensor depth below the apex [mm] (5: on the bone)")
        ax.set_ylabel(ylabel)
        ax.set_title(head, fontsize=10)
    axes[0].legend(fontsize=7)
    fig.suptitle(f"delay compensation against depth, 17 s creep protocol (calibration: {rows[0]['calibration']})",
                 fontsize=10)
    fig.tight_layout()
    png = save_png(fig, out / "compensation.png")
    return [csv_path, png]

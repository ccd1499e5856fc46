r"""Metrics of an FE run of the creep-recovery protocol: recovery times, residual strain.

The protocol and the recovery criterion are those of Cabibihan, Abu Basha & Sadasivuni (2016),
"Recovery behavior of artificial skin materials after object contact", ICSR 2016, LNCS 9979.

The protocol (times read off the load amplitude table, :meth:`Protocol.from_amplitude`; default
the paper's): the plate force ramps up over ``[0, t_load_end]``, holds to ``t_unload_start``, ramps
down to zero at ``t_release``, and the skin recovers freely to ``t_end``.

Recovery time (the paper: "from the instant that the load was released at T = 7 s ... the cut-off
criteria were set to be at 10 % of the strains at the instant when the load was released")::

    threshold = fraction * |LE22(t_ref)|
    t_rec     = min { t >= t_release : |LE22(s)| < threshold for all s in (t, t_end] }
    recovery_time = t_rec - t_release                                        [s]

with ``LE22`` interpolated linearly between increments (the crossing is found on the linear
interpolant: ``s = (|a| - threshold) / (|a| - sign(a) b)`` on a segment from ``a`` to ``b``).
"Stays below" can only be judged up to the end of the run. The paper does not say which instant
"the load was released" is (unloading runs from 6 s to 7 s), so both readings are reported:

* ``"unload_start"``: ``t_ref = t_unload_start`` (6 s), the strain when unloading begins;
* ``"release"``: ``t_ref = t_release`` (7 s), the strain when the force reaches zero.

``None`` with a reason when the strain never falls below the threshold within the run, or when
the run ends before ``t_release``. A reference strain that is zero to round-off against the run's
peak (an elastic skin at its release) has nothing to recover: recovery time 0 s, with the reason.

Residual strain: ``LE22(t_release + residual_delay)`` (10 s after release), interpolated; ``None``
with a reason if the run ends earlier. Hold creep: ``LE22(t_unload_start) - LE22(t_load_end)``
and the same for ``U2`` (the paper: polyurethane creeps visibly during the hold).
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields
from typing import Iterable, Mapping, Sequence

import numpy as np

from fingersim.case.fe import FECase, phases
from fingersim.errors import CaseError
from fingersim.model.fe.build import build_mesh
from fingersim.post.contact_metrics import UNITS as CONTACT_UNITS, contact_summary

READINGS = ("unload_start", "release")
ROUND_OFF = 1e-9  # [-] a strain this small against the run's peak is zero (an elastic skin's at release)  # the two readings of the recovery reference instant

UNITS = {
    # protocol
    "t_load_end": "s", "t_unload_start": "s", "t_release": "s", "t_end": "s",
    "residual_delay": "s", "recovery_fraction": "-",
    # per sensor
    "max_abs_U2": "m", "t_max_abs_U2": "s", "max_abs_LE22": "-", "t_max_abs_LE22": "s",
    "max_abs_S22": "Pa", "creep_U2_hold": "m", "creep_LE22_hold": "-",
    "residual_LE22": "-", "t_residual": "s",
    # per recovery reading
    "t_ref": "s", "LE22_ref": "-", "threshold": "-", "recovery_time": "s", "t_recovered": "s",
    # whole run
    "peak_CPRESS": "Pa", "t_peak_CPRESS": "s", "max_contact_force": "N", "max_contact_half_width": "m",
    "max_abs_plate_U2": "m", "max_plate_RF2": "N", "increments": "-", "newton_iterations": "-",
    "max_newton_iterations": "-", "cutbacks": "-", "wall_time": "s", "frames": "-", "duration": "s",
    "assembly_time": "s", "factor_time": "s", "assembly_share": "-", "factorization_share": "-",
    "factorizations": "-", "n_dof": "-",
    # study rows
    "skin_thickness": "m", "recovery_time_unload_start": "s", "recovery_time_release": "s",
    # against a shaped indenter: the "contact" block (fingersim.post.contact_metrics)
    **CONTACT_UNITS,
}


# ---------------------------------------------------------------------------------------------
# the protocol
# ---------------------------------------------------------------------------------------------

_DEFAULT = FECase()  # the FE case schema's defaults: the artificial-skin paper's creep protocol
_PHASES = _DEFAULT.plate.phases()


@dataclass(frozen=True)
class Protocol:
    """The times of the load protocol [s] and the recovery criterion. Defaults: those of the FE
    case schema (:mod:`fingersim.case.fe`, the creep protocol of Cabibihan, Abu Basha &
    Sadasivuni 2016), read off it, so that they live in one place."""

    t_load_end: float = _PHASES.t_load_end  # [s] the force reaches its peak
    t_unload_start: float = _PHASES.t_unload_start  # [s] unloading starts
    t_release: float = _PHASES.t_release  # [s] the force is back to zero
    t_end: float = _DEFAULT.procedure.duration  # [s] end of the free recovery
    residual_delay: float = 10.0  # [s] residual strain read this long after release (the paper's 10 s)
    recovery_fraction: float = _DEFAULT.recovery.fraction  # [-] recovered: |LE22| below this x the reference

    def __post_init__(self):
        for f in fields(self):
            v = getattr(self, f.name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ValueError(f"protocol.{f.name} = {v!r}: a finite number")
            object.__setattr__(self, f.name, float(v))
        if not 0.0 <= self.t_load_end <= self.t_unload_start <= self.t_release <= self.t_end:
            raise ValueError(f"protocol times: 0 <= t_load_end <= t_unload_start <= t_release <= t_end, got {self}")
        if not 0.0 < self.recovery_fraction < 1.0:
            raise ValueError(f"protocol.recovery_fraction = {self.recovery_fraction!r}: in (0, 1)")
        if not self.residual_delay >= 0.0:
            raise ValueError(f"protocol.residual_delay = {self.residual_delay!r}: >= 0 [s]")

    def reference_time(self, reading: str) -> float:
        """t_ref [s] of a reading: ``"unload_start"`` or ``"release"``."""
        if reading == "unload_start":
            return self.t_unload_start
        if reading == "release":
            return self.t_release
        raise ValueError(f"recovery reading {reading!r}: one of {READINGS}")

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: Mapping) -> "Protocol":
        return cls(**{f.name: d[f.name] for f in fields(cls) if f.name in d})

    @classmethod
    def from_amplitude(cls, times: Sequence[float], values: Sequence[float], *, t_end: float | None = None,
                       residual_delay: float = 10.0, recovery_fraction: float = _DEFAULT.recovery.fraction,
                       t_release: float | None = None) -> "Protocol":
        """From a load amplitude table (times [s], amplitudes): its phases
        (:func:`fingersim.case.fe.phases`: the first time at the peak, the last time at the peak,
        the first zero after it); ``t_release`` overrides the table's release, ``t_end`` defaults
        to the table's end. Raises ValueError for a table that is never loaded or never released."""
        t = np.asarray(times, dtype=float)
        a = np.asarray(values, dtype=float)
        if t.ndim != 1 or t.shape != a.shape or len(t) < 2 or not np.all(np.diff(t) > 0):
            raise ValueError("amplitude table: increasing times and as many amplitudes, at least 2 rows")
        ph = phases(t, a)
        release = ph.t_release if t_release is None else t_release
        if release is None:
            raise ValueError("amplitude table: the load is never released (no zero after the peak)")
        return cls(t_load_end=ph.t_load_end, t_unload_start=ph.t_unload_start, t_release=release,
                   t_end=float(t[-1] if t_end is None else t_end), residual_delay=residual_delay,
                   recovery_fraction=recovery_fraction)


CREEP_PROTOCOL = Protocol()


def case_protocol(case: FECase) -> tuple[Protocol, bool]:
    """(Protocol, no_recovery) of an FE case: the phases of its own load table (force or
    displacement), the release from ``recovery.t_release`` or the table, the end of the step.
    A load never released within the step has no recovery to measure (``no_recovery``)."""
    T = case.procedure.duration
    ph = case.normal_load.phases()
    tr = case.release_time()
    if tr is None:
        return Protocol(t_load_end=min(ph.t_load_end, T), t_unload_start=min(ph.t_unload_start, T),
                        t_release=T, t_end=T), True
    return Protocol(t_load_end=ph.t_load_end, t_unload_start=ph.t_unload_start, t_release=tr, t_end=T,
                    recovery_fraction=case.recovery.fraction), False



# ---------------------------------------------------------------------------------------------
# recovery
# ---------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Recovery:
    """A recovery time and what it was read from. ``time`` is ``None`` (with a ``reason``) if the
    strain never recovered within the run."""

    time: float | None  # [s] after t_release
    t_recovered: float | None  # [s] absolute: t_release + time
    t_ref: float  # [s]
    LE22_ref: float | None  # [-] LE22(t_ref)
    threshold: float | None  # [-] fraction * |LE22(t_ref)|
    t_release: float  # [s]
    fraction: float  # [-]
    reason: str | None = None

    def to_dict(self) -> dict:
        return {"recovery_time": self.time, "t_recovered": self.t_recovered, "t_ref": self.t_ref,
                "LE22_ref": self.LE22_ref, "threshold": self.threshold, "reason": self.reason}


def _series(t, y, name: str = "LE22") -> tuple[np.ndarray, np.ndarray]:
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    if t.ndim != 1 or t.shape != y.shape or len(t) < 1:
        raise ValueError(f"{name}: t and values must be 1D of the same length, got {t.shape} and {y.shape}")
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(y))):
        raise ValueError(f"{name}: non-finite values")
    if len(t) > 1 and not np.all(np.diff(t) > 0):
        raise ValueError(f"{name}: times must increase strictly")
    return t, y


def _time_tolerance(t: np.ndarray) -> float:
    return 1e-9 * max(1.0, float(np.max(np.abs(t))))


def value_at(t, y, when: float) -> float | None:
    """y(when) by linear interpolation, ``None`` outside [t[0], t[-1]] (a tolerance of 1e-9 s)."""
    t, y = _series(t, y, "series")
    tol = _time_tolerance(t)
    if when < t[0] - tol or when > t[-1] + tol:
        return None
    return float(np.interp(min(max(when, t[0]), t[-1]), t, y))


def recovery_time(t, le22, t_release: float = 7.0, t_ref: float | None = None, fraction: float = 0.1) -> Recovery:
    """Time after ``t_release`` [s] at which |LE22| falls, and stays, below ``fraction * |LE22(t_ref)|``.

    ``t_ref`` defaults to ``t_release``. See the module docstring for the definition.
    """
    t, y = _series(t, le22)
    t_ref = float(t_release if t_ref is None else t_ref)
    if not 0.0 < fraction < 1.0:
        raise ValueError(f"fraction = {fraction!r}: in (0, 1)")

    def none(reason, ref=None, thr=None):
        return Recovery(None, None, t_ref, ref, thr, float(t_release), float(fraction), reason)

    ref = value_at(t, y, t_ref)
    if ref is None:
        return none(f"the run ({t[0]:g} s to {t[-1]:g} s) does not reach the reference instant t_ref = {t_ref:g} s")
    thr = fraction * abs(ref)
    peak = float(np.max(np.abs(y)))
    if abs(ref) <= ROUND_OFF * peak or peak == 0.0:
        # nothing left at the reference instant (an elastic skin at its release): recovered at once
        return Recovery(0.0, float(t_release), t_ref, ref, thr, float(t_release), float(fraction),
                        f"|LE22(t_ref = {t_ref:g} s)| = {abs(ref):.3g} is zero to round-off (peak {peak:.3g}): "
                        "nothing to recover")
    y_rel = value_at(t, y, t_release)
    if y_rel is None:
        return none(f"the run ends at {t[-1]:g} s, before the release at {t_release:g} s", ref, thr)
    tol = _time_tolerance(t)
    after = t > t_release + tol
    ts = np.concatenate([[t_release], t[after]])
    ys = np.concatenate([[y_rel], y[after]])
    above = np.flatnonzero(np.abs(ys) >= thr)
    if not len(above):  # already below at release
        return Recovery(0.0, float(t_release), t_ref, ref, thr, float(t_release), float(fraction))
    k = int(above[-1])
    if k == len(ys) - 1:
        return none(f"|LE22| = {abs(ys[-1]):.3g} at the end of the run (t = {ts[-1]:g} s) is still at or above "
                    f"the threshold {thr:.3g} (= {fraction:g} x |LE22({t_ref:g} s)|): not recovered within "
                    f"{ts[-1] - t_release:g} s of release", ref, thr)
    a, b = ys[k], ys[k + 1]
    s = (abs(a) - thr) / (abs(a) - math.copysign(1.0, a) * b)  # on the linear interpolant, |y| = thr
    t_cross = float(ts[k] + s * (ts[k + 1] - ts[k]))
    return Recovery(t_cross - t_release, t_cross, t_ref, ref, thr, float(t_release), float(fraction))


def recoveries(t, le22, protocol: Protocol = CREEP_PROTOCOL) -> dict[str, Recovery]:
    """Both readings of the reference instant: ``{"unload_start": ..., "release": ...}``."""
    return {r: recovery_time(t, le22, protocol.t_release, protocol.reference_time(r), protocol.recovery_fraction)
            for r in READINGS}


def residual_LE22(t, le22, t_release: float = 7.0, delay: float = 10.0) -> tuple[float | None, str | None]:
    """(LE22 at ``t_release + delay``, None) or (None, the reason)."""
    t, y = _series(t, le22)
    when = t_release + delay
    v = value_at(t, y, when)
    if v is None:
        return None, f"the run ends at {t[-1]:g} s, before t_release + {delay:g} s = {when:g} s"
    return v, None


def _abs_max(t: np.ndarray, y: np.ndarray) -> tuple[float, float]:
    i = int(np.argmax(np.abs(y)))
    return float(abs(y[i])), float(t[i])


# ---------------------------------------------------------------------------------------------
# the summary
# ---------------------------------------------------------------------------------------------

def sensor_metrics(t, q: Mapping[str, np.ndarray], protocol: Protocol = CREEP_PROTOCOL) -> dict:
    """The metrics of one sensor's {"U2", "LE22", "S22"} histories."""
    t = np.asarray(t, dtype=float)
    le, u2 = np.asarray(q["LE22"], dtype=float), np.asarray(q["U2"], dtype=float)
    out: dict = {}
    out["max_abs_U2"], out["t_max_abs_U2"] = _abs_max(t, u2)
    out["max_abs_LE22"], out["t_max_abs_LE22"] = _abs_max(t, le)
    out["max_abs_S22"] = float(np.max(np.abs(q["S22"])))
    for name, y in (("U2", u2), ("LE22", le)):
        a, b = value_at(t, y, protocol.t_load_end), value_at(t, y, protocol.t_unload_start)
        out[f"creep_{name}_hold"] = None if a is None or b is None else b - a
    res, why = residual_LE22(t, le, protocol.t_release, protocol.residual_delay)
    out["residual_LE22"] = res
    out["t_residual"] = protocol.t_release + protocol.residual_delay
    if why:
        out["residual_reason"] = why
    out["recovery"] = {r: rec.to_dict() for r, rec in recoveries(t, le, protocol).items()}
    return out


def fe_summary(history, frames: Iterable = (), protocol: Protocol = CREEP_PROTOCOL, *,
               wall_time: float | None = None) -> dict:
    """The metrics of a run (module docstring) with a ``units`` table.

    ``history``: an :class:`~fingersim.engine.fe.output.FEHistory`; ``frames``: its field frames (the
    peak contact pressure is read from them); ``protocol``: the load protocol (from the case's
    amplitude table); ``wall_time`` [s] of the run, if known.
    """
    h = history
    t = h.t
    s: dict = {"engine": "fe", "protocol": protocol.to_dict()}
    s["sensors"] = {name: sensor_metrics(t, q, protocol) for name, q in h.sensors.items()}
    frames = list(frames)
    s["frames"] = len(frames)
    if frames:
        peaks = [float(np.max(fr.CPRESS)) if len(fr.CPRESS) else 0.0 for fr in frames]
        k = int(np.argmax(peaks))
        s["peak_CPRESS"], s["t_peak_CPRESS"] = peaks[k], frames[k].t
    else:
        s["peak_CPRESS"], s["t_peak_CPRESS"] = None, None
        s["peak_CPRESS_reason"] = "no field output frames"
    s["max_contact_force"] = float(np.max(h.contact_force))
    s["max_contact_half_width"] = float(np.max(h.contact_half_width))
    s["max_abs_plate_U2"] = float(np.max(np.abs(h.plate_U2)))
    s["max_plate_RF2"] = float(np.max(h.plate_RF2))
    s["duration"] = float(t[-1] - t[0])
    s["increments"] = int(len(t) - 1)
    s["newton_iterations"] = int(np.sum(h.newton_iterations))
    s["max_newton_iterations"] = int(np.max(h.newton_iterations)) if len(t) else 0
    s["cutbacks"] = int(np.sum(h.cutbacks))
    s["wall_time"] = None if wall_time is None else float(wall_time)
    s["units"] = units_table(s)
    return s


def run_summary(case, output, protocol: Protocol, *, no_recovery: bool = False, status: str = "ok",
                message: str | None = None, warnings: Sequence[str] = (), case_hash: str = "",
                version: str = "", mesh=None) -> dict:
    """The summary of an FE run: :func:`fe_summary` of its output (an
    :class:`~fingersim.engine.fe.output.FEOutput`), its status, cost and provenance. A load that
    is never released (``no_recovery``) has no recovery times or residual strain to report.
    Against a shaped indenter, a ``contact`` block
    (:func:`fingersim.post.contact_metrics.contact_summary`); ``mesh``: the run's (for the places
    of the peak stresses; built again from the case when not given)."""
    stats = output.statistics()
    summary = fe_summary(output.history, output.frames, protocol, wall_time=stats["wall_time"])
    if output.history.contact is not None:
        indenter = getattr(case, "indenter", None)
        mu = float(indenter.mu) if indenter is not None else 0.0
        summary["contact"] = contact_summary(output.history, output.frames, mu=mu,
                                             positions=reference_positions(case, output, mesh))
        if indenter is not None and indenter.n != 1.0:
            summary["contact"]["mu_note"] = (f"mu(p) = mu (p/p0)^(n-1) with n = {indenter.n:g}: Q/(mu P) uses "
                                             f"mu = {mu:g}, the coefficient at p0")
    summary.update({"status": status, "message": message, "case": case.name,
                    **{k: v for k, v in stats.items() if k != "wall_time"}})
    if no_recovery:
        for m in summary.get("sensors", {}).values():
            for k in ("recovery", "residual_LE22", "t_residual"):
                m.pop(k, None)
    wt = stats["wall_time"] or 0.0
    if wt > 0:
        summary["assembly_share"] = stats["assembly_time"] / wt
        summary["factorization_share"] = stats["factor_time"] / wt
    summary.update({"warnings": list(warnings), "case_hash": case_hash, "fingersim_version": version})
    summary["units"] = units_table(summary)
    return summary


def reference_positions(case, output, mesh=None) -> np.ndarray | None:
    """(n_node, 2) [m] the reference node positions of the run's mesh (``mesh``, else built again
    from the case), checked against the contact history's surface nodes; None when they cannot
    be had or do not match the frames."""
    frames = list(output.frames)
    if not frames:
        return None
    if mesh is None:
        try:
            mesh = build_mesh(case)
        except (CaseError, OSError, ValueError, RuntimeError):
            return None
    X = np.asarray(mesh.nodes, dtype=float)
    if X.ndim != 2 or X.shape != (frames[0].n_node, 2):
        return None
    c = output.history.contact
    if c is not None and len(c.nodes):
        scale = max(1.0, float(np.max(np.abs(X))))
        if np.max(c.nodes) >= len(X) or not np.allclose(X[c.nodes], np.column_stack([c.x, c.y]), rtol=0.0,
                                                        atol=1e-12 * scale):
            return None
    return X


def units_table(summary: Mapping) -> dict[str, str]:
    """The unit of every key of :data:`UNITS` that appears anywhere in the (nested) summary."""
    found: dict[str, str] = {}

    def walk(d):
        if isinstance(d, Mapping):
            for k, v in d.items():
                if k == "units":
                    continue
                if k in UNITS:
                    found[k] = UNITS[k]
                walk(v)
        elif isinstance(d, (list, tuple)):
            for v in d:
                walk(v)

    walk(summary)
    return found


def study_row(summary: Mapping, *, material: str, skin_thickness: float, sensor: str = "surface") -> dict:
    """One row of the materials x thicknesses study from a run's summary (flat, SI)."""
    m = summary["sensors"][sensor]
    rec = m["recovery"]
    return {
        "material": material,
        "skin_thickness": float(skin_thickness),
        "sensor": sensor,
        "recovery_time_unload_start": rec["unload_start"]["recovery_time"],
        "recovery_time_release": rec["release"]["recovery_time"],
        "residual_LE22": m["residual_LE22"],
        "creep_LE22_hold": m.get("creep_LE22_hold"),
        "max_abs_LE22": m["max_abs_LE22"],
    }

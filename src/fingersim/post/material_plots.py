r"""A library material at a glance: its parameters, its stress-stretch curves, its creep and recovery.

Uniaxial stress-stretch (incompressible closed form of the Ogden law, Abaqus form; lateral
stretches ``l^-1/2``)::

    P(l) = sum_i 2 mu_i/alpha_i (l^(alpha_i - 1) - l^(-alpha_i/2 - 1))          [Pa]

for the *instantaneous* constants (``Prony.instantaneous``: the glassy response, a load applied
fast against every tau_i) and the *long-term* ones (``Prony.long_term``: fully relaxed,
``mu_i (1 - sum g_i)``). The initial slope is ``dP/dl(1) = 3 mu0``, ``mu0 = sum mu_i`` (Young's
modulus of the incompressible material).

Creep and recovery (a homogeneous plane-strain block, ``F = diag(l1, l2, 1)``, lateral face free,
``S22 = 0``) under a nominal stress ``P11(t)`` with the shape of the plate load of Cabibihan,
Abu Basha & Sadasivuni (2016, ICSR): ramp 0 -> P over 0-1 s, hold to 6 s, ramp to 0 over 6-7 s,
free to 17 s. At every step Newton on ``(l1, l2)`` with the Prony point kernel
:func:`fingersim.materials.prony_pk2_plane` and its consistent tangent::

    r1 = l1 S11(l1, l2) - P11(t_n+1) = 0,     r2 = S22(l1, l2) = 0
    dE11 = l1 dl1,  dE22 = l2 dl2          (so dr1/dl1 = S11 + l1^2 D11, ...)

The peak stress (default -0.2 MPa, compression) is our choice (the paper gives a force, not a
stress): about 10 N over a contact patch of 5 mm x 10 mm, the order of the FE fingertip's. The
strain reported is the log strain of the loaded direction, ``LE11 = ln l1`` (negative in
compression), and the paper's recovery criterion (:mod:`fingersim.post.fe_metrics`) is applied to
it, so the material's own recovery can be read apart from the fingertip's geometry.
"""
from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fingersim.case.fe import FECase
from fingersim.materials import Ogden, Prony, load_material_info, uniaxial_nominal_stress
from fingersim.materials.homogeneous import creep_history
from fingersim.post.fe_metrics import CREEP_PROTOCOL, Protocol, recoveries, residual_LE22, value_at
from fingersim.post.figures import pyplot as _plt, save_png as _save

MPa = 1e6
_PLATE = FECase().plate  # the FE case schema's default table: the artificial-skin paper's creep protocol
PROTOCOL_TIMES = tuple(_PLATE.time)  # [s] its breakpoints
PROTOCOL_SHAPE = tuple(a / max(_PLATE.amplitude) for a in _PLATE.amplitude)  # [-] its shape, peak 1
DEFAULT_STRESS = -0.2 * MPa  # [Pa] peak nominal stress of the creep test (compression)


def _laws(law) -> tuple[Ogden, Ogden]:
    """(instantaneous, long-term) Ogden laws; both are the law itself without viscoelasticity."""
    if isinstance(law, Prony):
        return law.instantaneous, law.long_term
    return law, law


# ---------------------------------------------------------------------------------------------
# parameters
# ---------------------------------------------------------------------------------------------

def parameter_lines(name: str) -> list[tuple[str, str, str]]:
    """(quantity, value, unit) rows of a library material: given constants, then derived moduli."""
    info, law = load_material_info(name)
    with open(info.path, "rb") as fh:
        doc = tomllib.load(fh)
    inst, lt = _laws(law)
    base = law.base if isinstance(law, Prony) else law
    rows: list[tuple[str, str, str]] = [
        ("name", info.name, ""), ("title", info.title, ""), ("grade", info.grade, ""),
        ("model", info.model, ""), ("file", str(info.path), ""),
    ]
    given = "long-term" if isinstance(law, Prony) and law.moduli == "long_term" else "instantaneous"
    if not isinstance(law, Prony):
        given = "elastic"
    for i, (m, a) in enumerate(zip(base.mu, base.alpha), start=1):
        rows.append((f"Ogden mu_{i} ({given})", f"{m / MPa:.6g}", "MPa"))
        rows.append((f"Ogden alpha_{i}", f"{a:.6g}", "-"))
    for k, d in enumerate(base.D, start=1):
        rows.append((f"Ogden D_{k} ({given})", f"{d * MPa:.6g}", "1/MPa"))
    nu = doc.get("hyperelastic", {}).get("nu")
    if nu is not None:
        rows.append(("Poisson's ratio nu (as given; sets D_1)", f"{nu:.6g}", "-"))
    if isinstance(law, Prony):
        rows.append(("Prony moduli", law.moduli, ""))
        for i, (g, k, tau) in enumerate(zip(law.g, law.k, law.tau), start=1):
            rows.append((f"Prony g_{i}", f"{g:.6g}", "-"))
            rows.append((f"Prony k_{i}", f"{k:.6g}", "-"))
            rows.append((f"Prony tau_{i}", f"{tau:.6g}", "s"))
        rows.append(("sum g_i", f"{sum(law.g):.6g}", "-"))
    for label, o in (("instantaneous", inst), ("long-term", lt)):
        rows.append((f"mu0 {label} (sum mu_i)", f"{o.mu0 / MPa:.6g}", "MPa"))
        rows.append((f"K0 {label} (2/D_1)", f"{o.K0 / MPa:.6g}", "MPa"))
        rows.append((f"E0 {label}", f"{o.E0 / MPa:.6g}", "MPa"))
        rows.append((f"nu0 {label}", f"{o.nu0:.6g}", "-"))
    rows.append(("source", " ".join(info.source.split()), ""))
    if isinstance(doc.get("notes"), str):
        rows.append(("notes", " ".join(doc["notes"].split()), ""))
    return rows


# ---------------------------------------------------------------------------------------------
# uniaxial curves
# ---------------------------------------------------------------------------------------------

def uniaxial_curves(law, stretch: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """Incompressible uniaxial nominal stress [Pa] at ``stretch`` (n,) [-] (default 0.5..2):
    ``{"stretch", "instantaneous", "long_term"}``."""
    lam = np.linspace(0.5, 2.0, 301) if stretch is None else np.asarray(stretch, dtype=float)
    inst, lt = _laws(law)
    return {"stretch": lam,
            "instantaneous": uniaxial_nominal_stress(lam, np.array(inst.mu), np.array(inst.alpha)),
            "long_term": uniaxial_nominal_stress(lam, np.array(lt.mu), np.array(lt.alpha))}


# ---------------------------------------------------------------------------------------------
# creep and recovery
# ---------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Creep:
    """A homogeneous creep-recovery run: times [s], nominal stress [Pa], log strains [-]."""

    t: np.ndarray  # (m,) [s]
    P11: np.ndarray  # (m,) [Pa]
    LE11: np.ndarray  # (m,) [-] ln l1, loaded direction
    LE22: np.ndarray  # (m,) [-] ln l2, lateral (free) direction
    elastic_LE11: dict  # {"instantaneous", "long_term"}: LE11 of the elastic laws at the peak [-]
    metrics: dict  # the paper's recovery criteria applied to LE11 (fe_metrics units)


def _time_grid(dt: float) -> np.ndarray:
    pieces = [np.linspace(a, b, max(2, int(math.ceil((b - a) / dt)) + 1))
              for a, b in zip(PROTOCOL_TIMES[:-1], PROTOCOL_TIMES[1:])]
    return np.unique(np.concatenate(pieces))


def _elastic_stretch(o: Ogden, p: float) -> float:
    """LE11 [-] of the plane-strain block with the elastic law ``o`` at nominal stress p [Pa]
    (loaded in 40 steps, so that Newton starts close each time)."""
    ts = np.linspace(0.0, 1.0, 41)
    l1, l2 = np.empty(41), np.empty(41)
    if creep_history(o.props, np.zeros((0, 3)), ts, p * ts, l1, l2) < 0:
        return float("nan")
    return float(np.log(l1[-1]))


def creep_response(law, stress: float = DEFAULT_STRESS, dt: float = 5e-3,
                   protocol: Protocol = CREEP_PROTOCOL) -> Creep:
    """The creep-recovery history of ``law`` at peak nominal stress ``stress`` [Pa], with the shape
    of the artificial-skin paper's load."""
    if not math.isfinite(stress) or stress == 0.0:
        raise ValueError(f"stress = {stress!r}: a non-zero nominal stress [Pa]")
    t = _time_grid(dt)
    p = stress * np.interp(t, PROTOCOL_TIMES, PROTOCOL_SHAPE)
    l1, l2 = np.empty_like(t), np.empty_like(t)
    if isinstance(law, Prony):
        props, terms = law.props, law.terms
    else:
        props, terms = law.props, np.zeros((0, 3))
    worst = creep_history(props, terms, t, p, l1, l2)
    if worst < 0:
        raise ValueError(f"creep test: Newton did not converge at P11 = {stress / MPa:g} MPa (too large a load?)")
    le1, le2 = np.log(l1), np.log(l2)
    inst, lt = _laws(law)
    rec = recoveries(t, le1, protocol)
    res, _ = residual_LE22(t, le1, protocol.t_release, protocol.residual_delay)
    a, b = value_at(t, le1, protocol.t_load_end), value_at(t, le1, protocol.t_unload_start)
    metrics = {
        "peak_stress": stress, "LE11_load_end": a, "LE11_unload_start": b, "creep_LE11_hold": b - a,
        "LE11_release": value_at(t, le1, protocol.t_release), "residual_LE11": res,
        "recovery_time_unload_start": rec["unload_start"].time, "recovery_time_release": rec["release"].time,
    }
    elastic = {"instantaneous": _elastic_stretch(inst, stress), "long_term": _elastic_stretch(lt, stress)}
    return Creep(t, p, le1, le2, elastic, metrics)


# ---------------------------------------------------------------------------------------------
# figures
# ---------------------------------------------------------------------------------------------





def plot_uniaxial(curves: dict, path: Path, title: str = "") -> Path:
    """Nominal stress [MPa] against stretch, instantaneous and long-term, tension and compression."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6.0, 4.2))
    lam = curves["stretch"]
    ax.plot(lam, curves["instantaneous"] / MPa, lw=1.6, label="instantaneous (glassy)")
    ax.plot(lam, curves["long_term"] / MPa, lw=1.6, ls="--", label="long-term (relaxed)")
    ax.axhline(0.0, color="0.5", lw=0.6)
    ax.axvline(1.0, color="0.5", lw=0.6)
    from matplotlib.transforms import blended_transform_factory  # lazy: matplotlib, after pyplot()

    tr = blended_transform_factory(ax.transData, ax.transAxes)  # x data, y axes
    ax.text(0.97, 0.92, "compression (l < 1)", transform=tr, ha="right", fontsize=8, color="0.35")
    ax.text(1.03, 0.06, "tension (l > 1)", transform=tr, ha="left", fontsize=8, color="0.35")
    ax.set_xlabel("stretch l [-]")
    ax.set_ylabel("nominal stress P [MPa]")
    ax.set_title(f"{title}: incompressible uniaxial Ogden closed form", fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="center right")
    return _save(fig, path)


def plot_creep(creep: Creep, path: Path, title: str = "", protocol: Protocol = CREEP_PROTOCOL) -> Path:
    """LE11 against time (top; elastic levels dashed), the recovery zoomed (bottom left), P11 (bottom right)."""
    plt = _plt()
    fig = plt.figure(figsize=(8.0, 6.0))
    gs = fig.add_gridspec(2, 2, height_ratios=[1.3, 1.0])
    a_full, a_zoom, a_load = fig.add_subplot(gs[0, :]), fig.add_subplot(gs[1, 0]), fig.add_subplot(gs[1, 1])
    t, le = creep.t, creep.LE11
    pct = 100.0
    for ax in (a_full, a_load):
        ax.axvspan(0.0, protocol.t_load_end, color="0.93", lw=0)
        ax.axvspan(protocol.t_unload_start, protocol.t_release, color="0.93", lw=0)
    a_full.plot(t, pct * le, lw=1.5, label="LE11 = ln l1 (loaded direction)")
    a_full.plot(t, pct * creep.LE22, lw=1.0, color="tab:gray", label="LE22 = ln l2 (free lateral)")
    for key, ls in (("instantaneous", ":"), ("long_term", "--")):
        v = creep.elastic_LE11[key]
        if math.isfinite(v):
            a_full.axhline(pct * v, color="tab:red", lw=0.8, ls=ls, label=f"elastic LE11, {key.replace('_', '-')} law")
    a_full.set_ylabel("log strain [%]")
    a_full.set_xlabel("time [s]")
    a_full.set_xlim(0.0, t[-1])
    a_full.grid(alpha=0.3)
    a_full.legend(fontsize=7, loc="lower right")
    m = creep.metrics
    zoom = t >= protocol.t_unload_start
    a_zoom.plot(t[zoom], pct * le[zoom], lw=1.5)
    a_zoom.axhline(0.0, color="0.5", lw=0.6)
    ref = m["LE11_release"]
    if ref:
        a_zoom.axhline(pct * 0.1 * ref, color="tab:green", lw=0.9, ls="--",
                       label=f"10 % of LE11(7 s): " + ("not recovered" if m["recovery_time_release"] is None
                                                      else f"after {m['recovery_time_release']:.3g} s"))
        a_zoom.set_ylim(sorted((pct * 1.2 * ref, -pct * 0.2 * ref)))
    a_zoom.axvline(protocol.t_release, color="0.5", lw=0.8, ls=":")
    a_zoom.set_xlabel("time [s]")
    a_zoom.set_ylabel("LE11 [%]")
    a_zoom.set_title(f"recovery; residual at 17 s: {pct * (m['residual_LE11'] or 0.0):.3g} %", fontsize=8)
    a_zoom.grid(alpha=0.3)
    a_zoom.legend(fontsize=7)
    a_load.plot(t, creep.P11 / MPa, lw=1.4, color="tab:purple")
    a_load.set_xlabel("time [s]")
    a_load.set_ylabel("nominal stress P11 [MPa]")
    a_load.set_title("load (the shape of the paper's plate load)", fontsize=8)
    a_load.grid(alpha=0.3)
    fig.suptitle(f"{title}: homogeneous plane-strain creep and recovery, P11 peak "
                 f"{m['peak_stress'] / MPa:g} MPa", fontsize=10)
    fig.tight_layout()
    return _save(fig, path)


def material_figures(name: str, out: Path, stress: float = DEFAULT_STRESS) -> dict:
    """Write ``<name>_uniaxial.png`` and ``<name>_creep.png`` in ``out``; returns the paths, the
    creep metrics and the initial slopes of the uniaxial curves [Pa]."""
    info, law = load_material_info(name)
    out = Path(out)
    curves = uniaxial_curves(law)
    creep = creep_response(law, stress)
    p_uni = plot_uniaxial(curves, out / f"{info.name}_uniaxial.png", title=info.name)
    p_creep = plot_creep(creep, out / f"{info.name}_creep.png", title=info.name)
    h = 1e-6
    slope = {k: float((uniaxial_curves(law, np.array([1.0 + h]))[k][0]
                       - uniaxial_curves(law, np.array([1.0 - h]))[k][0]) / (2 * h))
             for k in ("instantaneous", "long_term")}
    return {"uniaxial": p_uni, "creep": p_creep, "creep_metrics": creep.metrics, "initial_slope": slope}

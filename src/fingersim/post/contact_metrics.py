r"""Metrics of an FE run against a shaped indenter with Coulomb friction: slip onset, the apparent
friction coefficient, the stick ratio through the tangential loading, the peak stresses in the
skin and the energies.

Pure functions of an :class:`~fingersim.engine.fe.output.FEHistory` with its
:class:`~fingersim.engine.fe.output.ContactHistory` (one row per converged increment) and of the
field frames. Notation, per history row: ``P`` the normal (pressing) force [N], ``Q =
|tangential_force|`` = ``|RF1|`` [N], ``mu`` the case's Coulomb coefficient (``indenter.mu``; with
the pressure law ``mu (p/p0)^(n-1)`` its value at ``p0``), ``q = Q / (mu P)`` [-] the tangential
load ratio, the stick ratio ``stuck width / contact width`` [-] (the engine's ``stick_ratio``;
``c/a`` of a 2D Cattaneo-Mindlin contact). A row is *in contact* when its contact width is > 0 and
``P > 0``.

* **First slip**: the first row in contact where any surface node slips (CSTATUS 2), and the
  first such row *under tangential load* (``Q > Q_TOL P``), since nodes closing during a pure
  press may slip too.
* **Gross slip**: the first row in contact whose stick ratio is zero after an earlier row in
  contact had a stuck node (the stick ratio *falls* to zero once contact is made).
* Event times are those of rows, not interpolated: the engine's state changes within an
  increment, and the converged row at its end is the first to show it. The linear interpolant
  of the stick ratio between the last row with a stuck node and the first without reaches zero
  at that row itself, so interpolation would give the same time. Each event gives the bracket:
  ``t_before`` [s] and the values at the row before, and ``Q/P`` at both rows.
* **Apparent friction coefficient**: the median of ``Q / P`` over the rows in gross slip (in
  contact, stick ratio zero, at or after its onset); ``None`` when the contact never slides.
* **Stick ratio at q = 0.25, 0.5, 0.75**: along the *loading branch*, from the last row in contact
  without tangential load (``Q <= Q_TOL P``) to the gross slip onset (else to the first row of the
  largest ``q``): the first segment between rows that brackets the level, the stick ratio (and
  the time) interpolated linearly in ``q`` on it; ``None`` where the branch does not reach the
  level, or without friction (``mu = 0``). ``bracket``: ``Q/(mu P)`` at the two rows, which
  says how well the increments resolve the curve.
* **Peak stresses** over the frames, every node (the whole mesh is the skin): the largest
  in-plane shear stress (Tresca, ``sqrt(((S11 - S22)/2)^2 + S12^2)``) and the largest von Mises
  stress (plane strain, with S33), each with its node, the node's reference position and the
  frame's time.
* **Energies**: the friction dissipation and the external work of the drive at the last row
  (both cumulative from t = 0).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Iterable, Sequence

import numpy as np

from fingersim.engine.fe.output import I11, I12, I22, I33

LEVELS = (0.25, 0.5, 0.75)  # [-] Q/(mu P) at which the stick ratio is read
Q_TOL = 1e-6  # [-] |Q| at or below Q_TOL * P is no tangential load
OPEN, STICK, SLIP = 0, 1, 2  # CSTATUS codes

UNITS = {  # of every key of the summary's contact block
    "mu": "-", "t_first_contact": "s", "t_onset": "s", "t_before": "s", "Q_over_P": "-",
    "Q_over_P_before": "-", "Q_over_muP": "-", "stick_ratio": "-", "stick_ratio_before": "-",
    "apparent_mu": "-", "gross_slip_rows": "-", "t_loading_start": "s", "t_loading_end": "s",
    "bracket": "-", "stress": "Pa", "node": "-", "x": "m", "y": "m", "t": "s",
    "friction_dissipation": "J", "external_work": "J", "viscous_dissipation": "J", "strain_energy": "J",
    "work_balance": "J", "max_normal_force": "N",
    "max_tangential_force": "N", "max_contact_width": "m", "max_abs_CSHEAR": "Pa",
}


# ---------------------------------------------------------------------------------------------
# per-row quantities
# ---------------------------------------------------------------------------------------------

def _contact(history):
    c = history.contact
    if c is None:
        raise ValueError("the history has no contact (a run against a shaped indenter has one)")
    return c


def forces(history) -> tuple[np.ndarray, np.ndarray]:
    """(P, Q) per row [N]: the normal force and ``|tangential_force|``."""
    c = _contact(history)
    return c.scalars["normal_force"], np.abs(c.scalars["tangential_force"])


def in_contact(history) -> np.ndarray:
    """(n,) bool: contact width > 0 and normal force > 0."""
    c = _contact(history)
    P, _ = forces(history)
    return (c.scalars["contact_width"] > 0.0) & (P > 0.0)


def load_ratio(history, mu: float | None = None) -> np.ndarray:
    """(n,) [-] ``Q/P`` (``mu`` given: ``Q/(mu P)``), NaN on the rows out of contact."""
    P, Q = forces(history)
    on = in_contact(history)
    r = np.full(len(P), np.nan)
    r[on] = Q[on] / P[on]
    if mu is not None:
        r = r / mu if mu > 0 else np.full(len(P), np.nan)
    return r


def first_contact(history) -> int | None:
    """The first row in contact, or None."""
    on = np.flatnonzero(in_contact(history))
    return int(on[0]) if len(on) else None


# ---------------------------------------------------------------------------------------------
# events
# ---------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Event:
    """A change of the contact state seen first at row ``row`` (time ``t_onset`` [s]); the row
    before it (``t_before`` [s]) brackets it."""

    row: int
    t_onset: float  # [s]
    t_before: float | None  # [s] the row before (None at the first row)
    Q_over_P: float  # [-] at t_onset
    Q_over_P_before: float | None  # [-] at t_before (None out of contact)
    Q_over_muP: float | None  # [-] at t_onset (None without friction)
    stick_ratio: float  # [-] at t_onset
    stick_ratio_before: float | None  # [-] at t_before

    def to_dict(self) -> dict:
        return {"t_onset": self.t_onset, "t_before": self.t_before, "Q_over_P": self.Q_over_P,
                "Q_over_P_before": self.Q_over_P_before, "Q_over_muP": self.Q_over_muP,
                "stick_ratio": self.stick_ratio, "stick_ratio_before": self.stick_ratio_before}


def _event(history, k: int, mu: float) -> Event:
    c = history.contact
    r = load_ratio(history)
    sr = c.scalars["stick_ratio"]
    t = history.t

    def opt(v):
        return None if v is None or not np.isfinite(v) else float(v)

    before = k - 1 if k > 0 else None
    return Event(row=k, t_onset=float(t[k]), t_before=None if before is None else float(t[before]),
                 Q_over_P=float(r[k]), Q_over_P_before=None if before is None else opt(r[before]),
                 Q_over_muP=float(r[k] / mu) if mu > 0 else None, stick_ratio=float(sr[k]),
                 stick_ratio_before=None if before is None else float(sr[before]))


def first_slip(history, mu: float, *, loaded: bool = False) -> Event | None:
    """The first row in contact where a surface node slips (``loaded``: and ``Q > Q_TOL P``)."""
    c = _contact(history)
    P, Q = forces(history)
    hit = in_contact(history) & np.any(c.fields["CSTATUS"] == SLIP, axis=1)
    if loaded:
        hit &= Q > Q_TOL * P
    k = np.flatnonzero(hit)
    return _event(history, int(k[0]), mu) if len(k) else None


def gross_slip(history, mu: float) -> Event | None:
    """The gross slip onset: the first row in contact with a zero stick ratio after a row in
    contact with a stuck node (module docstring)."""
    c = _contact(history)
    on = in_contact(history)
    sr = c.scalars["stick_ratio"]
    stuck_before = np.cumsum(on & (sr > 0.0)) > 0  # some row up to here had a stuck node
    seen = np.concatenate([[False], stuck_before[:-1]])  # ... strictly before
    k = np.flatnonzero(on & (sr <= 0.0) & seen)
    return _event(history, int(k[0]), mu) if len(k) else None


def apparent_friction(history, onset: Event | None = None) -> tuple[float | None, int]:
    """(median of Q/P over the rows in gross slip, how many rows), (None, 0) if never sliding.
    ``onset``: the gross slip event (found when not given)."""
    c = _contact(history)
    if onset is None:
        onset = gross_slip(history, 0.0)
    if onset is None:
        return None, 0
    rows = in_contact(history) & (c.scalars["stick_ratio"] <= 0.0)
    rows[: onset.row] = False
    r = load_ratio(history)[rows]
    return float(np.median(r)), int(rows.sum())


# ---------------------------------------------------------------------------------------------
# the loading branch and the stick ratio on it
# ---------------------------------------------------------------------------------------------

def loading_branch(history, mu: float) -> tuple[int, int] | None:
    """(k0, k1): the rows of the tangential loading branch (module docstring), or None without
    contact. k0: the last row in contact with ``Q <= Q_TOL P`` up to k1 (else the first row in
    contact); k1: the gross slip onset, else the first row of the largest Q/P."""
    on = in_contact(history)
    if not on.any():
        return None
    P, Q = forces(history)
    g = gross_slip(history, mu)
    if g is not None:
        k1 = g.row
    else:
        r = np.where(on, load_ratio(history), -np.inf)
        k1 = int(np.argmax(r))
    unloaded = np.flatnonzero(on[: k1 + 1] & (Q[: k1 + 1] <= Q_TOL * P[: k1 + 1]))
    k0 = int(unloaded[-1]) if len(unloaded) else int(np.flatnonzero(on)[0])
    return k0, k1


@dataclass(frozen=True)
class StickAt:
    """The stick ratio [-] and the time [s] at ``Q/(mu P) = level`` on the loading branch
    (``None`` with a ``reason`` when not reached)."""

    level: float  # [-]
    stick_ratio: float | None  # [-]
    t: float | None  # [s]
    bracket: tuple[float, float] | None = None  # [-] Q/(mu P) at the two rows interpolated between
    reason: str | None = None

    def to_dict(self) -> dict:
        d = {"Q_over_muP": self.level, "stick_ratio": self.stick_ratio, "t": self.t,
             "bracket": None if self.bracket is None else [float(v) for v in self.bracket]}
        if self.reason:
            d["reason"] = self.reason
        return d


def stick_ratio_at(history, mu: float, levels: Sequence[float] = LEVELS) -> list[StickAt]:
    """The stick ratio at each ``Q/(mu P)`` level, linearly interpolated in ``Q/(mu P)`` on the
    first segment of the loading branch that brackets it (module docstring)."""
    if not mu > 0:
        return [StickAt(float(L), None, None, reason=f"mu = {mu:g}: Q/(mu P) is undefined") for L in levels]
    br = loading_branch(history, mu)
    if br is None:
        return [StickAt(float(L), None, None, reason="no contact") for L in levels]
    k0, k1 = br
    q = load_ratio(history, mu)[k0: k1 + 1]
    sr = history.contact.scalars["stick_ratio"][k0: k1 + 1]
    t = history.t[k0: k1 + 1]
    out = []
    for L in levels:
        L = float(L)
        found = None
        for j in range(len(q) - 1):
            a, b = q[j], q[j + 1]
            if not (np.isfinite(a) and np.isfinite(b)):
                continue
            if a <= L <= b and b > a:
                s = (L - a) / (b - a)
                found = StickAt(L, float(sr[j] + s * (sr[j + 1] - sr[j])), float(t[j] + s * (t[j + 1] - t[j])),
                                (float(a), float(b)))
                break
        if found is None and len(q) and np.isfinite(q[0]) and q[0] == L:
            found = StickAt(L, float(sr[0]), float(t[0]), (L, L))
        if found is None:
            top = float(np.nanmax(q)) if np.isfinite(q).any() else 0.0
            found = StickAt(L, None, None, reason=f"Q/(mu P) reaches {top:.3g} on the loading branch "
                            f"({t[0]:g} s to {t[-1]:g} s)")
        out.append(found)
    return out


# ---------------------------------------------------------------------------------------------
# stresses
# ---------------------------------------------------------------------------------------------

def max_shear(S: np.ndarray) -> np.ndarray:
    """(...,) [Pa] the largest in-plane shear stress ``sqrt(((S11 - S22)/2)^2 + S12^2)`` of
    (..., 4) Cauchy stresses (11, 22, 12, 33) [Pa] (Tresca in the plane)."""
    S = np.asarray(S, dtype=float)
    return np.hypot(0.5 * (S[..., I11] - S[..., I22]), S[..., I12])


def von_mises(S: np.ndarray) -> np.ndarray:
    """(...,) [Pa] the von Mises stress of (..., 4) Cauchy stresses (11, 22, 12, 33) [Pa],
    plane strain (S33 included, S13 = S23 = 0)."""
    S = np.asarray(S, dtype=float)
    s11, s22, s12, s33 = S[..., I11], S[..., I22], S[..., I12], S[..., I33]
    return np.sqrt(0.5 * ((s11 - s22) ** 2 + (s22 - s33) ** 2 + (s33 - s11) ** 2) + 3.0 * s12 ** 2)


def stress_peak(frames: Iterable, measure, positions: np.ndarray | None = None,
                nodes: np.ndarray | None = None) -> dict:
    """The largest ``measure(S)`` [Pa] over ``frames`` and nodes (``nodes``: only those) as
    ``{"stress" [Pa], "node", "x", "y" [m] (reference, from ``positions`` (n_node, 2) [m]; None
    without), "t" [s]}``; ``{"stress": None, ...}`` with a reason without frames."""
    frames = list(frames)
    if not frames:
        return {"stress": None, "node": None, "x": None, "y": None, "t": None, "reason": "no field output frames"}
    best = (-np.inf, 0, 0.0)
    for fr in frames:
        v = measure(fr.S)
        ids = np.arange(len(v)) if nodes is None else np.asarray(nodes, dtype=np.int64)
        i = int(ids[np.argmax(v[ids])])
        if v[i] > best[0]:
            best = (float(v[i]), i, fr.t)
    value, node, t = best
    out = {"stress": value, "node": node, "x": None, "y": None, "t": float(t)}
    if positions is not None:
        out["x"], out["y"] = float(positions[node, 0]), float(positions[node, 1])
    else:
        out["reason"] = "no reference node positions"
    return out


# ---------------------------------------------------------------------------------------------
# the block of the summary
# ---------------------------------------------------------------------------------------------

def contact_summary(history, frames: Iterable = (), *, mu: float, positions: np.ndarray | None = None,
                    levels: Sequence[float] = LEVELS) -> dict:
    """The summary's ``contact`` block (module docstring): plain floats, ``None`` with a
    ``*_reason`` where a metric does not exist for the run. ``mu`` [-]: the case's friction
    coefficient; ``positions`` (n_node, 2) [m]: the mesh's reference nodes (for the peak
    stresses' places)."""
    c = _contact(history)
    mu = float(mu)
    P, Q = forces(history)
    s: dict = {"mu": mu}
    k = first_contact(history)
    s["t_first_contact"] = None if k is None else float(history.t[k])
    if k is None:
        s["t_first_contact_reason"] = "the indenter never touches the skin"
    for name, event, why in (
            ("first_slip", first_slip(history, mu), "no surface node ever slips"),
            ("first_slip_under_load", first_slip(history, mu, loaded=True),
             "no surface node slips under a tangential load"),
    ):
        s[name] = None if event is None else event.to_dict()
        if event is None:
            s[f"{name}_reason"] = why if k is not None else "no contact"
    g = gross_slip(history, mu)
    s["gross_slip"] = None if g is None else g.to_dict()
    if g is None:
        s["gross_slip_reason"] = ("the stick ratio never falls to zero" if k is not None else "no contact")
    s["apparent_mu"], s["gross_slip_rows"] = apparent_friction(history, g)
    if s["apparent_mu"] is None:
        s["apparent_mu_reason"] = "no row in gross slip"
    br = loading_branch(history, mu) if mu > 0 else None
    s["t_loading_start"] = None if br is None else float(history.t[br[0]])
    s["t_loading_end"] = None if br is None else float(history.t[br[1]])
    s["stick_ratio_at"] = [a.to_dict() for a in stick_ratio_at(history, mu, levels)]
    frames = list(frames)
    s["max_shear_stress"] = stress_peak(frames, max_shear, positions)
    s["max_mises_stress"] = stress_peak(frames, von_mises, positions)
    s["friction_dissipation"] = float(c.scalars["friction_dissipation"][-1])
    s["external_work"] = float(c.scalars["external_work"][-1])
    for key in ("viscous_dissipation", "strain_energy", "work_balance"):  # viscoelastic / elastic skins
        if key in c.scalars:
            s[key] = float(c.scalars[key][-1])
    s["max_normal_force"] = float(np.max(P))
    s["max_tangential_force"] = float(np.max(Q))
    s["max_contact_width"] = float(np.max(c.scalars["contact_width"]))
    s["max_abs_CSHEAR"] = float(np.max(np.abs(c.fields["CSHEAR"]))) if c.fields["CSHEAR"].size else 0.0
    return s

"""Contact metrics (fingersim.post.contact_metrics) against synthetic histories with closed forms.

The reference history is a 2D Cattaneo-Mindlin contact: a press to P = 1 N over 0-1 s, then a
tangential load Q = mu P q with q = (t - 1) / 0.8 rising to 1 at t = 1.8 s, the stick ratio
c/a = sqrt(1 - q), gross slip from 1.8 s to 3 s with Q/P scattered about mu (median mu, mean
not). Rows every 0.05 s in the tangential phase put q = 0.25, 0.5, 0.75 on rows (exact stick
ratios sqrt(0.75), sqrt(0.5), sqrt(0.25)); a grid off the levels checks the interpolation.
"""
from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from fingersim.engine.fe.output import CONTACT_FIELDS, ContactHistory, FEFrame, FEHistory
from fingersim.post.contact_metrics import (
    LEVELS, OPEN, SLIP, STICK, UNITS, apparent_friction, contact_summary, first_contact, first_slip, gross_slip,
    load_ratio, loading_branch, max_shear, stick_ratio_at, stress_peak, von_mises,
)
from fingersim.post.fe_metrics import UNITS as SUMMARY_UNITS, reference_positions, units_table

MU = 0.5
M = 21  # surface nodes
X = np.linspace(-2e-3, 2e-3, M)  # [m]
A = 1.4e-3 + 1e-12  # [m] contact half-width once pressed (the nodes at +-1.4 mm just inside)
SLIDE_RATIOS = np.array([0.50, 0.48, 0.60, 0.51, 0.50, 0.49, 0.62, 0.50, 0.53])  # Q/P in gross slip: median 0.50


def history_from(t, P, Q, sr, *, a=None, status=None, D=None, W=None) -> FEHistory:
    """An FEHistory with a contact history: forces P, Q [N], stick ratio sr [-]; CSTATUS from
    the half-widths a [m] (contact) and c = sr a (stick) unless given."""
    t = np.asarray(t, dtype=float)
    n = len(t)
    P, Q, sr = (np.asarray(v, dtype=float) * np.ones(n) for v in (P, Q, sr))
    a = np.where(P > 0, A, 0.0) if a is None else np.asarray(a, dtype=float) * np.ones(n)
    if status is None:
        status = np.full((n, M), OPEN, dtype=np.int8)
        for k in range(n):
            status[k, np.abs(X) <= a[k]] = SLIP
            status[k, np.abs(X) <= sr[k] * a[k]] = STICK
    width = 2.0 * a
    p = np.where(status != OPEN, 1e4, 0.0) * (P[:, None] > 0)
    fields = {"CSTATUS": status, "CPRESS": p, "CSHEAR": -MU * p * np.where(status == SLIP, 1.0, 0.5),
              "CSLIP": np.zeros((n, M)), "COPEN": np.where(status != OPEN, 0.0, 1e-5)}
    assert set(fields) == set(CONTACT_FIELDS)
    scalars = {"U1": np.zeros(n), "U2": np.zeros(n), "RF1": Q, "RF2": -P, "normal_force": P, "tangential_force": Q,
               "contact_width": width, "stuck_width": sr * width, "stick_ratio": sr,
               "friction_dissipation": np.zeros(n) if D is None else D,
               "external_work": np.zeros(n) if W is None else W}
    contact = ContactHistory(nodes=np.arange(M), x=X, y=np.zeros(M), S=X - X[0], scalars=scalars, fields=fields)
    return FEHistory(t=t, plate_U2=np.zeros(n), plate_RF2=P, plate_control=np.zeros(n, int), contact_force=P,
                     contact_half_width=a, sensors={}, newton_iterations=np.zeros(n, int), cutbacks=np.zeros(n, int),
                     contact=contact)


def cattaneo_mindlin_history(dt=0.05, *, press_slip=False, q_of_t=None):
    t_press = np.linspace(0.0, 1.0, 11)
    t_tang = np.arange(1.0 + dt, 1.8 + 1e-9, dt)
    t_slide = 1.8 + 0.15 * np.arange(1, len(SLIDE_RATIOS))
    t = np.concatenate([t_press, t_tang, t_slide])
    P = np.minimum(t, 1.0)
    q = np.clip((t - 1.0) / 0.8, 0.0, 1.0) if q_of_t is None else q_of_t(t)
    Q = MU * P * q
    sr = np.where(P > 0, np.sqrt(np.clip(1.0 - q, 0.0, None)), 0.0)
    slide = t >= 1.8 - 1e-12
    Q[slide] = SLIDE_RATIOS[: slide.sum()] * P[slide]
    sr[slide] = 0.0
    h = history_from(t, P, Q, sr)
    if press_slip:  # a node closing during the press, seen slipping at t = 0.3 s
        st = h.contact.fields["CSTATUS"]
        st[3, np.argmin(np.abs(X - A))] = SLIP
    return h


# -- events ----------------------------------------------------------------------------------------

def test_gross_slip_onset_and_bracket():
    h = cattaneo_mindlin_history()
    g = gross_slip(h, MU)
    assert g.t_onset == pytest.approx(1.8) and g.t_before == pytest.approx(1.75)
    assert g.stick_ratio == 0.0
    assert g.stick_ratio_before == pytest.approx(math.sqrt(1.0 - 0.75 / 0.8))
    assert g.Q_over_P == pytest.approx(SLIDE_RATIOS[0])
    assert g.Q_over_P_before == pytest.approx(MU * 0.75 / 0.8)
    assert g.Q_over_muP == pytest.approx(SLIDE_RATIOS[0] / MU)


def test_first_slip_in_the_press_and_under_load():
    h = cattaneo_mindlin_history(press_slip=True)
    f = first_slip(h, MU)
    assert f.t_onset == pytest.approx(0.3) and f.Q_over_P == 0.0
    fl = first_slip(h, MU, loaded=True)
    # q = 0.0625 at 1.05 s: c/a = sqrt(0.9375) < 1, the outer nodes slip
    assert fl.t_onset == pytest.approx(1.05) and fl.t_before == pytest.approx(1.0)
    assert fl.Q_over_P == pytest.approx(MU * 0.0625) and fl.Q_over_muP == pytest.approx(0.0625)
    assert fl.Q_over_P_before == pytest.approx(0.0)
    # without the closing node, the first slip is the loaded one
    assert first_slip(cattaneo_mindlin_history(), MU).t_onset == pytest.approx(1.05)


def test_apparent_friction_is_the_median_over_gross_slip_rows():
    h = cattaneo_mindlin_history()
    mu_app, rows = apparent_friction(h)
    assert rows == len(SLIDE_RATIOS)
    assert mu_app == pytest.approx(float(np.median(SLIDE_RATIOS)))  # 0.50; the mean is 0.526
    assert abs(mu_app - SLIDE_RATIOS.mean()) > 0.02


def test_stick_ratio_at_levels_on_rows_is_cattaneo_mindlin():
    h = cattaneo_mindlin_history(dt=0.05)  # q steps of 1/16: the levels are rows
    got = stick_ratio_at(h, MU)
    assert [a.level for a in got] == list(LEVELS)
    for a in got:
        assert a.stick_ratio == pytest.approx(math.sqrt(1.0 - a.level), abs=1e-12)
        assert a.t == pytest.approx(1.0 + 0.8 * a.level, abs=1e-12)
    assert loading_branch(h, MU) == (10, 10 + 16)  # from the end of the press (row 10) to the onset


def test_stick_ratio_interpolated_linearly_in_the_load_ratio():
    dt = 0.07  # q steps of 0.0875: no level on a row
    h = cattaneo_mindlin_history(dt=dt)
    q = load_ratio(h, MU)
    for a in stick_ratio_at(h, MU):
        lo, hi = a.bracket
        assert lo < a.level < hi and hi - lo == pytest.approx(dt / 0.8)
        s = (a.level - lo) / (hi - lo)
        chord = (1 - s) * math.sqrt(1 - lo) + s * math.sqrt(1 - hi)
        assert a.stick_ratio == pytest.approx(chord, abs=1e-12)
        # the chord of a concave curve lies below it, by at most (hi - lo)^2 / 8 max|f''|
        exact = math.sqrt(1 - a.level)
        assert 0.0 < exact - a.stick_ratio <= (hi - lo) ** 2 / 8 * 0.25 * (1 - hi) ** -1.5
        assert np.any(np.isclose(q, lo)) and np.any(np.isclose(q, hi))


def test_stick_ratio_interpolates_in_load_ratio_not_in_time():
    # q = ((t - 1)/0.8)^2 and stick ratio 1 - q (both from t): exact in q on any grid, wrong in t
    def q_of_t(t):
        return np.clip((t - 1.0) / 0.8, 0.0, 1.0) ** 2

    t_press = np.linspace(0.0, 1.0, 11)
    t = np.concatenate([t_press, np.arange(1.09, 1.8, 0.09), [1.8, 2.0]])
    P = np.minimum(t, 1.0)
    q = q_of_t(t)
    sr = np.where(P > 0, 1.0 - q, 0.0)
    h = history_from(t, P, MU * P * q, sr)
    for a in stick_ratio_at(h, MU):
        assert a.stick_ratio == pytest.approx(1.0 - a.level, abs=1e-12)


# -- edge cases ------------------------------------------------------------------------------------

def test_never_slips():
    t = np.linspace(0.0, 2.0, 21)
    P = np.minimum(t, 1.0)
    q = 0.6 * np.clip(t - 1.0, 0.0, 1.0)  # up to 0.6
    h = history_from(t, P, MU * P * q, np.where(P > 0, 1.0, 0.0))
    assert first_slip(h, MU) is None and first_slip(h, MU, loaded=True) is None
    assert gross_slip(h, MU) is None
    assert apparent_friction(h) == (None, 0)
    s = contact_summary(h, mu=MU)
    assert s["first_slip"] is None and s["first_slip_reason"] == "no surface node ever slips"
    assert s["gross_slip"] is None and "never falls to zero" in s["gross_slip_reason"]
    assert s["apparent_mu"] is None and s["apparent_mu_reason"]
    at = {a["Q_over_muP"]: a for a in s["stick_ratio_at"]}
    assert at[0.25]["stick_ratio"] == pytest.approx(1.0) and at[0.5]["stick_ratio"] == pytest.approx(1.0)
    assert at[0.75]["stick_ratio"] is None and "0.6" in at[0.75]["reason"]
    assert s["t_loading_end"] == pytest.approx(2.0)  # the largest Q/P: the last row


def test_no_contact():
    t = np.linspace(0.0, 1.0, 6)
    zero = np.zeros(6)
    h = history_from(t, zero, zero, zero, a=zero)
    assert first_contact(h) is None
    s = contact_summary(h, mu=MU)
    assert s["t_first_contact"] is None and s["t_first_contact_reason"]
    for k in ("first_slip", "first_slip_under_load", "gross_slip", "apparent_mu"):
        assert s[k] is None
        assert s[f"{k}_reason"]
    assert s["t_loading_start"] is None and s["t_loading_end"] is None
    assert all(a["stick_ratio"] is None and a["reason"] == "no contact" for a in s["stick_ratio_at"])
    assert s["friction_dissipation"] == 0.0 and s["max_contact_width"] == 0.0
    assert s["max_shear_stress"]["stress"] is None  # no frames


def test_without_friction_the_load_ratio_levels_are_undefined():
    h = cattaneo_mindlin_history()
    s = contact_summary(h, mu=0.0)
    assert all(a["stick_ratio"] is None and "mu = 0" in a["reason"] for a in s["stick_ratio_at"])
    assert s["gross_slip"]["Q_over_muP"] is None
    assert s["gross_slip"]["t_onset"] == pytest.approx(1.8)


def test_zero_stick_ratio_at_first_contact_is_not_gross_slip():
    # the nodes closing at 0.1 and 0.2 s are seen slipping (stick ratio 0); stuck from 0.3 s, gross slip at 0.9 s
    t = np.linspace(0.0, 1.0, 11)
    P = np.minimum(t / 0.5, 1.0)
    sr = np.array([0.0, 0.0, 0.0, 1, 1, 1, 0.8, 0.5, 0.2, 0.0, 0.0])
    Q = MU * P * np.array([0, 0, 0, 0, 0, 0, 0.3, 0.7, 0.95, 1.0, 1.0])
    h = history_from(t, P, Q, sr)
    g = gross_slip(h, MU)
    assert g.t_onset == pytest.approx(0.9)
    # the apparent coefficient counts the rows from the onset only (not the unloaded 0.1, 0.2 s)
    assert apparent_friction(h, g) == (pytest.approx(MU), 2)
    # only ever slipping: it never falls to zero from a stuck state
    h2 = history_from(t, P, Q, np.zeros(11))
    assert gross_slip(h2, MU) is None


# -- stresses --------------------------------------------------------------------------------------

def test_max_shear_and_von_mises_closed_forms():
    tau, sig = 3.0, 4.0
    S = np.array([
        [0.0, 0.0, tau, 0.0],  # pure shear: tau, sqrt(3) tau
        [sig, 0.0, 0.0, 0.0],  # uniaxial: sig/2, sig
        [0.0, 0.0, 0.0, sig],  # out-of-plane only: 0, sig
        [-7.0, -7.0, 0.0, -7.0],  # hydrostatic: 0, 0
        [2.0, -2.0, 0.0, 0.0],  # in-plane pure shear in principal axes: 2, sqrt(12)
    ])
    assert max_shear(S) == pytest.approx([tau, sig / 2, 0.0, 0.0, 2.0])
    assert von_mises(S) == pytest.approx([math.sqrt(3) * tau, sig, sig, 0.0, math.sqrt(12.0)])


def frame(t, S):
    n = len(S)
    return FEFrame(t=t, u=np.zeros((n, 2)), LE=np.zeros((n, 4)), S=S, CPRESS=np.zeros(n), COPEN=np.zeros(n))


def test_stress_peaks_where_and_when():
    n = 6
    pos = np.column_stack([np.arange(n) * 1e-3, -np.arange(n) * 2e-3])
    S0 = np.zeros((n, 4))
    S1 = np.zeros((n, 4))
    S1[2] = [0.0, 0.0, 1.0e4, 0.0]  # Tresca 1e4, von Mises 1.73e4
    S1[4] = [-1e6, -1e6, 0.0, -1e6]  # hydrostatic: neither
    S2 = np.zeros((n, 4))
    S2[5] = [1.9e4, 0.0, 0.0, 0.0]  # Tresca 0.95e4, von Mises 1.9e4
    S2[1] = [0.0, 0.0, 0.0, -1.8e4]  # S33 only: von Mises 1.8e4
    frames = [frame(0.0, S0), frame(1.0, S1), frame(2.0, S2), frame(3.0, S1)]  # a tie: the first is kept
    sh = stress_peak(frames, max_shear, pos)
    assert sh == {"stress": pytest.approx(1e4), "node": 2, "x": pytest.approx(2e-3), "y": pytest.approx(-4e-3),
                  "t": 1.0}
    vm = stress_peak(frames, von_mises, pos)
    assert vm["stress"] == pytest.approx(1.9e4) and vm["node"] == 5 and vm["t"] == 2.0
    assert vm["x"] == pytest.approx(5e-3) and vm["y"] == pytest.approx(-10e-3)
    # restricted to a node set
    vm_sub = stress_peak(frames, von_mises, pos, nodes=np.array([0, 1, 2]))
    assert vm_sub["node"] == 1 and vm_sub["stress"] == pytest.approx(1.8e4)
    # without positions: node and time only
    bare = stress_peak(frames, von_mises)
    assert bare["node"] == 5 and bare["x"] is None and bare["reason"]


# -- the summary block -----------------------------------------------------------------------------

def test_contact_summary_energies_forces_and_units():
    h = cattaneo_mindlin_history()
    n = h.n
    D = np.linspace(0.0, 2e-4, n)
    W = np.concatenate([np.linspace(0.0, 5e-4, n - 2), [4e-4, 3.5e-4]])  # the last is not the largest
    h = history_from(h.t, h.contact.scalars["normal_force"], h.contact.scalars["tangential_force"],
                     h.contact.scalars["stick_ratio"], D=D, W=W)
    S = np.zeros((3, 4))
    S[1, 2] = 5e3
    s = contact_summary(h, [frame(1.0, S)], mu=MU, positions=np.zeros((3, 2)))
    assert s["friction_dissipation"] == pytest.approx(2e-4)
    assert s["external_work"] == pytest.approx(3.5e-4)
    assert s["max_normal_force"] == pytest.approx(1.0)
    assert s["max_tangential_force"] == pytest.approx(SLIDE_RATIOS.max())
    assert s["max_contact_width"] == pytest.approx(2 * A)
    assert s["t_first_contact"] == pytest.approx(0.1)
    assert s["t_loading_start"] == pytest.approx(1.0) and s["t_loading_end"] == pytest.approx(1.8)
    assert s["max_shear_stress"]["stress"] == pytest.approx(5e3) and s["max_shear_stress"]["node"] == 1
    assert s["apparent_mu"] == pytest.approx(0.5) and s["gross_slip_rows"] == len(SLIDE_RATIOS)
    # every number has a unit in the summary's table
    table = units_table({"contact": s})
    missing = []

    def walk(d):
        if isinstance(d, dict):
            for k, v in d.items():
                number = isinstance(v, (int, float)) and not isinstance(v, bool)
                numbers = isinstance(v, list) and all(isinstance(x, (int, float)) for x in v)
                if (number or numbers) and k not in table:
                    missing.append(k)
                walk(v)
        elif isinstance(d, list):
            for v in d:
                walk(v)

    walk(s)
    assert not missing, missing
    assert all(SUMMARY_UNITS[k] == u for k, u in UNITS.items())
    assert table["stress"] == "Pa" and table["friction_dissipation"] == "J" and table["t_onset"] == "s"


def test_reference_positions_are_checked_against_the_contact_nodes():
    h = cattaneo_mindlin_history()
    nodes = np.column_stack([X, np.zeros(M)])  # the contact history's surface nodes are nodes 0..M-1
    out = SimpleNamespace(history=h, frames=[frame(1.0, np.zeros((M, 4)))])
    assert np.array_equal(reference_positions(None, out, SimpleNamespace(nodes=nodes)), nodes)
    moved = nodes + [0.0, 1e-6]  # another mesh: not the run's
    assert reference_positions(None, out, SimpleNamespace(nodes=moved)) is None
    assert reference_positions(None, out, SimpleNamespace(nodes=nodes[:-1])) is None  # not the frames' size
    assert reference_positions(None, SimpleNamespace(history=h, frames=[]), SimpleNamespace(nodes=nodes)) is None

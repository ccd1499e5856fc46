"""FE metrics (fingersim.post.fe_metrics) against closed forms of synthetic creep-recovery histories.

After release the synthetic strain is LE22(t) = -A exp(-(t - 7)/tau), before it ramps to -A1 at
1 s, creeps linearly to -B at 6 s and unloads linearly to -A at 7 s. Then, exactly,

* reference at release (7 s): threshold 0.1 A, recovery time tau ln 10;
* reference at unload start (6 s): threshold 0.1 B, recovery time tau ln(10 A / B) (10 A > B),
  0 if A < 0.1 B (already recovered when the force reaches zero);
* residual at 17 s: -A exp(-10 / tau).

Linear interpolation between increments costs O(dt^2) on the exponential: checked as a rate.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from fingersim.engine.fe.output import FEFrame, FEHistory
from fingersim.post.fe_metrics import (
    CREEP_PROTOCOL, UNITS, Protocol, fe_summary, recovery_time, residual_LE22, study_row, units_table, value_at,
)

A1, A, B, TAU = 0.10, 0.10, 0.15, 0.3


def creep_strain(t, a1=A1, a=A, b=B, tau=TAU):
    t = np.asarray(t, dtype=float)
    return np.select(
        [t <= 1.0, t <= 6.0, t <= 7.0],
        [-a1 * t, -(a1 + (b - a1) * (t - 1.0) / 5.0), -(b + (a - b) * (t - 6.0))],
        -a * np.exp(-(t - 7.0) / tau),
    )


def grid(dt, t_end=17.0):
    # the engine lands exactly on 1, 6, 7 s; so does this grid
    n = round(t_end / dt)
    return np.linspace(0.0, t_end, n + 1)


def history(t, sensors):
    n = len(t)
    F = 10.0 * np.clip(np.minimum(t, 7.0 - t), 0.0, 1.0)
    return FEHistory(
        t=t, plate_U2=-1e-3 * F / 10, plate_RF2=F, plate_control=np.where(t < 7.0, 0, 2), contact_force=F,
        contact_half_width=2e-3 * F / 10, sensors=sensors, newton_iterations=np.r_[0, np.full(n - 1, 3)],
        cutbacks=np.r_[np.zeros(n - 2, int), 1, 0] if n > 2 else np.zeros(n, int),
    )


# -- recovery time: closed forms ------------------------------------------------------------------

@pytest.mark.parametrize("dt", [0.01, 0.004])
def test_recovery_time_matches_closed_forms_both_readings(dt):
    t = grid(dt)
    le = creep_strain(t)
    at_release = recovery_time(t, le, t_release=7.0, t_ref=7.0)
    at_unload = recovery_time(t, le, t_release=7.0, t_ref=6.0)
    assert at_release.reason is None and at_unload.reason is None
    tol = dt ** 2 / (8 * TAU) * 2  # linear interpolation of an exponential
    assert at_release.time == pytest.approx(TAU * math.log(10.0), abs=tol)
    assert at_unload.time == pytest.approx(TAU * math.log(10.0 * A / B), abs=tol)
    assert at_release.LE22_ref == pytest.approx(-A) and at_unload.LE22_ref == pytest.approx(-B)
    assert at_release.threshold == pytest.approx(0.1 * A) and at_unload.threshold == pytest.approx(0.1 * B)
    assert at_release.t_recovered == pytest.approx(7.0 + at_release.time)
    # default reference instant: the release
    assert recovery_time(t, le).time == at_release.time


@pytest.mark.parametrize("dt", [0.04, 0.02, 0.01, 0.005, 0.0025])
def test_recovery_time_error_within_the_interpolation_bound(dt):
    # |f - f_lin| <= dt^2/8 max|f''| and the crossing moves by that over |f'|: dt^2 / (8 tau),
    # up to exp(dt/tau) for the variation of f''/f' over one increment
    exact = TAU * math.log(10.0)
    t = grid(dt)
    err = recovery_time(t, creep_strain(t)).time - exact
    assert 0.0 <= err <= dt ** 2 / (8 * TAU) * math.exp(dt / TAU)  # the chord lies above |f|: later


def test_recovery_exact_on_piecewise_linear_data():
    # |LE22| from 1 to 0 linearly over 7..9 s: threshold 0.1 is crossed at 8.8 s exactly
    t = np.array([0.0, 6.0, 7.0, 9.0, 17.0])
    le = np.array([0.0, -1.2, -1.0, 0.0, 0.0])
    r = recovery_time(t, le, 7.0, 7.0)
    assert r.time == pytest.approx(1.8, abs=1e-12)
    r6 = recovery_time(t, le, 7.0, 6.0)  # threshold 0.12: 1 - s/2 = 0.12
    assert r6.time == pytest.approx(2 * 0.88, abs=1e-12)


def test_recovery_already_below_at_release_is_zero():
    t = grid(0.01)
    le = creep_strain(t, a=0.01, b=0.15)  # LE22(7) = -0.01 < 0.1 * 0.15
    assert recovery_time(t, le, 7.0, 6.0).time == 0.0
    assert recovery_time(t, le, 7.0, 7.0).time == pytest.approx(TAU * math.log(10.0), abs=1e-4)


def test_recovery_must_stay_below():
    # dips below the threshold, comes back above, then recovers for good: the last crossing counts
    t = np.array([6.0, 7.0, 8.0, 9.0, 10.0, 11.0, 12.0])
    le = np.array([-1.0, -1.0, -0.05, -0.5, -0.3, -0.05, -0.01])
    r = recovery_time(t, le, 7.0, 7.0)
    assert r.t_recovered == pytest.approx(10.0 + (0.3 - 0.1) / (0.3 - 0.05))


def test_recovery_crossing_through_a_sign_change():
    # from +0.5 to -0.05 over one increment: |LE22| = 0.1 where the interpolant is +0.1
    t = np.array([6.0, 7.0, 8.0, 9.0])
    for sign in (1.0, -1.0):
        le = sign * np.array([1.0, 0.5, -0.05, 0.0])
        r = recovery_time(t, le, 7.0, 6.0)
        assert r.time == pytest.approx(0.4 / 0.55, abs=1e-12)


def test_no_recovery_within_the_run_gives_none_with_a_reason():
    t = grid(0.01)
    slow = creep_strain(t, tau=20.0)  # recovery tau ln 10 = 46 s > the 10 s left
    r = recovery_time(t, slow, 7.0, 7.0)
    assert r.time is None and r.t_recovered is None
    assert "not recovered" in r.reason and "17" in r.reason
    short = t[t <= 5.0]
    r = recovery_time(short, creep_strain(short), 7.0, 7.0)
    assert r.time is None and "reference instant" in r.reason
    r = recovery_time(short, creep_strain(short), 7.0, 3.0)
    assert r.time is None and "before the release" in r.reason
    zero = np.zeros_like(t)
    r = recovery_time(t, zero)
    assert r.time == 0.0 and "nothing to recover" in r.reason


def test_recovery_refuses_bad_input():
    t = grid(0.1)
    with pytest.raises(ValueError, match="fraction"):
        recovery_time(t, creep_strain(t), fraction=1.5)
    with pytest.raises(ValueError, match="non-finite"):
        recovery_time(t, np.where(t > 8, np.nan, creep_strain(t)))
    with pytest.raises(ValueError, match="increase"):
        recovery_time(t[::-1], creep_strain(t))


def test_fraction_is_a_parameter():
    t = grid(0.002)
    r = recovery_time(t, creep_strain(t), 7.0, 7.0, fraction=0.05)
    assert r.time == pytest.approx(TAU * math.log(20.0), abs=1e-5)


# -- residual, protocol, interpolation ----------------------------------------------------------

def test_residual_10_s_after_release():
    t = grid(0.01)
    v, why = residual_LE22(t, creep_strain(t, tau=4.0))
    assert why is None
    assert v == pytest.approx(-A * math.exp(-10.0 / 4.0), rel=1e-12)  # 17 s is a grid point
    t_off = np.linspace(0.0, 17.0, 1234)  # not a grid point: linear interpolation
    v, _ = residual_LE22(t_off, creep_strain(t_off, tau=4.0))
    assert v == pytest.approx(-A * math.exp(-10.0 / 4.0), rel=1e-5)
    v, why = residual_LE22(t[t <= 12.0], creep_strain(t[t <= 12.0]))
    assert v is None and "17" in why


def test_value_at_bounds():
    t = np.array([0.0, 1.0, 2.0])
    y = np.array([0.0, 2.0, 4.0])
    assert value_at(t, y, 1.5) == 3.0
    assert value_at(t, y, 2.0 + 1e-12) == 4.0  # round-off past the end is the end
    assert value_at(t, y, 2.1) is None and value_at(t, y, -0.1) is None


def test_protocol_from_the_amplitude_table():
    p = Protocol.from_amplitude([0.0, 1.0, 6.0, 7.0, 17.0], [0.0, 1.0, 1.0, 0.0, 0.0])
    assert p == CREEP_PROTOCOL
    p = Protocol.from_amplitude([0.0, 0.5, 3.0, 3.5, 20.0], [0.0, 10.0, 10.0, 0.0, 0.0], residual_delay=5.0)
    assert (p.t_load_end, p.t_unload_start, p.t_release, p.t_end, p.residual_delay) == (0.5, 3.0, 3.5, 20.0, 5.0)
    assert p.reference_time("unload_start") == 3.0 and p.reference_time("release") == 3.5
    with pytest.raises(ValueError, match="never released"):
        Protocol.from_amplitude([0.0, 1.0, 2.0], [0.0, 1.0, 1.0])
    with pytest.raises(ValueError, match="t_load_end"):
        Protocol(t_load_end=2.0, t_unload_start=1.0)
    with pytest.raises(ValueError, match="recovery_fraction"):
        Protocol(recovery_fraction=0.0)
    assert Protocol.from_dict(CREEP_PROTOCOL.to_dict()) == CREEP_PROTOCOL


# -- the summary ------------------------------------------------------------------------------------

def synthetic_frames(n_node=7):
    frames = []
    for t, p in ((0.0, 0.0), (1.0, 2.0e5), (6.0, 2.5e5), (7.0, 0.0)):
        cp = np.zeros(n_node)
        cp[0] = p
        frames.append(FEFrame(t, np.zeros((n_node, 2)), np.zeros((n_node, 4)), np.zeros((n_node, 4)), cp,
                              np.full(n_node, np.nan)))
    return frames


def test_fe_summary_per_sensor_metrics_and_units():
    t = grid(0.01)
    le_s, le_b = creep_strain(t), creep_strain(t, a1=0.05, a=0.04, b=0.06, tau=20.0)
    sensors = {
        "surface": {"U2": 1e-2 * le_s, "LE22": le_s, "S22": 1e6 * le_s},
        "above_bone": {"U2": 5e-3 * le_b, "LE22": le_b, "S22": 5e5 * le_b},
    }
    h = history(t, sensors)
    s = fe_summary(h, synthetic_frames(), wall_time=12.5)
    sm = s["sensors"]["surface"]
    assert sm["max_abs_LE22"] == pytest.approx(B) and sm["t_max_abs_LE22"] == pytest.approx(6.0)
    assert sm["max_abs_U2"] == pytest.approx(1e-2 * B)
    assert sm["max_abs_S22"] == pytest.approx(1e6 * B)
    assert sm["creep_LE22_hold"] == pytest.approx(-(B - A1))
    assert sm["creep_U2_hold"] == pytest.approx(-1e-2 * (B - A1))
    assert sm["recovery"]["release"]["recovery_time"] == pytest.approx(TAU * math.log(10), abs=1e-4)
    assert sm["recovery"]["unload_start"]["recovery_time"] == pytest.approx(TAU * math.log(10 * A / B), abs=1e-4)
    assert sm["residual_LE22"] == pytest.approx(-A * math.exp(-10 / TAU))
    assert sm["t_residual"] == 17.0
    sb = s["sensors"]["above_bone"]
    assert sb["recovery"]["release"]["recovery_time"] is None and sb["recovery"]["release"]["reason"]
    assert sb["residual_LE22"] == pytest.approx(-0.04 * math.exp(-10 / 20.0))
    assert s["peak_CPRESS"] == 2.5e5 and s["t_peak_CPRESS"] == 6.0
    assert s["increments"] == len(t) - 1
    assert s["newton_iterations"] == 3 * (len(t) - 1) and s["max_newton_iterations"] == 3
    assert s["cutbacks"] == 1
    assert s["wall_time"] == 12.5
    assert s["max_contact_force"] == pytest.approx(10.0)
    assert s["protocol"] == CREEP_PROTOCOL.to_dict()
    # every numeric key has its unit
    for k in ("recovery_time", "residual_LE22", "max_abs_U2", "peak_CPRESS", "t_ref", "wall_time", "t_release"):
        assert s["units"][k] == UNITS[k]
    assert s["units"] == units_table(s)
    row = study_row(s, material="silicone", skin_thickness=3e-3)
    assert row["recovery_time_release"] == sm["recovery"]["release"]["recovery_time"]
    assert row["residual_LE22"] == sm["residual_LE22"] and row["skin_thickness"] == 3e-3


def test_fe_summary_without_frames_and_with_another_protocol():
    t = grid(0.01, t_end=25.0)
    le = creep_strain(t)
    h = history(t, {"surface": {"U2": le, "LE22": le, "S22": le}})
    s = fe_summary(h, (), protocol=Protocol(t_end=25.0, residual_delay=15.0))
    assert s["peak_CPRESS"] is None and s["peak_CPRESS_reason"]
    assert s["sensors"]["surface"]["residual_LE22"] == pytest.approx(-A * math.exp(-15 / TAU))
    assert s["wall_time"] is None and s["frames"] == 0


def test_an_elastic_skin_has_recovered_at_release():
    """The strain of an elastic skin follows the load: at release it is zero to round-off, so the
    release reading's recovery time is 0 s (not 'never'), and so is the unloading-start reading's."""
    from fingersim.post.fe_metrics import recovery_time

    t = np.linspace(0.0, 17.0, 341)
    le = -0.2 * np.interp(t, [0, 1, 6, 7, 17], [0, 1, 1, 0, 0]) + 1e-15 * np.sin(t)
    r = recovery_time(t, le, t_release=7.0, t_ref=7.0)
    assert r.time == 0.0 and "round-off" in r.reason
    assert recovery_time(t, le, t_release=7.0, t_ref=6.0).time == 0.0
    visco = le - 0.01 * np.where(t >= 6.0, np.exp(-(t - 6.0) / 2.0), 0.0)  # still strained at release
    assert recovery_time(t, visco, t_release=7.0, t_ref=7.0).time > 0.0

"""The compensation report's metrics on synthetic signals with closed-form answers: a first-order
lag's t90 and t10 delays are tau ln 10, its recovery time tau ln 10, and the 1D Prony solid's creep
compensated back gives zero lag and zero error."""
import math

import numpy as np
import pytest

from fingersim.sensing import Compensator, creep
from fingersim.studies.compensation import (first_crossing, peak_error, recovery, t10_lag, t90_lag,
                                            uniform)

TAU = 0.3  # [s]
DT = 1e-4  # [s]


def test_first_crossing_on_the_linear_interpolant():
    t = np.array([0.0, 1.0, 2.0, 3.0])
    y = np.array([0.0, 0.5, 1.0, 0.0])
    assert first_crossing(t, y, 0.9) == pytest.approx(1.8, abs=1e-15)
    assert first_crossing(t, y, 0.25, 2.0, rising=False) == pytest.approx(2.75, abs=1e-15)
    assert first_crossing(t, y, 0.0) == 0.0  # already there at the start
    assert first_crossing(t, y, 2.0) is None
    assert first_crossing(t, y, 0.5, 4.0) is None


def test_first_order_lag_of_a_step_t90_is_tau_ln10():
    t = np.arange(0.0, 40 * TAU, DT)
    load = np.ones_like(t)  # a step at t = 0
    y = -3.0 * (1.0 - np.exp(-t / TAU))  # a negative gain: signs are normalised
    lag = t90_lag(t, y, load, t_ref=t[-1])
    assert lag == pytest.approx(TAU * math.log(10.0), rel=1e-6)
    assert t90_lag(t, load, load, t_ref=t[-1]) == 0.0


def test_first_order_lag_of_a_release_t10_and_recovery_are_tau_ln10():
    t1 = 2.0
    t = np.arange(0.0, t1 + 40 * TAU, DT)
    load = np.where(t <= t1, 1.0, 0.0)
    y = np.where(t <= t1, 1.0, np.exp(-(t - t1) / TAU))
    # the sampled load falls to 10 % 0.9 samples after t1 (on its interpolant)
    assert t10_lag(t, y, load, t_ref=t1) == pytest.approx(TAU * math.log(10.0), abs=DT)
    # the study's recovery metric, reference at the release: |y| below 10 % of y(t1)
    assert recovery(t, y, t_release=t1, t_ref=t1) == pytest.approx(TAU * math.log(10.0), rel=1e-6)
    # reference at 1 s (y = 1), the signal at 50 % of it from the release on: tau ln 5
    z = np.where(t <= t1, 1.0, 0.5 * np.exp(-(t - t1) / TAU))
    assert recovery(t, z, t_release=t1, t_ref=1.0) == pytest.approx(TAU * math.log(5.0), abs=DT)
    assert recovery(t, 0.05 * z, t_release=t1, t_ref=1.0) == pytest.approx(TAU * math.log(5.0), abs=DT)
    # already at 5 % of the reference at the release: recovered at once
    assert recovery(t, np.where(t <= t1, 1.0, 0.05 * np.exp(-(t - t1) / TAU)), t1, 1.0) < DT  # the sampled jump


def test_peak_error_relative_to_the_peak_load():
    t = np.linspace(0.0, 1.0, 1001)
    load = 10.0 * np.sin(np.pi * t)
    est = load + 0.5 * np.exp(-((t - 0.3) / 0.05) ** 2)
    assert peak_error(est, load) == pytest.approx(0.05, rel=1e-12)
    assert peak_error(load, load) == 0.0


def test_uniform_resampling_keeps_the_ends_and_the_smallest_step():
    t = np.array([0.0, 0.01, 0.5, 1.7])
    tu, yu, dt = uniform(t, 2.0 * t, max_dt=1.0)
    assert tu[0] == 0.0 and tu[-1] == 1.7 and np.allclose(np.diff(tu), dt)
    assert dt <= 0.01 and dt == pytest.approx(1.7 / 170)
    assert np.allclose(yu, 2.0 * tu)
    assert uniform(t, t, max_dt=1e-3)[2] == pytest.approx(1e-3)


@pytest.mark.parametrize("material", ["gls40_silicone", "poly74_45_polyurethane"])
def test_the_1d_solid_creep_is_undone_to_zero_lag(material):
    """On the protocol's load, the 1D Prony solid's creep lags; the filter gives it back exactly."""
    dt = 1e-3
    t = np.arange(0.0, 17.0 + dt / 2, dt)
    load = np.interp(t, [0.0, 1.0, 6.0, 7.0, 17.0], [0.0, 10.0, 10.0, 0.0, 0.0])
    strain = creep(material, dt, load)
    est = Compensator(material, dt).run(strain)
    assert t90_lag(t, strain, load, 6.0) > 0.0 and t10_lag(t, strain, load, 6.0) > 0.0
    assert abs(t90_lag(t, est, load, 6.0)) < 1e-9 and abs(t10_lag(t, est, load, 6.0)) < 1e-9
    assert peak_error(est, load) < 1e-12
    assert recovery(t, est, 7.0, 6.0) == 0.0

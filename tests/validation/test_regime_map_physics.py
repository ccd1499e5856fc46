"""Slow validation (`make validate`): the regime map against the physics of the lumped finger.

Without gravity the equations are linear in the loads, so the regime depends on
r = F_T / (mu F_N) only: scaling both loads scales the whole trajectory. And global momentum
balance puts the stop/accelerate boundary exactly at r = 1.
"""
import numpy as np
import pytest

import fingersim as fs
from fingersim.studies.regime_map import regime_map, with_bone_load

pytestmark = pytest.mark.validate

MU = 1.5


@pytest.fixture(scope="module")
def base():
    return fs.shipped_case("slide_340gf")


@pytest.fixture(scope="module")
def client():
    """One local Dask cluster for the module's maps (each map is a sweep)."""
    from distributed import Client, LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, dashboard_address=None) as cluster, Client(cluster) as c:
        yield c


def test_trajectories_scale_with_the_loads(base):
    # linearity: (F_T, F_N) -> s (F_T, F_N) scales every displacement by s, at every step
    a = fs.run(with_bone_load(base, 4.0, 3.0)).trajectory
    b = fs.run(with_bone_load(base, 8.0, 6.0)).trajectory
    scale = np.abs(a.q).max()
    assert np.abs(2 * a.q - b.q).max() <= 1e-9 * scale
    assert (a.cstatus == b.cstatus).all()


def test_regime_depends_on_r_only(base, client):
    r_values = np.array([0.5, 0.8, 0.9, 0.97, 1.03, 1.2])
    for F_N in (1.5, 3.0, 4.5):
        pts = regime_map(base, np.array([F_N]), r_values * MU * F_N, client=client)
        regimes = [p.regime for p in pts]
        if F_N == 1.5:
            reference = regimes
        assert regimes == reference, (F_N, regimes, reference)
    # the boundary of gross sliding is r = 1 (momentum balance)
    assert reference[3] == "stick_slip_then_stop" and reference[4] == "accelerating"


def test_onset_of_stick_slip_under_step_loads(base, client):
    # the brief: with loads applied as steps, dynamic overshoot starts stick-slip around r ~ 0.7
    r = np.linspace(0.55, 0.85, 7)
    pts = regime_map(base, np.array([3.0]), r * MU * 3.0, client=client)
    first = next(p.r for p in pts if p.regime == "stick_slip_then_stop")
    assert 0.6 < first < 0.8
    assert all(p.regime == "no_slip" for p in pts if p.r < first)


def test_accelerating_cases_follow_momentum_balance(base):
    for r in (1.1, 1.5, 2.0):
        F_N = 3.0
        s = fs.run(with_bone_load(base, r * MU * F_N, F_N)).summary
        assert s["regime"] == "accelerating"
        assert s["final_acceleration"] == pytest.approx((r - 1) * MU * F_N / 0.06, rel=2e-3)

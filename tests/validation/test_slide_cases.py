"""Every shipped case runs and gives the number physics predicts for it.

Seed 000's own claims are checked against momentum balance, not against its figure: with
mu F_N < F_T the finger must accelerate at (F_T - mu F_N) / M_total (no gravity).
"""
import pytest

import fingersim as fs

GF = 9.80665e-3
M_TOTAL = 15 * 4.0e-3  # [kg]


@pytest.mark.parametrize("name, F_N_gf, F_T", [("slide_340gf", 340, 6.9), ("slide_280gf", 280, 6.9),
                                               ("slide_reading_4p6N_280gf", 280, 4.6)])
def test_literal_loads_accelerate_as_momentum_balance_says(name, F_N_gf, F_T):
    s = fs.run(fs.shipped_case(name)).summary
    a = (F_T - 1.5 * F_N_gf * GF) / M_TOTAL
    assert s["regime"] == "accelerating"
    # the fit is over the final window, after the rear has lifted and the lattice settled;
    # alpha*M damping (1e-7 1/s) and the settling transient are below 1e-3 relative
    assert s["final_acceleration"] == pytest.approx(a, rel=2e-3)
    assert s["sliding_acceleration_theory"] == pytest.approx(a, rel=1e-12)
    assert s["max_lcp_residual"] < 1e-12


def test_reading_4p6N_340gf_stick_slips_then_stops():
    s = fs.run(fs.shipped_case("slide_reading_4p6N_340gf")).summary
    assert s["r"] == pytest.approx(4.6 / (1.5 * 340 * GF))
    assert s["regime"] == "stick_slip_then_stop" and s["regime_settled"]
    assert s["stick_slip_episodes"] >= 1
    assert abs(s["final_velocity"]) < 1e-6
    # the front contact e5 slides about 1.5 mm before the stop; the lifted rear travels in the air
    assert 1e-3 < s["slip_distance"] < 3e-3  # [m]
    assert s["slip_distance"] <= s["bone_displacement"]


def test_spring_drive_settles_to_the_drive_speed():
    s = fs.run(fs.shipped_case("slide_spring_drive_280gf")).summary
    assert s["regime"] == "steady_sliding"
    assert s["final_velocity"] == pytest.approx(0.020, rel=1e-3)


def test_every_shipped_lumped_case_validates_and_runs():
    # (the FE cases have their own smoke tests: a full FE protocol is too long for this loop)
    for name in fs.shipped_cases():
        case = fs.shipped_case(name)
        if case.engine != "lumped":
            continue
        assert case.description
        res = fs.run(case)
        assert res.summary["status"] == "ok"
        assert res.summary["steps"] == round(case.integrator.duration / case.integrator.dt)

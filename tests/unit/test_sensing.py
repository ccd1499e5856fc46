"""The compensation of the skin's delay (fingersim.sensing): exactness, order, round trip, noise,
regularisation, streaming, calibration, and the ``fingersim compensate`` command."""
from __future__ import annotations

import csv
import math

import numpy as np
import pytest
from typer.testing import CliRunner

from fingersim.cli import app
from fingersim.errors import CaseError
from fingersim.materials import load_material
from fingersim.sensing import (Compensator, calibrate, creep, high_frequency_gain, impulse_response, noise_gain,
                               prony_ratios)

GLS = "gls40_silicone"          # g = (0.05, 0.02), tau = (0.05, 0.5) s
PU = "poly74_45_polyurethane"   # g = (0.2, 0.12, 0.05), tau = (0.5, 5, 50) s
ELASTIC = "human_fingertip_oprisan2016_upper"
runner = CliRunner()


def reference_sine(g, tau, w, t):
    """sigma / E_inf for eps = sin(w t) from rest, closed form of the relaxation convolution."""
    s = np.sin(w * t)
    for gi, ti in zip(g, tau):
        s -= gi / ti * (np.sin(w * t) / ti - w * np.cos(w * t) + w * np.exp(-t / ti)) / (1 / ti ** 2 + w ** 2)
    return s / (1.0 - sum(g))


def test_closed_form_reference_is_the_convolution():
    from scipy.integrate import quad

    law = load_material(GLS)
    w, t = 2 * math.pi * 2.0, 0.83
    E = lambda s: float(law.relaxation_function(s))  # noqa: E731  (E(t) / E0)
    sig = quad(lambda s: E(t - s) * w * math.cos(w * s), 0.0, t, limit=200, epsabs=1e-13)[0]
    assert sig / (1 - sum(law.g)) == pytest.approx(reference_sine(law.g, law.tau, w, np.array(t)), abs=1e-11)


def test_second_order_on_a_smooth_input():
    g, tau = prony_ratios(GLS)
    w, T = 2 * math.pi * 2.0, 1.0
    errs = []
    for n in (25, 50, 100, 200, 400):
        t = np.linspace(0.0, T, n + 1)
        y = Compensator(GLS, T / n).run(np.sin(w * t))
        tc = t[:: n // 25]
        errs.append(np.abs(y[:: n // 25] - reference_sine(g, tau, w, tc)).max())
    orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert (orders >= 1.9).all(), (errs, orders)
    assert orders[-1] == pytest.approx(2.0, abs=0.05)


def test_exact_for_piecewise_linear_strain():
    # a ramp to 1 over 1 s then a hold: the closed form of the convolution, to round-off
    g, tau = prony_ratios(PU)
    dt = 0.01
    t = np.arange(0.0, 3.0 + dt / 2, dt)
    eps = np.minimum(t, 1.0)
    ref = eps.copy()
    for gi, ti in zip(g, tau):
        q_ramp = lambda s: gi * (s - ti * (-np.expm1(-s / ti)))  # noqa: E731
        ref -= q_ramp(t) - q_ramp(np.maximum(t - 1.0, 0.0))  # a ramp up, and a ramp down from 1 s
    ref /= 1.0 - g.sum()
    assert np.abs(Compensator(PU, dt).run(eps) - ref).max() < 1e-12
    # any piecewise-linear history: refining its grid leaves the outputs at the coarse times unchanged
    rng = np.random.default_rng(1)
    x = np.cumsum(rng.standard_normal(200)) * 1e-3
    tc = np.arange(200) * 0.02
    tf = np.arange(200 * 5 - 4) * 0.004
    yc = Compensator(GLS, 0.02).run(x)
    yf = Compensator(GLS, 0.004).run(np.interp(tf, tc, x))
    assert np.abs(yf[::5] - yc).max() < 1e-13


def test_creep_then_compensate_round_trip():
    rng = np.random.default_rng(2)
    u = np.cumsum(rng.standard_normal(20000)) * 1e-3
    for mat, dt in ((GLS, 1e-3), (PU, 1e-2), (PU, 1e-5)):
        x = creep(mat, dt, u)
        assert np.abs(Compensator(mat, dt).run(x) - u).max() < 1e-12 * max(1.0, np.abs(u).max())
        assert np.abs(creep(mat, dt, Compensator(mat, dt).run(u)) - u).max() < 1e-12 * max(1.0, np.abs(u).max())


def test_creep_of_a_step_is_the_materials_creep():
    g, tau = prony_ratios(PU)
    x = creep(PU, 0.01, np.ones(100_001))  # 1000 s: 20 of the longest relaxation times
    assert x[0] == pytest.approx(1.0 - g.sum(), rel=1e-14)  # instantaneous: sigma / E0
    assert np.all(np.diff(x) > 0)
    assert x[-1] == pytest.approx(1.0, abs=1e-7)  # long-term: sigma / E_inf


def test_high_frequency_and_noise_gains():
    g, _ = prony_ratios(PU)
    assert high_frequency_gain(PU) == pytest.approx(1 / (1 - g.sum()))
    assert high_frequency_gain(PU, gain=-2.0) == pytest.approx(2 / (1 - g.sum()))
    # the exact discrete noise gain is the impulse response's sum of squares
    for mat, dt, tr in ((GLS, 1e-3, 0.0), (GLS, 1e-2, 5e-3), (PU, 0.05, 0.02)):
        h = impulse_response(mat, dt, int(30 * max(prony_ratios(mat)[1].max(), tr) / dt))
        h = impulse_response(mat, dt, h.size, tau_r=tr)
        assert h.sum() == pytest.approx(1.0, abs=1e-9)  # unit static gain
        assert noise_gain(mat, dt, tau_r=tr) == pytest.approx(math.sqrt((h ** 2).sum()), rel=1e-10)
    # below the high-frequency gain, and close to it for dt << tau
    for mat in (GLS, PU):
        for dt in (1e-4, 1e-3, 1e-2):
            ng, hf = noise_gain(mat, dt), high_frequency_gain(mat)
            assert ng <= hf and ng == pytest.approx(hf, rel=0.01 if dt < 1e-2 else 0.03)


@pytest.mark.parametrize("mat", [GLS, PU])
def test_white_noise_is_amplified_by_the_noise_gain(mat):
    rng = np.random.default_rng(3)
    noise = rng.standard_normal(400_000)
    dt = 1e-3
    for tr in (0.0, 2e-3, 5e-3):
        y = Compensator(mat, dt, tau_r=tr).run(noise)[50_000:]  # past the start's transient
        ratio = y.std() / noise[50_000:].std()
        assert ratio == pytest.approx(noise_gain(mat, dt, tau_r=tr), rel=0.02)
    assert noise_gain(mat, dt, tau_r=5e-3) < noise_gain(mat, dt, tau_r=2e-3) < noise_gain(mat, dt) / 2


def test_regularisation_delays_a_ramp_by_tau_r():
    dt, tr = 1e-3, 5e-3
    t = np.arange(0.0, 10.0, dt)
    x = creep(GLS, dt, 0.02 * t)  # the strain of an elastic ramp
    y0 = Compensator(GLS, dt).run(x)
    yr = Compensator(GLS, dt, tau_r=tr).run(x)
    assert np.abs(y0 - 0.02 * t).max() < 1e-12
    lag = (y0[-1] - yr[-1]) / 0.02
    assert lag == pytest.approx(tr, rel=1e-9)


def test_streaming_step_and_chunks_equal_run():
    rng = np.random.default_rng(4)
    x = rng.standard_normal(3000)
    whole = Compensator(PU, 1e-3, gain=2.5, tau_r=3e-3).run(x)
    c = Compensator(PU, 1e-3, gain=2.5, tau_r=3e-3)
    assert np.array_equal(np.concatenate([c.run(x[:1000]), c.run(x[1000:1001]), c.run(x[1001:])]), whole)
    c.reset()
    assert np.array_equal(np.array([c.step(v) for v in x[:500]]), whole[:500])


def test_the_material_may_be_given_as_its_terms():
    law = load_material(PU)
    x = np.random.default_rng(5).standard_normal(1000)
    ref = Compensator(PU, 1e-3).run(x)
    for m in (law, law.terms, law.terms[:, [0, 2]], (law.g, law.tau), (list(law.g), list(law.tau))):
        assert np.array_equal(Compensator(m, 1e-3).run(x), ref)


@pytest.mark.parametrize("args, field", [
    ((ELASTIC, 1e-3), "material"),
    ((load_material(ELASTIC), 1e-3), "material"),
    ((GLS, 0.0), "dt"),
    ((GLS, float("nan")), "dt"),
    ((GLS, 1e-3, 0.0), "gain"),
    ((GLS, 1e-3, 1.0, -1e-3), "tau_r"),
    (((np.array([0.6, 0.5]), np.array([1.0, 2.0])), 1e-3), "g"),
    (((np.array([0.1]), np.array([0.0])), 1e-3), "tau[0]"),
    ((np.ones(3), 1e-3), "material"),
])
def test_bad_input_is_a_case_error(args, field):
    with pytest.raises(CaseError) as e:
        Compensator(*args)
    assert e.value.field == field
    if field == "material" and isinstance(args[0], str):
        assert str(e.value) == (f"material = '{ELASTIC}': a material with a Prony series (viscoelastic); "
                                f"{ELASTIC} is elastic")


def test_calibrate_fits_the_static_gain():
    rng = np.random.default_rng(6)
    s = 0.1 + 0.01 * rng.standard_normal(500)
    assert calibrate(3.7 * s + 1e-4 * rng.standard_normal(500), s) == pytest.approx(3.7, rel=1e-3)
    # an FE-like calibration: the hold's load and the compensated strain give the gain to the load
    dt = 1e-3
    t = np.arange(0.0, 6.0, dt)
    load = np.minimum(t, 1.0) * 3.3                      # [N], ramp and hold
    strain = creep(GLS, dt, load / 120.0)                # the sensor, E_inf-per-load of 120 N
    sig = Compensator(GLS, dt).run(strain)
    hold = t > 4.0
    G = calibrate(load[hold], sig[hold])
    assert G == pytest.approx(120.0, rel=1e-9)
    assert np.abs(Compensator(GLS, dt, gain=G).run(strain) - load).max() < 1e-9
    with pytest.raises(CaseError):
        calibrate([1.0, 2.0], [0.0, 0.0])


# ------------------------------------------------------------------------------------------------
# fingersim compensate
# ------------------------------------------------------------------------------------------------

def write_history(path, t, le22):
    rf = -3.0 * np.asarray(le22)
    with open(path, "w", newline="") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(["time [s]", "U2_plate [m]", "RF2_plate [N]", "LE22_surface [-]", "cutbacks [-]"])
        for a, b, c in zip(t, rf, le22):
            w.writerow([repr(float(a)), repr(0.0), repr(float(b)), repr(float(c)), "0"])
    return path


def read_out(path):
    with open(path) as f:
        rows = list(csv.reader(f))
    return rows[0], np.array(rows[1:], dtype=float)


def test_cli_compensate_a_uniform_history(tmp_path):
    t = np.arange(0, 1001) * 2e-3
    x = creep(PU, 2e-3, np.minimum(t, 1.0) * 0.1)
    hist = write_history(tmp_path / "history.csv", t, x)
    out = tmp_path / "sub" / "comp.csv"
    r = runner.invoke(app, ["compensate", str(hist), "--material", PU, "--column", "LE22_surface", "--out", str(out)])
    assert r.exit_code == 0, (r.stdout, r.stderr)
    assert len(r.stdout.strip().splitlines()) == 1 and "wrote" in r.stdout and "resampled" not in r.stdout
    head, data = read_out(out)
    assert head == ["time [s]", "LE22_surface [-]", "LE22_surface_compensated [-]"]
    assert np.array_equal(data[:, 0], t) and np.array_equal(data[:, 1], x)
    assert np.abs(data[:, 2] - np.minimum(t, 1.0) * 0.1).max() < 1e-13
    r = runner.invoke(app, ["compensate", str(hist), "-m", PU, "-c", "LE22_surface [-]", "--gain", "30",
                            "--tau-r", "4 ms", "--unit", "N", "-o", str(out)])
    assert r.exit_code == 0, r.stderr
    head, data = read_out(out)
    assert head[2] == "LE22_surface_compensated [N]"
    assert np.allclose(data[:, 2], Compensator(PU, 2e-3, gain=30.0, tau_r=4e-3).run(x), rtol=0, atol=1e-14)


def test_cli_resamples_a_non_uniform_history(tmp_path):
    t = np.concatenate([np.arange(0, 50) * 0.02, 1.0 + np.arange(0, 101) * 0.01])  # steps 0.02 s, then 0.01 s
    x = np.minimum(t, 1.0) * 0.05
    hist = write_history(tmp_path / "history.csv", t, x)
    out = tmp_path / "comp.csv"
    r = runner.invoke(app, ["compensate", str(hist), "-m", GLS, "-c", "LE22_surface", "-o", str(out)])
    assert r.exit_code == 0, r.stderr
    assert "resampled from 151 non-uniform samples" in r.stdout
    _, data = read_out(out)
    assert data.shape[0] == 201 and np.allclose(np.diff(data[:, 0]), 0.01, rtol=1e-9)
    assert np.abs(data[:, 1] - np.minimum(data[:, 0], 1.0) * 0.05).max() < 1e-15


def one_line_exit_2(r, *words):
    assert r.exit_code == 2, (r.exit_code, r.stdout, r.stderr, r.exception)
    lines = [ln for ln in r.stderr.strip().splitlines() if ln.strip()]
    assert len(lines) == 1, r.stderr
    assert lines[0].startswith("error: ")
    for w in words:
        assert w in lines[0], lines[0]
    return lines[0]


@pytest.mark.parametrize("change, words", [
    ({"-c": "LE22_nowhere"}, ("--column", "LE22_nowhere", "LE22_surface, cutbacks")),
    ({"-c": "time"}, ("--column", "time")),
    ({"-m": ELASTIC}, ("material", ELASTIC, "is elastic")),
    ({"-m": "no_such_material"}, ("material", "no_such_material")),
    ({"--tau-r": "-5 ms"}, ("--tau-r", "-5 ms", ">= 0")),
    ({"--tau-r": "5"}, ("--tau-r", "unit")),
    ({"--tau-r": "5 N"}, ("--tau-r",)),
    ({"--gain": "0"}, ("--gain = 0",)),
    ({"--gain": "nan"}, ("--gain",)),
    ({"--unit": "N]"}, ("--unit",)),
    ({"HISTORY": "missing.csv"}, ("HISTORY", "missing.csv", "an existing")),
    ({"HISTORY": "text.csv"}, ("text.csv: line 3", "a number")),
    ({"HISTORY": "nan.csv"}, ("nan.csv: line 2", "finite")),
    ({"HISTORY": "notime.csv"}, ("HISTORY", "time [s]")),
    ({"HISTORY": "binary.csv"}, ("HISTORY", "CSV text")),
    ({"HISTORY": "backwards.csv"}, ("time [s]", "strictly increasing")),
    ({"HISTORY": "tiny_steps.csv"}, ("time [s]", "at most")),
    ({"-o": "outdir"}, ("--out", "not a directory")),
])
def test_cli_bad_input_exits_2_and_writes_nothing(tmp_path, change, words):
    good = write_history(tmp_path / "history.csv", np.arange(10) * 0.01, np.linspace(0, 1e-2, 10))
    (tmp_path / "text.csv").write_text("time [s],LE22_surface [-]\n0.0,0.0\n0.01,abc\n")
    (tmp_path / "nan.csv").write_text("time [s],LE22_surface [-]\n0.0,nan\n0.01,0.0\n")
    (tmp_path / "notime.csv").write_text("t,LE22_surface [-]\n0.0,0.0\n0.01,0.0\n")
    (tmp_path / "binary.csv").write_bytes(b"\xff\xfe\x00\x81" * 50)
    (tmp_path / "backwards.csv").write_text("time [s],LE22_surface [-]\n0.0,0.0\n0.02,0.0\n0.01,0.0\n")
    (tmp_path / "tiny_steps.csv").write_text("time [s],LE22_surface [-]\n0.0,0.0\n1e-9,0.0\n20.0,0.0\n")
    (tmp_path / "outdir").mkdir()
    opts = {"-m": GLS, "-c": "LE22_surface", "-o": str(tmp_path / "out.csv"), **change}
    if opts["-o"] == "outdir":
        opts["-o"] = str(tmp_path / "outdir")
    hist = opts.pop("HISTORY", None)
    hist = good if hist is None else tmp_path / hist
    args = ["compensate", str(hist)] + [a for k, v in opts.items() for a in (k, v)]
    before = sorted(p.name for p in tmp_path.iterdir())
    one_line_exit_2(runner.invoke(app, args), *words)
    assert sorted(p.name for p in tmp_path.iterdir()) == before

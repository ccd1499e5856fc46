"""Lumped-finger fits: k_T and mu recovered from a simulated, noisy marker trajectory; the fit
file, the parameter paths and the fitted case file."""
from __future__ import annotations

import json
import tomllib

import numpy as np
import pytest

import fingersim as fs
from fingersim.case import parse_case
from fingersim.errors import CaseError
from fingersim.fit import MarkerData, fit_lumped, parse_fit_file
from fingersim.fit.lumped import resolve_parameter, set_parameters
from fingersim.case.toml import dumps

MARKERS = ("e1", "e3", "e5", "s3")
NOISE = 5e-6  # [m], about a motion-capture system's
OFFSET = 0.02  # [s] the recording starts 20 ms before the load
FRAME = {0: 0.1, 1: -0.05}  # [m] the camera frame's origin in the case frame


def base_case():
    c = fs.shipped_case("slide_reading_4p6N_340gf")  # stick-slip, then stop after ~1.6 mm
    return c.model_copy(update={"integrator": c.integrator.model_copy(update={"duration": 0.1})})


def measured(case, seed: int, t_end: float = 0.1) -> MarkerData:
    """Markers sampled at 1 kHz from the API's own run of ``case`` (every step recorded), in a
    shifted frame, with Gaussian noise; the recording starts OFFSET before the load."""
    c = case.model_copy(update={"output": case.output.model_copy(update={"every": 1}),
                                "integrator": case.integrator.model_copy(update={"duration": t_end})})
    res = fs.run(c, check_stability=False)
    X = res.positions()  # (n_rec, n_node, 2) [m]
    names = list(res.model.node_names)
    t_model = np.arange(-20, int(round(t_end * 1e3)) + 1) * 1e-3
    rng = np.random.default_rng(seed)
    cols = {}
    for m in MARKERS:
        for ax in (0, 1):
            x = np.interp(t_model, res.trajectory.t, X[:, names.index(m), ax])  # t < 0: at rest
            cols[(m, ax)] = x - FRAME[ax] + NOISE * rng.standard_normal(x.size)
    return MarkerData(time=t_model + OFFSET, columns=cols, source="synthetic")


FIT = {"time": {"offset": "20 ms", "before": "rest"}, "markers": {m: m for m in MARKERS}}


def start_case(case, k_T=25000.0, mu=1.3):
    lat = case.model.lattice.model_copy(update={"k_T": k_T})
    return case.model_copy(update={"model": case.model.model_copy(update={"lattice": lat}),
                                   "contact": case.contact.model_copy(update={"mu": mu})})


def test_recovers_k_T_and_mu_inside_their_intervals(tmp_path):
    truth = base_case()
    data = measured(truth, seed=11)
    fit = fit_lumped(start_case(truth), data, ["k_T", "mu"], FIT)
    true = np.array([truth.model.lattice.k_T, truth.contact.mu])
    assert np.all((fit.ci.low <= true) & (true <= fit.ci.high)), (fit.theta, fit.ci.low, fit.ci.high)
    assert np.all(np.abs(fit.theta / true - 1.0) < 0.02)
    assert np.all(fit.ci.stderr / true < 0.01)  # informative intervals
    # the residual is the noise; the frame offsets are recovered
    assert fit.rms == pytest.approx(NOISE, rel=0.1)
    assert fit.offsets["x_e1"] == pytest.approx(FRAME[0], abs=3 * NOISE)
    assert fit.offsets["y_s3"] == pytest.approx(FRAME[1], abs=3 * NOISE)
    # only the varied fields changed
    c = fit.case
    assert c.model.lattice.k_N == truth.model.lattice.k_N and c.loads == truth.loads
    assert c.model.lattice.k_T == fit.theta[0] and c.contact.mu == fit.theta[1]
    # outputs: the fitted case reads back, with units; the record; the paths with units
    paths = fit.write(tmp_path / "out")
    names = sorted(p.name for p in paths)
    assert names == sorted([f"{c.name}.toml", "fit.json", "fit_paths.csv", "fit_paths.png"])
    back = fs.load_case(tmp_path / "out" / f"{c.name}.toml")
    assert back.model.lattice.k_T == fit.theta[0] and back.contact.mu == fit.theta[1]
    assert back.integrator == truth.integrator and back.loads == truth.loads
    rec = json.loads((tmp_path / "out" / "fit.json").read_text())
    assert [r["name"] for r in rec["parameters"]] == ["k_T", "mu"] and rec["parameters"][0]["unit"] == "N/m"
    header = (tmp_path / "out" / "fit_paths.csv").read_text().splitlines()[0]
    assert header.startswith("time [s],x_e1 measured [m],x_e1 simulated [m]")
    assert not list((tmp_path / "out").glob("*.part"))


def test_absolute_reference_and_a_file_case(tmp_path):
    """Markers in the case frame, the case given as a file: its own keys are kept."""
    truth = base_case()
    data = measured(truth, seed=12)
    data = MarkerData(data.time, {k: v + FRAME[k[1]] for k, v in data.columns.items()}, "synthetic")
    src = tmp_path / "start.toml"
    src.write_text('engine = "lumped"\nname = "start"\n[model.lattice]\nk_T = "28 kN/m"\n[contact]\nmu = 1.4\n'
                   '[[loads]]\nnode = "s3"\nfx = "4.6 N"\nfy = "-340 gf"\n'
                   '[integrator]\nscheme = "moreau_rk4"\nduration = "0.1 s"\n')
    ff = {**FIT, "positions": {"reference": "absolute"}, "bounds": {"k_T": ["10 kN/m", "60 kN/m"], "mu": [1.0, 2.0]}}
    fit = fit_lumped(src, data, ["k_T", "contact.mu"], ff, starts=2)
    true = np.array([truth.model.lattice.k_T, truth.contact.mu])
    assert np.all((fit.ci.low <= true) & (true <= fit.ci.high))
    text = fit.case_toml()
    doc = tomllib.loads(text)
    assert doc["loads"][0]["fy"] == "-340 gf"  # the file's own units are kept
    assert doc["model"]["lattice"]["k_T"].endswith(" N/m") and isinstance(doc["contact"]["mu"], float)
    assert parse_case(doc).model.lattice.k_T == fit.theta[0]


def test_parameters_by_name_and_path():
    c = base_case()
    p = resolve_parameter(c, "k_diag")
    assert (p.path, p.unit, p.start, p.positive) == ("model.lattice.k_diag", "N/m", 5000.0, True)
    f = resolve_parameter(c, "loads[0].fx")
    assert (f.unit, f.start, f.dimension) == ("N", 4.6, "force")
    m = resolve_parameter(c, "mu")
    assert (m.unit, m.lower, m.dimension) == ("-", 0.0, None)
    r = resolve_parameter(c, "restitution")
    assert r.upper == 1.0
    c2 = set_parameters(c, [p, f], [6000.0, 4.0])
    assert c2.model.lattice.k_diag == 6000.0 and c2.loads[0].fx == 4.0 and c.loads[0].fx == 4.6
    for bad in ("k_X", "model.lattice", "contact.nodes", "loads[3].fx", "loads[0].kind", "a..b", "integrator.dt"):
        with pytest.raises(CaseError, match="--vary"):
            resolve_parameter(c, bad)
    custom = parse_case({"model": {"kind": "custom", "nodes": [{"name": "a", "mass": "1 g", "x": "0 m", "y": "0 m"}]},
                         "contact": {"nodes": ["a"]}})
    with pytest.raises(CaseError, match="custom"):
        resolve_parameter(custom, "k_T")


@pytest.mark.parametrize("doc, field", [
    ({"markers": {}}, "markers"),
    ({"markers": {"m": "e1"}, "timing": {}}, "timing"),
    ({"markers": {"m": "e1"}, "time": {"offset": "1"}}, "time.offset"),
    ({"markers": {"m": "e1"}, "time": {"window": ["1 s"]}}, "time.window"),
    ({"markers": {"m": "e1"}, "time": {"before": "keep"}}, "time.before"),
    ({"markers": {"m": "e1"}, "positions": {"reference": "relative"}}, "positions.reference"),
    ({"markers": {"m": 1.5}}, "markers.m"),
    ({"markers": {"m": "e1"}, "bounds": {"k_T": "1 N/m"}}, "bounds.k_T"),
])
def test_bad_fit_files(doc, field):
    with pytest.raises(CaseError) as e:
        parse_fit_file(doc, "fit.toml")
    assert f"fit.toml: {field}" in str(e.value)


def test_bad_inputs_are_case_errors():
    c = base_case()
    data = MarkerData(np.array([0.0, 0.001, 0.002]), {("e1", 0): np.zeros(3), ("zz", 0): np.zeros(3)}, "d.csv")
    ok = {"markers": {"e1": "e1"}, "ignore": ["zz"]}
    with pytest.raises(CaseError, match="zz"):
        fit_lumped(c, data, ["k_T"], {"markers": {"e1": "e1"}})
    with pytest.raises(CaseError, match="a node of the case"):
        fit_lumped(c, data, ["k_T"], {"markers": {"e1": "q9"}, "ignore": ["zz"]})
    with pytest.raises(CaseError, match="at least two samples"):
        fit_lumped(c, data, ["k_T"], {**ok, "time": {"offset": "1 s"}})
    with pytest.raises(CaseError, match="bounds only for varied"):
        fit_lumped(c, data, ["k_T"], {**ok, "bounds": {"mu": [1, 2]}})
    with pytest.raises(CaseError, match="must contain"):
        fit_lumped(c, data, ["k_T"], {**ok, "bounds": {"k_T": ["1 N/m", "2 N/m"]}})
    with pytest.raises(CaseError, match="more than the 2 varied"):
        fit_lumped(c, MarkerData(np.array([0.0, 0.001]), {("e1", 0): np.zeros(2)}), ["k_T", "mu"],
                   {"markers": {"e1": "e1"}, "positions": {"reference": "absolute"}})
    with pytest.raises(CaseError, match="same field"):
        fit_lumped(c, data, ["mu", "contact.mu"], ok)


@pytest.mark.validate
@pytest.mark.parametrize("reference, min_inside", [("absolute", 17), ("offset", 12)])
def test_interval_coverage_lumped(reference, min_inside):
    """20 noise realisations: how often the 95 % intervals of k_T and mu hold the truth.

    The objective is only piecewise smooth (stick-slip events move by whole time steps), so the
    Jacobian intervals are approximate. Measured on this finger: absolute reference 20/20 and
    20/20 (the intervals are about 1.3x too wide); offset reference 14/20 (k_T) and 17/20 (mu):
    the estimates scatter about 1.35x (k_T) and 1.2x (mu) more than the intervals say, without
    bias. The thresholds hold those findings, and would catch a real regression (intervals
    several times too narrow, or a biased fit).
    """
    truth = base_case()
    true = np.array([truth.model.lattice.k_T, truth.contact.mu])
    inside, z = np.zeros(2), []
    for seed in range(20):
        d = measured(truth, seed=100 + seed)
        if reference == "absolute":
            d = MarkerData(d.time, {k: v + FRAME[k[1]] for k, v in d.columns.items()}, "synthetic")
        fit = fit_lumped(start_case(truth), d, ["k_T", "mu"], {**FIT, "positions": {"reference": reference}})
        inside += (fit.ci.low <= true) & (true <= fit.ci.high)
        z.append((fit.theta - true) / fit.ci.stderr)
    z = np.array(z)
    assert np.all(inside >= min_inside), inside
    assert np.all(np.abs(z.mean(axis=0)) < 0.6) and np.all(z.std(axis=0) < 1.6), (z.mean(0), z.std(0))

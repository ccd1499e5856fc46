"""The FE side of the CLI: the material library, the shipped seed 001 cases, a short FE run, the study command."""
import json
import subprocess
import sys

import numpy as np
import pytest
from typer.testing import CliRunner

from fingersim.cli import app
from fingersim.materials import load_material
from fingersim.post.material_plots import creep_response, uniaxial_curves
from fingersim.results.fe import read_history
from fingersim.studies.skin_recovery import STUDIES

runner = CliRunner()
PNG = b"\x89PNG\r\n\x1a\n"
CREEP_PROTOCOL = STUDIES["skin_recovery"]


def invoke(*args):
    return runner.invoke(app, list(args), env={"COLUMNS": "200"})


def test_help_on_the_new_commands():
    for cmd in (["materials"], ["materials", "show"], ["study"]):
        r = invoke(*cmd, "--help")
        assert r.exit_code == 0, r.output
        assert "Usage" in r.output


def test_materials_lists_the_library_one_line_each():
    r = invoke("materials")
    assert r.exit_code == 0, r.output
    lines = [ln for ln in r.output.splitlines() if ln.strip()]
    names = ("gls40_silicone", "human_fingertip_oprisan2016_lower", "human_fingertip_oprisan2016_upper",
             "poly74_45_polyurethane")
    assert len(lines) == len(names)
    for name, ln in zip(names, lines):
        assert ln.startswith(name) and "substitute" in ln and "source:" in ln


def test_materials_show_an_elastic_material(tmp_path):
    """An elastic-only set (the human fingertip) shows its curve, with no Prony rows."""
    r = invoke("materials", "show", "human_fingertip_oprisan2016_lower", "--out", str(tmp_path))
    assert r.exit_code == 0, r.output
    assert "kPa" in r.output or "MPa" in r.output
    assert "Prony tau_1" not in r.output


@pytest.mark.parametrize("name", ["gls40_silicone", "poly74_45_polyurethane"])
def test_materials_show_prints_units_and_writes_the_figures(tmp_path, name):
    r = invoke("materials", "show", name, "--out", str(tmp_path))
    assert r.exit_code == 0, r.output
    for text in ("Ogden mu_1", "MPa", "Prony tau_1", "1/MPa", "long_term", "recovery time"):
        assert text in r.output
    for fig in (f"{name}_uniaxial.png", f"{name}_creep.png"):
        data = (tmp_path / fig).read_bytes()
        assert data.startswith(PNG) and len(data) > 10_000
    assert not list(tmp_path.glob(".*.part"))  # atomic writes leave nothing behind
    # the printed initial slope is 3 mu0 of the instantaneous law
    mu0 = load_material(name).instantaneous.mu0
    assert f"{3 * mu0 / 1e6:.4g} MPa (instantaneous)" in r.output


@pytest.mark.parametrize("name", ["gls40_silicone", "poly74_45_polyurethane"])
def test_uniaxial_initial_slope_is_three_mu0(name):
    law = load_material(name)
    h = 1e-6
    c = uniaxial_curves(law, np.array([1.0 - h, 1.0, 1.0 + h]))
    for key, o in (("instantaneous", law.instantaneous), ("long_term", law.long_term)):
        assert c[key][1] == pytest.approx(0.0, abs=1e-6)
        slope = (c[key][2] - c[key][0]) / (2 * h)
        assert slope == pytest.approx(3.0 * o.mu0, rel=1e-6)
    # tension positive, compression negative, instantaneous stiffer than long-term at both ends
    c = uniaxial_curves(law)
    assert c["stretch"][0] == 0.5 and c["stretch"][-1] == 2.0
    assert c["instantaneous"][0] < c["long_term"][0] < 0 < c["long_term"][-1] < c["instantaneous"][-1]


def test_creep_response_sits_between_the_elastic_limits_and_recovers():
    law = load_material("poly74_45_polyurethane")
    cr = creep_response(law, -0.2e6)
    m = cr.metrics
    inst, lt = cr.elastic_LE11["instantaneous"], cr.elastic_LE11["long_term"]
    # compression: the end of the ramp is softer than glassy, the hold creeps towards the relaxed state
    assert lt < m["LE11_unload_start"] < m["LE11_load_end"] < inst < 0
    assert m["creep_LE11_hold"] < 0
    assert m["LE11_release"] < m["residual_LE11"] < 0
    si = creep_response(load_material("gls40_silicone"), -0.2e6).metrics
    assert abs(si["residual_LE11"]) < 1e-6 < abs(m["residual_LE11"])


def test_materials_show_bad_name_one_line_exit_2_nothing_written(tmp_path):
    r = subprocess.run([sys.executable, "-m", "fingersim.cli", "materials", "show", "no_such_rubber",
                        "--out", str(tmp_path / "out")], capture_output=True, text=True, timeout=120)
    assert r.returncode == 2
    assert r.stdout == ""
    err = r.stderr.strip()
    assert len(err.splitlines()) == 1 and "no_such_rubber" in err and "gls40_silicone" in err
    assert not (tmp_path / "out").exists()


def test_cases_lists_the_skin_recovery_cases():
    r = invoke("cases")
    assert r.exit_code == 0, r.output
    for name in CREEP_PROTOCOL:
        assert name in r.output
    assert "substitute" in r.output


@pytest.mark.parametrize("name", CREEP_PROTOCOL)
def test_shipped_skin_recovery_case_validates(name):
    r = invoke("validate", name)
    assert r.exit_code == 0, r.output
    assert f"ok: {name} (engine fe)" in r.output


def test_show_skin_recovery_case_prints_units():
    r = invoke("show", "skin_recovery_poly74_45_polyurethane_5mm")
    assert r.exit_code == 0, r.output
    for text in ("0.005 m", "0.01 m", "[0, 10, 10, 0, 0] N", "[0, 1, 6, 7, 17] s", "'poly74_45_polyurethane'"):
        assert text in r.output


SHORT_CASE = """
engine = "fe"
name = "short"
[geometry]
skin_thickness = "1 mm"
refinement = 0.5
[material]
name = "gls40_silicone"
formulation = "fbar"
[plate]
time = ["0 s", "0.2 s", "0.4 s", "0.6 s", "1 s"]
force = ["0 N", "2 N", "2 N", "0 N", "0 N"]
[procedure]
duration = "1 s"
[output]
frames = ["0.2 s", "1 s"]
"""


def test_short_fe_run_through_the_cli(tmp_path):
    case = tmp_path / "short.toml"
    case.write_text(SHORT_CASE)
    out = tmp_path / "out"
    r = invoke("run", str(case), "--out", str(out), "--no-figures")
    assert r.exit_code == 0, r.output
    assert (out / "history.csv").is_file() and (out / "history.h5").is_file()
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "ok" and s["engine"] == "fe"
    # force control: the plate pushes with the amplitude's peak, 2 N
    assert s["max_plate_RF2"] == pytest.approx(2.0, rel=1e-6)
    assert s["protocol"]["t_release"] == pytest.approx(0.6)
    header = (out / "history.csv").read_text().splitlines()[0]
    assert "[s]" in header and "[N]" in header


def test_study_bad_name_exit_2_nothing_written(tmp_path):
    r = invoke("study", "seed999", "--out", str(tmp_path / "s"))
    assert r.exit_code == 2
    assert not (tmp_path / "s").exists()


def test_fe_newton_failure_exits_1_and_writes_the_last_converged_state(tmp_path):
    case = tmp_path / "fail.toml"
    case.write_text("""engine = "fe"
name = "fail"
[geometry]
refinement = 0.5
n_through = 2
[procedure]
duration = "2 s"
max_iterations = 2
min_increment = "0.05 s"
initial_increment = "0.05 s"
max_increment = "0.05 s"
[plate]
time = ["0 s", "1 s", "2 s"]
force = ["0 N", "60 N", "60 N"]
""")
    out = tmp_path / "out"
    r = subprocess.run([sys.executable, "-m", "fingersim.cli", "run", str(case), "--out", str(out)],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 1, r.stderr
    assert "Newton failed at t =" in r.stderr and "worst: node" in r.stderr
    import json

    s = json.loads((out / "summary.json").read_text())
    assert s["status"].startswith("failed")
    header = (out / "history.csv").read_text().splitlines()
    assert header[0].startswith("time [s]") and len(header) >= 3  # t = 0 and the converged increments
    assert "Warning" not in r.stderr


def test_input_errors_keep_their_bracketed_units(tmp_path):
    """The one-line error is printed as text: a unit in brackets ("[s]") is not eaten as markup."""
    bad = tmp_path / "bad_tau.toml"
    bad.write_text('name = "bad_tau"\ntitle = "t"\ngrade = "substitute"\nsource = "test"\n'
                   '[hyperelastic]\nmodel = "neo_hooke"\nC10 = "0.1 MPa"\nnu = 0.45\n'
                   '[viscoelastic]\nmoduli = "long_term"\ng = [0.1]\ntau = ["-1 s"]\n')
    r = invoke("materials", "show", str(bad), "--out", str(tmp_path / "out"))
    assert r.exit_code == 2
    assert "relaxation time > 0 [s]" in r.output


BEYOND_MU_P = """engine = "fe"
name = "beyond_mu_P"
[geometry]
variant = "block"
block_width = "8 mm"
block_height = "4 mm"
element_size = "0.5 mm"
[material]
name = "gls40_silicone"
[indenter]
shape = "cylinder"
radius = "10 mm"
mu = 0.3
[indenter.normal]
control = "force"
time = ["0 s", "0.5 s", "1 s"]
force = ["0 N", "1 N", "1 N"]
[indenter.tangential]
control = "force"
time = ["0 s", "0.5 s", "1 s"]
force = ["0 N", "0 N", "0.5 N"]
[procedure]
duration = "1 s"
initial_increment = "0.05 s"
max_increment = "0.05 s"
min_increment = "1e-3 s"
"""


def test_a_slide_without_equilibrium_exits_1_with_the_time_the_nodes_and_the_last_converged_state(tmp_path):
    """A tangential force ramped beyond mu P under force control: from Q = mu P on there is no
    quasi-static equilibrium. The run stops at the minimum increment with exit 1, the time, the
    nodes and the reason, and writes the run up to its last converged increment."""
    case = tmp_path / "case.toml"
    case.write_text(BEYOND_MU_P)
    out = tmp_path / "out"
    r = CliRunner().invoke(app, ["run", str(case), "--out", str(out)])
    assert r.exit_code == 1, r.output
    assert "Newton failed at t = 0.80" in r.stderr and "surface node(s)" in r.stderr
    assert "exceeds mu x the normal force" in r.stderr
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "failed"
    hist, _ = read_history(out / "history.h5")
    Q, P = hist.contact.scalars["RF1"], hist.contact.scalars["normal_force"]
    # the last converged state: at gross slip (on the cylinder RF1 also holds the normal forces' tilt,
    # so it may pass mu P by a little)
    assert 0.79 < hist.t[-1] < 0.802 and abs(Q[-1] / (0.3 * P[-1]) - 1.0) < 0.02

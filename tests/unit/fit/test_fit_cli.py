"""`fingersim fit material` and `fingersim fit lumped` as a user meets them: the same results as
the Python API, and bad input a one-line error with exit code 2 and nothing written."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

import fingersim as fs
from fingersim.cli import app
from fingersim.fit import fit_lumped, fit_material

runner = CliRunner()
TRELOAR = Path(__file__).resolve().parents[3] / "data" / "measured" / "fit" / "treloar1944.csv"


def fs_cli(*args, cwd=None):
    """The real console entry point in a subprocess (exit codes and stderr as the shell sees them)."""
    return subprocess.run([sys.executable, "-m", "fingersim.cli", *args], capture_output=True, text=True,
                          cwd=cwd, timeout=300)


def one_line(stderr: str) -> str:
    lines = [ln for ln in stderr.strip().splitlines() if ln.strip()]
    assert len(lines) == 1, stderr
    return lines[0]


def test_help():
    for cmd in (["fit"], ["fit", "material"], ["fit", "lumped"]):
        r = runner.invoke(app, [*cmd, "--help"])
        assert r.exit_code == 0 and "Usage" in r.output


def test_material_cli_equals_the_api(tmp_path):
    out = tmp_path / "t.toml"
    r = fs_cli("fit", "material", str(TRELOAR), "--model", "ogden:3", "--weighting", "relative",
               "--strain-range", "-0.5,4", "--out", str(out))
    assert r.returncode == 0, r.stderr
    assert "mu0 = sum mu_i" in r.stdout and "R^2" in r.stdout and "wrote" in r.stdout
    rec = json.loads((tmp_path / "t.fit.json").read_text())
    api = fit_material([TRELOAR], "ogden:3", weighting="relative", strain_range=(-0.5, 4.0))
    assert [p["value"] for p in rec["parameters"]] == api.theta.tolist()
    assert rec["settings"]["strain_range"] == [-0.5, 4.0]
    assert fs.__version__ and (tmp_path / "t.fit.png").exists()


BAD = {
    "no_unit": ("# test = uniaxial\nstretch,nominal_stress [MPa]\n1.1,0.1\n", "column 1"),
    "stretch": ("# test = uniaxial\nstretch [-],nominal_stress [MPa]\n" + "".join(f"1.{i},0.{i}\n" for i in range(1, 9))
                + "-0.5,0.1\n", "stretch"),
    "time": ("# test = relaxation\ntime [s],stretch [-],nominal_stress [MPa]\n"
             + "".join(f"{t},1.5,0.2\n" for t in (0, 1, 2, 3, 2.5, 4, 5, 6, 7, 8)), "time"),
    "few": ("# test = uniaxial\nstretch [-],nominal_stress [MPa]\n1.1,0.1\n1.2,0.2\n1.3,0.3\n", "DATA"),
    "column": ("# test = uniaxial\nstretch [-],force [N]\n1.1,0.1\n", "force [N]"),
}


@pytest.mark.parametrize("case", list(BAD))
def test_material_bad_input_one_line_exit_2_nothing_written(tmp_path, case):
    text, field = BAD[case]
    data = tmp_path / "d.csv"
    data.write_text(text)
    out = tmp_path / "out" / "m.toml"
    r = runner.invoke(app, ["fit", "material", str(data), "--out", str(out)])
    assert r.exit_code == 2, r.output
    line = one_line(r.stderr)
    assert line.startswith("error:") and field in line
    assert not (tmp_path / "out").exists()


def test_material_bad_options_exit_2(tmp_path):
    for opts, field in ((["--model", "ogden:2+prony:2"], "--model"), (["--strain-range", "1,2"], "--strain-range"),
                        (["--nu", "0.5"], "--nu"), (["--out", str(tmp_path / "m.json")], "--out"),
                        (["--weighting", "huber"], "--weighting")):
        r = runner.invoke(app, ["fit", "material", str(TRELOAR), *opts])
        assert r.exit_code == 2, (opts, r.output)
        assert field in one_line(r.stderr)
    r = fs_cli("fit", "material", str(tmp_path / "missing.csv"))  # the real exit code, in a shell
    assert r.returncode == 2 and "cannot be read" in one_line(r.stderr)


def markers_csv(tmp_path: Path) -> Path:
    """Noise-free markers e3 and s3 of a 50 ms run of the seed reading case (in mm and ms)."""
    case = fs.shipped_case("slide_reading_4p6N_340gf")
    case = case.model_copy(update={"integrator": case.integrator.model_copy(update={"duration": 0.05})})
    res = fs.run(case, check_stability=False)
    X = res.positions()
    names = list(res.model.node_names)
    t = np.arange(0, 51) * 1e-3
    rows = ["time [ms],x_a [mm],y_a [mm],x_bone [mm]"]
    xa = np.interp(t, res.trajectory.t, X[:, names.index("e3"), 0])
    ya = np.interp(t, res.trajectory.t, X[:, names.index("e3"), 1])
    xb = np.interp(t, res.trajectory.t, X[:, names.index("s3"), 0])
    rows += [",".join(repr(float(1e3 * v)) for v in vals) for vals in zip(t, xa, ya, xb)]
    p = tmp_path / "markers.csv"
    p.write_text("\n".join(rows) + "\n")
    return p


def test_lumped_cli_equals_the_api(tmp_path):
    data = markers_csv(tmp_path)
    fit_file = tmp_path / "fit.toml"
    fit_file.write_text('[markers]\na = "e3"\nbone = "s3"\n[positions]\nreference = "absolute"\n')
    case = tmp_path / "start.toml"
    case.write_text('engine = "lumped"\nname = "start"\n[model.lattice]\nk_T = "30 kN/m"\n[contact]\nmu = 1.45\n'
                    '[[loads]]\nnode = "s3"\nfx = "4.6 N"\nfy = "-340 gf"\n'
                    '[integrator]\nscheme = "moreau_rk4"\nduration = "0.05 s"\n')
    out = tmp_path / "out"
    args = ["fit", "lumped", str(case), str(data), "--vary", "k_T,mu", "--fit-file", str(fit_file), "--out", str(out),
            "--starts", "4", "--candidates", "64"]
    r = runner.invoke(app, args)
    assert r.exit_code == 0, r.output
    fitted = fs.load_case(out / "start_fitted.toml")
    api = fit_lumped(case, data, ["k_T", "mu"], fit_file, starts=4, candidates=64)
    assert fitted.model.lattice.k_T == api.theta[0] and fitted.contact.mu == api.theta[1]
    # noise-free data of the same model: the truth, to the optimiser's tolerance
    assert fitted.model.lattice.k_T == pytest.approx(31900.0, rel=1e-3) and fitted.contact.mu == pytest.approx(1.5, rel=1e-4)
    assert (out / "fit_paths.png").exists() and json.loads((out / "fit.json").read_text())["rms"] < 1e-7


def test_lumped_bad_input_exit_2(tmp_path):
    data = tmp_path / "m.csv"
    data.write_text("time [s],x_a [mm]\n0,1\n0.001,1\n0.002,1\n")
    fit_file = tmp_path / "fit.toml"
    fit_file.write_text('[markers]\nb = "e3"\n')
    for vary, ff, field in (("k_T", fit_file, "not in the fit file's [markers]"), ("k_Q", fit_file, "--vary")):
        r = runner.invoke(app, ["fit", "lumped", "slide_340gf", str(data), "--vary", vary, "--fit-file", str(ff),
                                "--out", str(tmp_path / "out")])
        assert r.exit_code == 2, r.output
        assert field in one_line(r.stderr)
    fit_file.write_text('[markers]\na = "e3"\n[time]\noffset = "1 s"\n')
    r = fs_cli("fit", "lumped", "slide_340gf", str(data), "--vary", "k_T", "--fit-file", str(fit_file),
               "--out", str(tmp_path / "out"))
    assert r.returncode == 2 and "at least two samples" in one_line(r.stderr)
    assert not (tmp_path / "out").exists()

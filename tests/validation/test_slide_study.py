"""The slide study, default meshes, through the CLI (one sweep plan on a local Dask cluster): every
run is tabulated, and what physics and the closed forms demand of it holds.

* In gross slip the apparent coefficient is the case's mu (Coulomb), to 1e-6.
* The artificial skins (stiff against their contact) follow the 2D Cattaneo-Mindlin stick ratio
  sqrt(1 - Q/(mu P)) within 0.1 at Q/(mu P) = 0.25, 0.5 and 0.75 (measured: within 0.05): a
  fingertip on a rigid bone is not a half-plane and the stick zone is counted in nodes (0.125 mm
  apart on a contact of about 2.5 mm), so the closed form is a reference, not an identity. (The
  quick mesh's nodes are twice as far apart: 0.14 off at worst, which is why the default mesh
  runs here; it takes about as long, the lumped runs dominate.)
* Slip starts before gross slip, at a lower Q/P.
* Sliding over the textures makes RF1 oscillate.
"""
import json

import pytest
from typer.testing import CliRunner

from fingersim.cli import app
from fingersim.studies.slide import LOADS_GF, MUS, SKINS, TEXTURES

pytestmark = pytest.mark.validate

ARTIFICIAL = ("gls40_silicone", "poly74_45_polyurethane")


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    out = tmp_path_factory.mktemp("slide")
    r = CliRunner().invoke(app, ["study", "slide", "--out", str(out), "--no-figures"],
                           env={"COLUMNS": "200"})
    assert r.exit_code == 0, r.output
    return out, r.output, json.loads((out / "study.json").read_text())


def test_every_run_is_tabulated(study):
    out, output, s = study
    rows = s["rows"]
    assert len(rows) == len(SKINS) * len(LOADS_GF) * len(MUS)
    assert all(r["status"] == "ok" for r in rows) and not s["failures"]
    assert sorted(t["case"] for t in s["textures"]) == sorted(TEXTURES)
    assert set(s["lumped_regimes"]) == {"slide_280gf", "slide_340gf", "slide_reading_4p6N_280gf",
                                        "slide_reading_4p6N_340gf"}
    assert (out / "study.csv").is_file() and (out / "study_stick_ratio.png").stat().st_size > 0
    assert "Cattaneo-Mindlin" in output


def test_gross_slip_follows_coulomb_and_comes_after_the_first_slip(study):
    rows = study[2]["rows"]
    gross = [r for r in rows if r["gross_slip_t"] is not None]
    assert {r["material"] for r in gross} >= set(ARTIFICIAL)
    for r in gross:
        assert abs(r["apparent_mu"] - r["mu"]) <= 1e-6 * r["mu"], r["case"]
        assert r["first_slip_q"] < r["gross_slip_q"] and r["first_slip_t"] < r["gross_slip_t"], r["case"]


def test_the_artificial_skins_follow_the_cattaneo_mindlin_stick_ratio(study):
    rows = [r for r in study[2]["rows"] if r["material"] in ARTIFICIAL]
    assert len(rows) == len(ARTIFICIAL) * len(LOADS_GF) * len(MUS)
    for r in rows:
        for k in ("025", "050", "075"):
            assert r[f"stick_{k}"] is not None, (r["case"], k)
            assert abs(r[f"stick_{k}"] - r[f"cm_{k}"]) <= 0.1, (r["case"], k, r[f"stick_{k}"], r[f"cm_{k}"])


def test_textures_make_the_tangential_force_oscillate(study):
    for t in study[2]["textures"]:
        assert t["RF1_peak_to_peak [N]"] > 0.05 * t["RF1_mean [N]"] > 0.0, t

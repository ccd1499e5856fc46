"""Seed 001 study, quick meshes, through the CLI (a sweep on a local Dask cluster): the table is
complete and the seed's orderings hold.

The seed's findings (silicone recovers within ~1 s with negligible residual strain; polyurethane
creeps during the hold and keeps a residual strain) are qualitative, and the shipped materials are
substitutes, so only physical orderings are asserted here, never the measured numbers.
"""
import json

import pytest
from typer.testing import CliRunner

from fingersim.cli import app
from fingersim.studies.skin_recovery import POLYURETHANE, SILICONE, STUDIES, read_csv

pytestmark = pytest.mark.validate

INF = float("inf")


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    out = tmp_path_factory.mktemp("skin_recovery")
    r = CliRunner().invoke(app, ["study", "skin_recovery", "--quick", "--out", str(out), "--no-figures"],
                           env={"COLUMNS": "200"})
    assert r.exit_code == 0, r.output
    return out, r.output, read_csv(out / "study.csv")


def _pairs(rows):
    by = {(r["material"], round(1e3 * r["skin_thickness"])): r for r in rows}
    return [(by[(SILICONE, t)], by[(POLYURETHANE, t)]) for t in (1, 3, 5)]


def _t(v):
    return INF if v is None else v


def test_table_has_one_row_per_case_and_every_run_is_written(study):
    out, output, rows = study
    assert len(rows) == 6
    assert sorted(r["case"] for r in rows) == sorted(STUDIES["skin_recovery"])
    assert all(r["status"] == "ok" and r["sensor"] == "surface" for r in rows)
    assert (out / "study.png").read_bytes()[:4] == b"\x89PNG"
    header = (out / "study.csv").read_text().splitlines()[0]
    for h in ("skin_thickness [m]", "recovery_time_release [s]", "residual_LE22_10s_after_release [-]",
              "wall_time [s]"):
        assert h in header
    for r in rows:  # each run's directory, named by its case hash, holds its summary
        s = json.loads((out / r["run_dir"] / "summary.json").read_text())
        assert s["status"] == "ok" and s["case"] == r["case"] and r["run_dir"] == f"runs/{s['case_hash'][:16]}"
    # the study is a sweep: its results table has the six runs with their inputs and units
    import pandas as pd

    t = pd.read_parquet(out / "results.parquet")
    assert sorted(t["case"]) == sorted(STUDIES["skin_recovery"]) and (t["status"] == "ok").all()
    assert sorted(set(t["geometry.skin_thickness [m]"])) == [0.001, 0.003, 0.005]
    assert set(t["material.name"]) == {SILICONE, POLYURETHANE}
    # the printed table carries the seed's findings and a verdict on each of them
    assert "full recovery within ~1 s of release" in output and "~0.5 % residual" in output
    assert output.count("reproduced") >= 4
    assert len(read_csv(out / "study_sensors.csv")) == 12


def test_silicone_recovers_faster_than_polyurethane_at_every_thickness(study):
    for si, pu in _pairs(study[2]):
        assert si["recovery_time_release"] is not None  # the silicone recovers within the run
        for key in ("recovery_time_unload_start", "recovery_time_release"):
            assert _t(si[key]) < _t(pu[key]) or _t(si[key]) == _t(pu[key]) == 0.0


def test_polyurethane_keeps_more_residual_strain_and_creeps_more(study):
    for si, pu in _pairs(study[2]):
        assert abs(si["residual_LE22"]) < abs(pu["residual_LE22"])
        assert abs(si["creep_LE22_hold"]) < abs(pu["creep_LE22_hold"])
        # compression under the plate: strain, creep and residual all negative
        assert pu["creep_LE22_hold"] < 0 and pu["residual_LE22"] < 0
        # the residual is a small part of the peak strain: the skin does recover
        assert abs(pu["residual_LE22"]) < 0.5 * pu["max_abs_LE22"]


def test_the_stiffer_polyurethane_strains_less_at_every_thickness(study):
    """The substitute polyurethane is stiffer than the silicone at every time: its long-term
    uniaxial curve lies above the silicone's instantaneous one over stretch 0.5..2 (mu0 0.68 vs
    0.60 MPa), so under the same 10 N its peak strain is smaller."""
    for si, pu in _pairs(study[2]):
        assert pu["max_abs_LE22"] < si["max_abs_LE22"]

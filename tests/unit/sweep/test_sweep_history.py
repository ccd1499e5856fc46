"""A sweep run writes what the table needs (case.toml, summary.json, the marker); its history
(history.h5, history.csv; FE: the fields) on request, with the same metrics either way."""
import json
import tomllib

import pandas as pd
import pytest
from typer.testing import CliRunner

from fingersim.case import parse_case
from fingersim.cli import app
from fingersim.errors import CaseError
from fingersim.sweep import load_sweep, parse_sweep, run_sweep
from fingersim.sweep.table import read_table
from fingersim.sweep.task import MARKER, RunSpec, execute

from test_sweep_runner import FE_SHORT

GRID = '[vary]\n"loads[0].fx" = ["1 N", "4 N", "6 N"]\n"loads[0].fy" = ["-200 gf", "-340 gf"]\n'
SUMMARY_ONLY = sorted([MARKER, "case.toml", "summary.json"])
WITH_HISTORY = sorted([MARKER, "case.toml", "history.csv", "history.h5", "summary.json"])
# bookkeeping and the engines' own timings: they differ between any two runs of the same case
VOLATILE = ["engine_time [s]", "write_time [s]", "wall_time [s]", "worker", "reused", "us_per_step [us]",
            "assembly_time [s]", "factor_time [s]", "solve_time [s]", "assembly_share [-]", "factorization_share [-]"]


def contents(out) -> dict[str, list[str]]:
    return {d.name: sorted(x.name for x in d.iterdir()) for d in (out / "runs").iterdir()}


def metrics(table) -> pd.DataFrame:
    return table.drop(columns=[c for c in VOLATILE if c in table.columns])


def test_the_history_only_on_request_and_the_same_table_either_way(sweep_file, tmp_path):
    plan = load_sweep(sweep_file(GRID))
    run_sweep(plan, tmp_path / "lean", workers=0)
    run_sweep(plan, tmp_path / "full", workers=0, history=True)
    assert set(map(tuple, contents(tmp_path / "lean").values())) == {tuple(SUMMARY_ONLY)}
    assert set(map(tuple, contents(tmp_path / "full").values())) == {tuple(WITH_HISTORY)}
    lean, full = read_table(tmp_path / "lean"), read_table(tmp_path / "full")
    pd.testing.assert_frame_equal(metrics(lean), metrics(full), check_exact=True)
    assert len(lean.columns) > 20  # the metrics are there, not only the bookkeeping
    for d in (tmp_path / "lean" / "runs").iterdir():
        assert json.loads((d / MARKER).read_text())["history"] is False
    assert json.loads((tmp_path / "full" / "sweep.json").read_text())["history"] is True


def test_an_fe_run_without_history_writes_no_fields(tmp_path):
    case = parse_case(tomllib.loads(FE_SHORT))
    plan = parse_sweep({"base": case, "vary": {"plate.force[1]": ["2 N", "3 N"]}})
    run_sweep(plan, tmp_path / "lean", workers=0)
    run_sweep(plan, tmp_path / "full", workers=0, history=True)
    assert set(map(tuple, contents(tmp_path / "lean").values())) == {tuple(SUMMARY_ONLY)}
    for files in contents(tmp_path / "full").values():
        assert {"history.h5", "history.csv", "fields", "fields.pvd", "summary.json"} <= set(files)
    lean, full = read_table(tmp_path / "lean"), read_table(tmp_path / "full")
    pd.testing.assert_frame_equal(metrics(lean), metrics(full), check_exact=True)
    assert "sensors.surface.max_abs_LE22 [-]" in lean.columns


def test_asking_for_the_history_later_runs_again_what_lacks_it(sweep_file, tmp_path):
    plan = load_sweep(sweep_file(GRID))
    out = tmp_path / "out"
    run_sweep(plan, out, workers=0)
    res = run_sweep(plan, out, workers=0, history=True)
    assert (res.ran, res.reused) == (6, 0)  # the complete runs lacked the history
    assert set(map(tuple, contents(out).values())) == {tuple(WITH_HISTORY)}
    res = run_sweep(plan, out, workers=0)  # a run with its history is complete for a sweep without
    assert (res.ran, res.reused) == (0, 6)
    assert set(map(tuple, contents(out).values())) == {tuple(WITH_HISTORY)}


def test_of_two_attempts_the_one_with_the_history_stays(sweep_file, tmp_path):
    p = load_sweep(sweep_file(GRID)).points[0]
    root = tmp_path / "runs"
    lean = RunSpec(p.case, p.case_hash, p.raw, p.label, False, history=False)
    full = RunSpec(p.case, p.case_hash, p.raw, p.label, False, history=True)
    first = execute(lean, str(root))
    second = execute(full, str(root))  # better: replaces the first
    assert second["history"] is True and second["finished"] != first["finished"]
    third = execute(lean, str(root))  # not better: the one in place stays
    assert third["finished"] == second["finished"]
    assert [d.name for d in root.iterdir()] == [p.case_hash[:16]]
    assert sorted(x.name for x in (root / p.case_hash[:16]).iterdir()) == WITH_HISTORY


def test_the_sweep_file_and_the_cli_ask_for_it(sweep_file, tmp_path):
    path = sweep_file(GRID, top="history = true")
    assert load_sweep(path).history is True
    runner = CliRunner()
    r = runner.invoke(app, ["sweep", str(path), "--workers", "0", "--out", str(tmp_path / "file")])
    assert r.exit_code == 0, r.output
    assert set(map(tuple, contents(tmp_path / "file").values())) == {tuple(WITH_HISTORY)}
    r = runner.invoke(app, ["sweep", str(path), "--workers", "0", "--no-history", "--out", str(tmp_path / "no")])
    assert r.exit_code == 0, r.output
    assert set(map(tuple, contents(tmp_path / "no").values())) == {tuple(SUMMARY_ONLY)}
    plain = sweep_file(GRID, name="plain.toml", top='name = "sweep"')
    r = runner.invoke(app, ["sweep", str(plain), "--workers", "0", "--history", "--out", str(tmp_path / "cli")])
    assert r.exit_code == 0, r.output
    assert set(map(tuple, contents(tmp_path / "cli").values())) == {tuple(WITH_HISTORY)}
    pd.testing.assert_frame_equal(metrics(read_table(tmp_path / "cli")), metrics(read_table(tmp_path / "no")),
                                  check_exact=True)


@pytest.mark.parametrize("value", ['"yes"', "1"])
def test_a_history_that_is_not_a_switch_is_refused(sweep_file, value):
    with pytest.raises(CaseError) as e:
        load_sweep(sweep_file(GRID, top=f"history = {value}"))
    assert e.value.field == "history"

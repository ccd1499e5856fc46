"""Running sweeps in this process (``workers = 0``): the run directories, the table, failures,
resuming, Ctrl-C. The same task runs on Dask workers (tests/integration)."""
import fcntl
import json
import tomllib

import pandas as pd
import pytest
from distributed import Client, LocalCluster

import fingersim as fs
import fingersim.sweep.cluster as cluster_mod
from fingersim.case import case_hash, parse_case
from fingersim.errors import CaseError
from fingersim.sweep import SweepInterrupted, load_sweep, run_sweep
from fingersim.sweep.cluster import DaskExecutor
from fingersim.sweep.table import read_meta, read_table
from fingersim.sweep.task import MARKER, RunSpec, execute, metric_columns

GRID = """
[vary]
"loads[0].fx" = ["1 N", "4 N", "6 N"]
"loads[0].fy" = ["-200 gf", "-340 gf"]
"""
# point 1 overturns (F_T > 2 F_N while stuck, mu = 5) after 8.9 ms: a numerical failure
WITH_FAILURE = """
[set]
"integrator.duration" = "20 ms"
"guards.stability" = "off"
[design]
kind = "zip"
[vary]
"contact.mu" = [1.5, 5.0, 1.5]
"loads[0].fx" = ["4 N", "8 N", "2 N"]
"""


def markers(out):
    return {p.parent.name: (p.stat().st_mtime_ns, p.read_text()) for p in (out / "runs").glob(f"*/{MARKER}")}


def test_sweep_writes_one_row_and_one_directory_per_run(sweep_file, tmp_path):
    plan = load_sweep(sweep_file(GRID))
    out = tmp_path / "out"
    res = run_sweep(plan, out, workers=0)
    assert (res.ok, res.failed, res.ran, res.reused) == (6, 0, 6, 0) and not res.interrupted
    t = read_table(out)
    assert list(t["run [-]"]) == list(range(6))
    assert list(t.columns[:6]) == ["run [-]", "loads[0].fx [N]", "loads[0].fy [N]", "status", "error", "case"]
    assert list(t.columns[-7:]) == ["engine_time [s]", "write_time [s]", "wall_time [s]", "worker", "case_hash",
                                    "run_dir", "reused"]
    for col in ("regime", "final_velocity [m/s]", "slip_distance [m]", "F_T [N]", "r [-]", "steps [-]"):
        assert col in t.columns
    assert (t["status"] == "ok").all() and (t["error"] == "").all() and not t["reused"].any()
    assert (t["worker"].str.startswith("local:")).all()
    # the run's own summary agrees with its inputs: F_T is the varied fx, F_N is -fy
    assert t["F_T [N]"].tolist() == pytest.approx(t["loads[0].fx [N]"].tolist())
    assert t["F_N [N]"].tolist() == pytest.approx((-t["loads[0].fy [N]"]).tolist())
    assert (t["wall_time [s]"] >= t["engine_time [s]"]).all()
    # csv = parquet, every dimensional column named with its unit
    c = pd.read_csv(out / "results.csv", keep_default_na=False)
    assert list(c.columns) == list(t.columns)
    assert c["final_velocity [m/s]"].tolist() == t["final_velocity [m/s]"].tolist()
    meta = read_meta(out)
    assert meta["inputs"] == ["loads[0].fx [N]", "loads[0].fy [N]"] and meta["units"]["F_T [N]"] == "N"
    for _, row in t.iterrows():
        d = out / row["run_dir"]
        assert d.name == row["case_hash"][:16]
        rec = json.loads((d / MARKER).read_text())
        assert rec["status"] == "ok" and rec["case_hash"] == row["case_hash"]
        assert json.loads((d / "summary.json").read_text())["case_hash"] == row["case_hash"]
        # what the table needs, no more (the history and the figures on request)
        assert sorted(x.name for x in d.iterdir()) == sorted([MARKER, "case.toml", "summary.json"])
        # case.toml is a case file that resolves to the same case
        assert case_hash(parse_case(tomllib.loads((d / "case.toml").read_text()))) == row["case_hash"]
    assert not list(out.rglob("*.part")) and not list((out / "runs").glob(".tmp-*"))
    info = json.loads((out / "sweep.json").read_text())
    assert info["state"] == "finished" and info["ok"] == 6 and info["points"] == 6


def test_a_failing_run_is_recorded_and_the_sweep_goes_on(sweep_file, tmp_path):
    plan = load_sweep(sweep_file(WITH_FAILURE, fast=False))
    out = tmp_path / "out"
    res = run_sweep(plan, out, workers=0)
    t = read_table(out)
    assert list(t["status"]) == ["ok", "failed", "ok"]
    assert "stopped: the lattice overturned" in t["error"][1]
    assert pd.isna(t["final_velocity [m/s]"][1]) and not pd.isna(t["final_velocity [m/s]"][2])
    assert res.failures == [(1, t["error"][1])]
    # the failure is complete (it would fail again): its directory holds the partial run
    d = out / t["run_dir"][1]
    assert json.loads((d / MARKER).read_text())["failure"] == "stopped"
    summary = json.loads((d / "summary.json").read_text())
    assert summary["status"] == "stopped" and summary["regime"] is None and "overturned" in summary["message"]
    again = run_sweep(plan, out, workers=0)
    assert (again.ran, again.reused) == (0, 3)
    retried = run_sweep(plan, out, workers=0, retry_failed=True)
    assert (retried.ran, retried.reused, retried.failed) == (1, 2, 1)


def test_rerun_skips_complete_runs_and_runs_only_new_points(sweep_file, tmp_path):
    out = tmp_path / "out"
    run_sweep(load_sweep(sweep_file(GRID)), out, workers=0)
    before = markers(out)
    # the same sweep (by its name and base case) with one more value: an extension
    bigger = load_sweep(sweep_file(GRID.replace('"6 N"]', '"6 N", "7 N"]'), name="bigger.toml", top='name = "sweep"'))
    res = run_sweep(bigger, out, workers=0)
    assert (res.ran, res.reused) == (2, 6)
    after = markers(out)
    assert {k: after[k] for k in before} == before  # no complete run was redone
    t = read_table(out)
    assert len(t) == 8 and t["reused"].sum() == 6
    assert set(t.loc[~t["reused"], "loads[0].fx [N]"]) == {7.0}


def test_ctrl_c_leaves_a_consistent_table_and_the_rerun_does_the_rest(sweep_file, tmp_path):
    plan = load_sweep(sweep_file(GRID))
    out = tmp_path / "out"

    def stop_after_two(p):
        if p.done == 2:
            raise KeyboardInterrupt

    with pytest.raises(SweepInterrupted) as e:
        run_sweep(plan, out, workers=0, progress=stop_after_two)
    assert len(e.value.result.records) == 2 and e.value.result.interrupted
    t = read_table(out)
    assert list(t["run [-]"]) == [0, 1] and (t["status"] == "ok").all()
    assert set(markers(out)) == {h[:16] for h in t["case_hash"]}  # the table is what is on disk
    assert json.loads((out / "sweep.json").read_text())["state"] == "interrupted"
    before = markers(out)
    res = run_sweep(plan, out, workers=0)
    assert (res.ran, res.reused, res.ok) == (4, 2, 6)
    after = markers(out)
    assert {k: after[k] for k in before} == before
    assert list(read_table(out)["reused"]) == [True, True, False, False, False, False]


def test_one_sweep_at_a_time_per_directory(sweep_file, tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    with open(out / ".sweep.lock", "a+") as fh:
        fcntl.flock(fh, fcntl.LOCK_EX)
        with pytest.raises(CaseError) as e:
            run_sweep(load_sweep(sweep_file(GRID)), out, workers=0)
    assert e.value.field == "--out" and "another sweep" in str(e.value)
    assert not (out / "results.csv").exists()


def test_half_written_directories_of_dead_workers_are_removed(sweep_file, tmp_path):
    out = tmp_path / "out"
    (out / "runs" / ".tmp-0123456789abcdef-dead").mkdir(parents=True)
    (out / "runs" / ".tmp-0123456789abcdef-dead" / "history.csv").write_text("half")
    run_sweep(load_sweep(sweep_file(GRID)), out, workers=0)
    assert not list((out / "runs").glob(".tmp-*"))


def test_a_run_is_committed_once(sweep_file, tmp_path):
    """Two attempts of one run (a worker thought dead finishes after all): the first stays."""
    p = load_sweep(sweep_file(GRID)).points[0]
    spec = RunSpec(p.case, p.case_hash, p.raw, p.label, check_stability=False)
    root = tmp_path / "runs"
    first = execute(spec, str(root))
    second = execute(spec, str(root))
    assert first["status"] == "ok" and second["finished"] == first["finished"]  # the first attempt's
    assert [d.name for d in root.iterdir()] == [p.case_hash[:16]]


def test_a_worker_with_another_fingersim_refuses_the_run(sweep_file, tmp_path):
    p = load_sweep(sweep_file(GRID)).points[0]
    root = tmp_path / "runs"
    rec = execute(RunSpec(p.case, "0" * 64, p.raw, p.label), str(root))
    assert rec["status"] == "failed" and "same fingersim" in rec["error"]
    assert not root.exists()


def test_bad_workers_is_refused_before_anything_is_written(sweep_file, tmp_path):
    with pytest.raises(CaseError) as e:
        run_sweep(load_sweep(sweep_file(GRID)), tmp_path / "out", workers=-1)
    assert e.value.field == "--workers"
    assert not (tmp_path / "out").exists()


FE_SHORT = """
engine = "fe"
name = "short"
[geometry]
skin_thickness = "1 mm"
refinement = 0.5
[plate]
time = ["0 s", "0.2 s", "0.4 s", "0.6 s", "1 s"]
force = ["0 N", "2 N", "2 N", "0 N", "0 N"]
[procedure]
duration = "1 s"
[output]
frames = ["0.2 s", "1 s"]
[recovery]
t_release = "0.6 s"
"""


@pytest.mark.parametrize("engine", ["lumped", "fe"])
def test_every_numeric_metric_has_a_unit(engine):
    if engine == "lumped":
        c = fs.shipped_case("slide_340gf")
        c = c.model_copy(update={"integrator": c.integrator.model_copy(update={"duration": 0.005})})
    else:
        c = parse_case(tomllib.loads(FE_SHORT))
    s = fs.run(c).summary
    cols = metric_columns(s)
    for k, v in cols.items():
        if isinstance(v, (int, float)) and not isinstance(v, bool):
            assert k.endswith("]") and not k.endswith("[?]"), k
    assert "units" not in cols and "wall_time [s]" not in cols and "status" not in cols
    if engine == "lumped":
        assert cols["final_velocity [m/s]"] == s["final_velocity"] and cols["regime"] == s["regime"]
    else:
        m = s["sensors"]["surface"]
        assert cols["sensors.surface.max_abs_LE22 [-]"] == m["max_abs_LE22"]
        assert cols["sensors.surface.recovery.release.t_ref [s]"] == pytest.approx(0.6)
        assert cols["max_plate_RF2 [N]"] == pytest.approx(2.0)


def test_a_task_the_cluster_could_not_run_is_a_failed_record(sweep_file, tmp_path, monkeypatch):
    """The task never raises; when Dask reports an error anyway (e.g. KilledWorker) the run is a
    failed row naming it, and the other runs are unaffected."""
    plan = load_sweep(sweep_file(GRID))
    real = cluster_mod.execute

    def flaky(spec, root, figures=False):
        if spec.case_hash == plan.points[1].case_hash:
            raise RuntimeError("the cluster lost it")
        return real(spec, root, figures)

    monkeypatch.setattr(cluster_mod, "execute", flaky)  # threads of this process: the same module
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address="127.0.0.1:0") as lc, \
            Client(lc) as client:
        ex = DaskExecutor(client, owns_client=False)
        tasks = [(p.index, RunSpec(p.case, p.case_hash, p.raw, p.label, False)) for p in plan.points[:3]]
        recs = dict(ex.run(tasks, str(tmp_path / "runs"), False))
    assert sorted(recs) == [0, 1, 2]
    assert recs[1]["status"] == "failed" and recs[1]["error"] == "RuntimeError: the cluster lost it"
    assert recs[0]["status"] == recs[2]["status"] == "ok"

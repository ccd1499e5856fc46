"""Symbolic links planted in a sweep's output directory are never followed: the sweep writes only
into directories it made, and replaces (never writes through) a link where one of its files goes."""
import json
import os

import pytest
from typer.testing import CliRunner

from fingersim.cli import app
from fingersim.errors import CaseError
from fingersim.sweep import load_sweep, run_sweep
from fingersim.sweep.table import read_table
from fingersim.sweep.task import MARKER

GRID = '[vary]\n"loads[0].fx" = ["1 N", "4 N"]\n'


@pytest.fixture
def victim(tmp_path):
    """A directory the sweep must never touch, with a file in it."""
    d = tmp_path / "victim"
    d.mkdir()
    (d / "precious.txt").write_text("keep me\n")
    return d


def untouched(victim):
    assert sorted(p.name for p in victim.iterdir()) == ["precious.txt"]
    assert (victim / "precious.txt").read_text() == "keep me\n"


def test_a_planted_runs_link_is_refused_before_any_run(sweep_file, tmp_path, victim):
    out = tmp_path / "out"
    out.mkdir()
    (out / "runs").symlink_to(victim)
    with pytest.raises(CaseError) as e:
        run_sweep(load_sweep(sweep_file(GRID)), out, workers=0)
    assert e.value.field == "--out" and "runs is a symbolic link" in str(e.value)
    untouched(victim)
    assert sorted(p.name for p in out.iterdir()) == ["runs"]  # nothing written, not even the lock
    # through the CLI: one line, exit 2; a dangling link is refused the same way
    (out / "runs").unlink()
    (out / "runs").symlink_to(tmp_path / "nowhere")
    r = CliRunner().invoke(app, ["sweep", str(sweep_file(GRID)), "--workers", "0", "--out", str(out)],
                           env={"COLUMNS": "300"})
    assert r.exit_code == 2, r.output
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: --out = ") and "symbolic link" in lines[0]
    assert not (tmp_path / "nowhere").exists()


def test_a_run_directory_that_is_a_link_is_not_complete_and_is_replaced(sweep_file, tmp_path, victim):
    plan = load_sweep(sweep_file(GRID))
    out = tmp_path / "out"
    runs = out / "runs"
    runs.mkdir(parents=True)
    p0, p1 = plan.points
    # a link to a directory holding a marker that would pass for the run's own
    fake = {"status": "ok", "case_hash": p0.case_hash, "metrics": {"regime": "fake"}}
    (victim / MARKER).write_text(json.dumps(fake))
    (runs / p0.case_hash[:16]).symlink_to(victim)
    # a real directory whose marker is a link to that marker
    (runs / p1.case_hash[:16]).mkdir()
    (runs / p1.case_hash[:16] / MARKER).symlink_to(victim / MARKER)
    # a temporary name that is a link
    (runs / ".tmp-0123456789abcdef-dead").symlink_to(victim)
    res = run_sweep(plan, out, workers=0)
    assert (res.ran, res.reused, res.ok) == (2, 0, 2)  # neither link counted as complete
    assert sorted(p.name for p in victim.iterdir()) == [MARKER, "precious.txt"]
    assert json.loads((victim / MARKER).read_text()) == fake and (victim / "precious.txt").read_text() == "keep me\n"
    for p in plan.points:  # the link itself was replaced by the run's own directory
        d = runs / p.case_hash[:16]
        assert d.is_dir() and not d.is_symlink() and not (d / MARKER).is_symlink()
        assert json.loads((d / MARKER).read_text())["case_hash"] == p.case_hash
    assert not list(runs.glob(".tmp-*"))
    assert list(read_table(out)["regime"]) != ["fake", "fake"]


def test_a_run_directory_that_is_a_file_is_replaced(sweep_file, tmp_path):
    plan = load_sweep(sweep_file(GRID))
    runs = tmp_path / "out" / "runs"
    runs.mkdir(parents=True)
    (runs / plan.points[0].case_hash[:16]).write_text("not a run\n")
    res = run_sweep(plan, tmp_path / "out", workers=0)
    assert res.ok == 2 and (runs / plan.points[0].case_hash[:16] / MARKER).is_file()


@pytest.mark.parametrize("target_exists", [True, False])
def test_a_planted_lock_link_neither_creates_nor_truncates_its_target(sweep_file, tmp_path, target_exists):
    out = tmp_path / "out"
    out.mkdir()
    target = tmp_path / "target.txt"
    if target_exists:
        target.write_text("keep me\n")
    (out / ".sweep.lock").symlink_to(target)
    with pytest.raises(CaseError) as e:
        run_sweep(load_sweep(sweep_file(GRID)), out, workers=0)
    assert e.value.field == "--out" and ".sweep.lock is a symbolic link" in str(e.value)
    if target_exists:
        assert target.read_text() == "keep me\n"
    else:
        assert not target.exists()
    assert sorted(p.name for p in out.iterdir()) == [".sweep.lock"]  # nothing run, nothing written


def test_the_table_and_the_plan_replace_a_planted_link_not_its_target(sweep_file, tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    targets = {}
    for name in ("results.csv", "results.parquet", "sweep.json"):
        t = tmp_path / f"target-{name}"
        t.write_text("keep me\n")
        (out / name).symlink_to(t)
        targets[name] = t
    plan = load_sweep(sweep_file(GRID))
    with pytest.raises(CaseError) as e:  # a sweep.json that is a link is not read: not a sweep's
        run_sweep(plan, out, workers=0)
    assert "sweep.json that is not one a sweep wrote" in str(e.value) and "keep me" not in str(e.value)
    res = run_sweep(plan, out, workers=0, overwrite=True)
    assert res.ok == 2
    for name, t in targets.items():
        assert t.read_text() == "keep me\n"
        assert (out / name).is_file() and not (out / name).is_symlink()
    assert json.loads((out / "sweep.json").read_text())["state"] == "finished"
    assert len(read_table(out)) == 2


def test_out_itself_may_be_a_link_the_user_made(sweep_file, tmp_path):
    """--out is the user's choice: a link there is followed (only links inside it are not)."""
    real = tmp_path / "real"
    real.mkdir()
    os.symlink(real, tmp_path / "out")
    res = run_sweep(load_sweep(sweep_file(GRID)), tmp_path / "out", workers=0)
    assert res.ok == 2 and (real / "results.csv").is_file() and len(list((real / "runs").iterdir())) == 2

"""A sweep, map or study never silently replaces an earlier, different one in its --out: it is
refused (one line, exit 2, nothing run or written) unless --overwrite, which deletes the earlier
runs that are not in the new plan and reuses the complete ones that are."""
import json

import pytest
from typer.testing import CliRunner

from fingersim.cli import app
from fingersim.errors import CaseError
from fingersim.sweep import load_sweep, run_sweep
from fingersim.sweep.table import read_table
from fingersim.sweep.task import MARKER

A = '[vary]\n"loads[0].fx" = ["1 N", "4 N", "6 N"]\n'
B = '[vary]\n"loads[0].fx" = ["4 N", "6 N", "8 N"]\n'  # shares two points with A
runner = CliRunner()


def snapshot(out):
    """Every file under ``out`` with its content (what a refused sweep must leave as it was)."""
    return {str(p.relative_to(out)): p.read_bytes() for p in sorted(out.rglob("*")) if p.is_file()}


def run_dirs(out):
    return sorted(d.name for d in (out / "runs").iterdir())


def one_line(text: str) -> str:
    lines = [ln for ln in text.strip().splitlines() if ln.strip()]
    assert len(lines) == 1, text
    return lines[0]


@pytest.fixture
def earlier(sweep_file, tmp_path):
    """``out`` holding the finished sweep A (named "sweep")."""
    out = tmp_path / "out"
    run_sweep(load_sweep(sweep_file(A, name="a.toml", top='name = "sweep"')), out, workers=0)
    return out


def test_a_different_sweep_is_refused_before_anything_is_written(sweep_file, earlier):
    before = snapshot(earlier)
    other = load_sweep(sweep_file(B, name="b.toml", top='name = "sweep"'))
    with pytest.raises(CaseError) as e:
        run_sweep(other, earlier, workers=0)
    assert e.value.field == "--out" and "holds another sweep of 'sweep' (3 runs, 1 of them not in this one)" \
        in str(e.value) and "--overwrite" in str(e.value)
    assert snapshot(earlier) == before
    # another name, or another base case, is another sweep even with the same points
    renamed = load_sweep(sweep_file(A, name="c.toml", top='name = "renamed"'))
    with pytest.raises(CaseError, match="holds another sweep \\('sweep', 3 runs; this one is 'renamed'\\)"):
        run_sweep(renamed, earlier, workers=0)
    rebased = load_sweep(sweep_file(A, name="d.toml", top='name = "sweep"', base="slide_reading_4p6N_280gf"))
    with pytest.raises(CaseError, match="on another base case"):
        run_sweep(rebased, earlier, workers=0)
    assert snapshot(earlier) == before


def test_overwrite_deletes_the_runs_not_in_the_new_sweep_and_reuses_the_others(sweep_file, earlier):
    a = load_sweep(sweep_file(A, name="a.toml", top='name = "sweep"'))
    b = load_sweep(sweep_file(B, name="b.toml", top='name = "sweep"'))
    shared = {p.case_hash[:16] for p in b.points} & {p.case_hash[:16] for p in a.points}
    assert len(shared) == 2
    kept = {h: (earlier / "runs" / h / MARKER).read_text() for h in shared}
    res = run_sweep(b, earlier, workers=0, overwrite=True)
    assert (res.ran, res.reused) == (1, 2)
    assert run_dirs(earlier) == sorted(p.case_hash[:16] for p in b.points)  # one directory per row
    assert {h: (earlier / "runs" / h / MARKER).read_text() for h in shared} == kept
    t = read_table(earlier)
    assert list(t["loads[0].fx [N]"]) == [4.0, 6.0, 8.0]
    info = json.loads((earlier / "sweep.json").read_text())
    assert info["runs"] == [p.case_hash[:16] for p in b.points] and info["base_hash"] == b.base_hash
    # and now B is the sweep there: rerunning it resumes, A is refused
    assert run_sweep(b, earlier, workers=0).reused == 3
    with pytest.raises(CaseError):
        run_sweep(a, earlier, workers=0)


@pytest.mark.parametrize("plant", ["no sweep.json", "garbage sweep.json", "run directories only"])
def test_what_cannot_be_told_apart_is_another_sweep(sweep_file, earlier, plant):
    if plant == "no sweep.json":
        (earlier / "sweep.json").unlink()
    elif plant == "garbage sweep.json":
        (earlier / "sweep.json").write_text('{"password": "hunter2"}')
    else:
        for f in ("sweep.json", "results.csv", "results.parquet"):
            (earlier / f).unlink()
    other = load_sweep(sweep_file(B, name="b.toml", top='name = "sweep"'))
    with pytest.raises(CaseError) as e:
        run_sweep(other, earlier, workers=0)
    assert "hunter2" not in str(e.value) and "password" not in str(e.value)
    assert run_sweep(other, earlier, workers=0, overwrite=True).reused == 2


def test_the_same_sweep_or_an_extension_needs_no_overwrite(sweep_file, earlier):
    same = load_sweep(sweep_file(A, name="a.toml", top='name = "sweep"'))
    assert run_sweep(same, earlier, workers=0).reused == 3
    more = load_sweep(sweep_file(A.replace('"6 N"]', '"6 N", "7 N"]'), name="e.toml", top='name = "sweep"'))
    res = run_sweep(more, earlier, workers=0)
    assert (res.ran, res.reused) == (1, 3)


def test_the_cli_refuses_in_one_line_and_overwrites_on_request(sweep_file, earlier):
    b = sweep_file(B, name="b.toml", top='name = "sweep"')
    before = snapshot(earlier)
    r = runner.invoke(app, ["sweep", str(b), "--workers", "0", "--out", str(earlier)], env={"COLUMNS": "300"})
    assert r.exit_code == 2, r.output
    line = one_line(r.stderr)
    assert line.startswith(f"error: --out = '{earlier}': holds another sweep") and "--overwrite" in line
    assert snapshot(earlier) == before and r.stdout == ""
    r = runner.invoke(app, ["sweep", str(b), "--workers", "0", "--out", str(earlier), "--overwrite"])
    assert r.exit_code == 0, r.output
    assert "1 run now, 2 complete from an earlier sweep" in r.stdout


def test_a_map_with_other_points_does_not_replace_the_earlier_map(tmp_path):
    out = tmp_path / "map"
    common = ["map", "slide_340gf", "--duration", "5 ms", "--workers", "0", "--out", str(out)]
    r = runner.invoke(app, [*common, "--n", "3"], env={"COLUMNS": "300"})
    assert r.exit_code == 0, r.output
    before = snapshot(out)
    # 2 x 2 points: the corners of the 3 x 3 map, whose other 5 points it would leave behind
    r = runner.invoke(app, [*common, "--n", "2"], env={"COLUMNS": "300"})
    assert r.exit_code == 2 and "holds another sweep of 'regime_map' (9 runs, 5 of them not in this one)" \
        in one_line(r.stderr)
    assert snapshot(out) == before
    r = runner.invoke(app, [*common, "--n", "2", "--overwrite"], env={"COLUMNS": "300"})
    assert r.exit_code == 0, r.output
    assert "0 run now, 4 complete from an earlier sweep" in r.stdout
    t = read_table(out)
    assert len(t) == 4 and len(run_dirs(out)) == 4  # every run directory is a row of the table
    assert len((out / "regime_map.csv").read_text().strip().splitlines()) == 1 + 4
    # a map extended (3 x 3 again: the 4 corners and 5 new points) needs no --overwrite
    r = runner.invoke(app, [*common, "--n", "3"], env={"COLUMNS": "300"})
    assert r.exit_code == 0 and "5 run now, 4 complete from an earlier sweep" in r.stdout


def test_a_study_does_not_replace_another_sweep(sweep_file, earlier):
    before = snapshot(earlier)
    r = runner.invoke(app, ["study", "skin_recovery", "--quick", "--workers", "0", "--out", str(earlier)],
                      env={"COLUMNS": "300"})
    assert r.exit_code == 2, r.output
    assert "holds another sweep ('sweep', 3 runs; this one is 'skin_recovery')" in one_line(r.stderr)
    assert snapshot(earlier) == before

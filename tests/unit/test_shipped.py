"""Everything fingersim ships runs: every shipped case (a short version where the full one is
slow), every shipped sweep and material validates, every example runs."""
from __future__ import annotations

import json
import runpy
import sys
from pathlib import Path

import pytest

import fingersim as fs
from fingersim.api import write
from fingersim.case import case_hash, load_case
from fingersim.materials import list_materials
from fingersim.sweep import load_sweep, shipped_sweep_names

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
LUMPED_SHORT = "50 ms"  # [s] of a shipped lumped case (the full ones run in `make validate`)
FE_COARSE = 0.5  # [-] geometry.refinement of a shipped FE case (element sizes x 2): the whole protocol


def short(case):
    if case.engine == "lumped":
        changes = {"integrator.duration": LUMPED_SHORT}
        if case.classify.window is not None:
            changes["classify.window"] = "25 ms"
        return case.replace(changes)
    return case.replace({"geometry.refinement": FE_COARSE * case.geometry.refinement})


@pytest.mark.parametrize("name", fs.shipped_cases())
def test_every_shipped_case_runs(name, tmp_path):
    case = short(fs.shipped_case(name))
    res = fs.run(case)
    out = write(res, tmp_path / name)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "ok" and summary["case_hash"] == case_hash(case)
    assert case_hash(load_case(out / "case.toml")) == case_hash(case)  # the run directory runs again
    assert (out / "history.h5").stat().st_size > 0 and list(out.glob("*.png"))


@pytest.mark.parametrize("name", shipped_sweep_names())
def test_every_shipped_sweep_validates(name):
    plan = load_sweep(name)
    assert plan.points and all(p.case for p in plan.points)


def test_every_shipped_material_loads():
    assert len(list_materials()) >= 4


EXAMPLE_ARGS = {}  # example file -> extra argv (each example is quick by design)


@pytest.mark.parametrize("path", sorted(EXAMPLES.rglob("*.py")), ids=lambda p: str(p.relative_to(EXAMPLES)))
def test_every_example_runs(path, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(sys, "argv", [str(path), str(tmp_path / "out"), *EXAMPLE_ARGS.get(path.name, [])])
    runpy.run_path(str(path), run_name="__main__")

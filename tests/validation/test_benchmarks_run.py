"""Every benchmark runs (in its quick form) and ends with its one-line JSON of figures. Not a
timing test: the figures are read by people, on a machine they know."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parents[2] / "benchmarks"
QUICK = {
    "lumped_step.py": ["--quick"],
    "fe_creep.py": ["--quick", "--repeat", "1", "--no-peer"],
    "fe_slide.py": ["--dof", "3000", "--repeat", "1"],
    "fe_sensor_arrays.py": ["--repeat", "1", "--points", "20"],
    "indenters_closest.py": ["--repeat", "1", "--number", "5"],
    "sweep_scaling.py": ["--quick"],
    "fit_material.py": ["--repeat", "1"],
    "sensing_compensate.py": ["--samples", "100000", "--repeat", "2"],
}

pytestmark = pytest.mark.validate


@pytest.mark.parametrize("script", sorted(QUICK))
def test_benchmark_runs_and_ends_with_its_figures(script, tmp_path):
    r = subprocess.run([sys.executable, str(BENCH / script), *QUICK[script]], capture_output=True, text=True,
                       timeout=1200, cwd=tmp_path)
    assert r.returncode == 0, r.stderr[-2000:]
    figures = json.loads(r.stdout.strip().splitlines()[-1])
    assert isinstance(figures, dict) and figures


def test_every_benchmark_is_run_here():
    assert sorted(p.name for p in BENCH.glob("*.py")) == sorted(QUICK)

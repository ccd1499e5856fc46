"""Parameter sweeps on Dask distributed: one base case, the fields to vary, one results table.

The pipeline of a sweep, module by module::

    sweep file (spec)  ->  design (designs)  ->  one validated case per point (paths, spec)
        ->  executor (cluster: LocalCluster, an existing cluster, or this process)
        ->  each run on a worker (task: run, write its directory, mark it complete)
        ->  results.parquet / results.csv (table), figures (plots)

From Python::

    from fingersim.sweep import load_sweep, run_sweep
    plan = load_sweep("my_sweep.toml")           # everything validated, nothing run
    res = run_sweep(plan, "results/my_sweep")    # a LocalCluster, one worker per core
    res.table                                    # pandas DataFrame, one row per run

See docs/sweep.md for the file format, the designs, the outputs and the failure semantics.
"""
from __future__ import annotations

from fingersim.sweep.runner import SweepInterrupted, SweepProgress, SweepResult, run_sweep
from fingersim.sweep.spec import Point, SweepPlan, load_sweep, parse_sweep, shipped_sweep_names, shipped_sweep_path

__all__ = [
    "Point",
    "SweepInterrupted",
    "SweepPlan",
    "SweepProgress",
    "SweepResult",
    "load_sweep",
    "parse_sweep",
    "run_sweep",
    "shipped_sweep_names",
    "shipped_sweep_path",
]

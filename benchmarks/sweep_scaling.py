r"""Sweep scaling: 64 short lumped runs on 1 and 2 local Dask workers, and the per-run overhead.

Run with the project's interpreter::

    .venv/bin/python benchmarks/sweep_scaling.py [--repeats 3] [--runs 64] [--history] [--quick]

The sweep is a grid of 8 x 8 bone loads (F_T 1..6 N x F_N 150..400 gf) on the shipped case
``slide_reading_4p6N_340gf``, each run 10 s of simulated time (10^5 steps of 0.1 ms, every
100th recorded), about 0.25 s of engine time: the stability estimate, the time loop, the metrics.
Each run writes what a sweep run writes by default, its summary.json, plus the sweep's own
case.toml and marker; with ``--history`` also its history.h5 and history.csv (the rest of what
``fingersim run`` writes; no figures either way).

Each repetition runs the same sweep three ways, into fresh directories: in this process without
Dask (``workers = 0``, the reference), and on a new ``LocalCluster`` of 1 and of 2 worker
processes (one thread each). The three are interleaved within a repetition, so a change of the
machine's load affects them alike; the figures are the medians over the repetitions.

Warm-up: numba compiles the kernels once per machine and each worker process loads them from the
on-disk cache (``fingersim._jit``) on its first run. Before a sweep is timed, every worker runs a
2 ms lumped case through ``fingersim.api.run`` (``Client.run``): imports, kernel loading and
the first call happen there, not in the timed sweep (``warm_s`` is that time). The in-process
reference is warmed the same way. The cluster's start-up is not timed either.

Figures
-------
``makespan_W`` [s]
    wall time of ``run_sweep`` on W workers (submission, every run, the result table writes).
``throughput_W`` [runs/s]
    runs / makespan.
``speedup_2_workers``
    makespan_1 / makespan_2 within a repetition, median (linear = 2 on 2 cores).
per-run time [s], median over the runs of the 1-worker sweep, from each run's record:
    ``engine_s`` the run itself (``fingersim.api.run``), ``results_write_s`` writing its results
    (summary.json; with ``--history`` its history too), ``sweep_io_s`` the sweep's own I/O (case.toml,
    the marker written last, the rename into place); and ``scheduling_s`` = makespan_1 / runs -
    (engine + results write + sweep I/O) averaged over the runs: what Dask and the client cost
    per run (dispatch, transfer of the case and of the record, the results table, the gaps).
``overhead_s``
    sweep_io_s + scheduling_s: what running a case inside a sweep costs on top of running it
    with ``fingersim run``. It does not grow with the run's length (the marker and case file are
    small; the record carries the summary, not the history).
``overhead_share``
    overhead_s / (1 s + overhead_s): the share of the worker's time a 1 s run loses to the sweep
    machinery (the target: < 0.10). ``overhead_share_measured`` is the same against the
    benchmark's own run (engine + results write).
``scheduling_vs_in_process_s``
    (makespan_1 - makespan_0) / runs: the cost of Dask against a plain loop in this process
    (includes any difference in the runs' own speed between the two phases).
``utilisation_W``
    (sum over the runs of engine + results write + sweep I/O) / (W x makespan_W): the share of
    the workers' time spent on the runs; 1 - utilisation is what the machinery leaves idle.
``speedup_at_equal_run_speed``
    2 x utilisation_2 / utilisation_1, median over the repetitions: the speed-up the machinery
    allows when the runs themselves go as fast on 2 workers as on 1. On a machine shared with
    other jobs they do not (another job takes a core; ``engine_s_2`` > ``engine_s_1``), and the
    raw speed-up says more about the machine's load than about the sweep.
``engine_s_in_process``, ``engine_s_1``, ``engine_s_2``, ``speedup_2_vs_in_process``
    the median engine time per run in each configuration (a shared machine's load changes it
    between phases: read the speed-up beside them), and makespan_0 / makespan_2.

The last line printed is one JSON object with every figure.
"""
from __future__ import annotations

import argparse
import json
import logging
import os
import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path


def warm() -> float:
    """Imports, numba kernels from the cache, one short run: what a worker does once."""
    t = time.perf_counter()
    import fingersim.api as api

    c = api.shipped_case("slide_reading_4p6N_340gf")
    c = c.model_copy(update={"integrator": c.integrator.model_copy(update={"duration": 0.002})})
    api.run(c)
    return time.perf_counter() - t


def plan_of(n_runs: int):
    import numpy as np

    from fingersim.sweep import parse_sweep

    side = int(round(n_runs ** 0.5))
    if side * side != n_runs:
        raise SystemExit(f"--runs must be a square (a grid side x side), got {n_runs}")
    return parse_sweep({
        "name": "sweep_scaling",
        "base": "slide_reading_4p6N_340gf",
        "set": {"integrator.duration": "10 s", "output.every": 100, "classify.window": "1 s"},
        "vary": {"loads[0].fx": [f"{float(x)!r} N" for x in np.linspace(1.0, 6.0, side)],
                 "loads[0].fy": [f"{-float(x)!r} gf" for x in np.linspace(150.0, 400.0, side)]},
    })


def timed_sweep(plan, workers: int, root: Path, history: bool = False) -> dict:
    """One sweep on ``workers`` local workers (0: in this process), warmed; its figures."""
    from fingersim.sweep import run_sweep
    from fingersim.sweep.cluster import local_cluster

    out = Path(tempfile.mkdtemp(prefix=f"w{workers}-", dir=root))
    executor = None
    where: dict = {"workers": 0}
    if workers:
        executor = local_cluster(workers)
        executor.client.wait_for_workers(workers, timeout=60)
        where = {"client": executor.client}
    try:
        warm_s = max(executor.client.run(warm).values()) if executor else warm()
        t0 = time.perf_counter()
        res = run_sweep(plan, out, history=history, **where)
        makespan = time.perf_counter() - t0
    finally:
        if executor is not None:
            executor.close()
    recs = list(res.records.values())
    if res.failed:
        raise SystemExit(f"{res.failed} runs failed: {res.failures[:3]}")
    shutil.rmtree(out, ignore_errors=True)
    return {"workers": workers, "makespan": makespan, "warm_s": warm_s, "n": len(recs),
            "engine": [r["engine_time"] for r in recs], "results_write": [r["results_write_time"] for r in recs],
            "sweep_io": [r["sweep_io_time"] for r in recs],
            "workers_used": len({r["worker"] for r in recs})}


def busy(r: dict) -> float:
    """Worker utilisation: the time the workers spent on the runs (engine, results, sweep I/O)
    over workers x makespan. 1 = never idle; what the sweep machinery loses is 1 - this."""
    work = sum(r["engine"]) + sum(r["results_write"]) + sum(r["sweep_io"])
    return work / (max(r["workers"], 1) * r["makespan"])


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeats", type=int, default=3, help="repetitions (medians are reported)")
    ap.add_argument("--runs", type=int, default=64, help="runs per sweep (a square number)")
    ap.add_argument("--history", action="store_true", help="each run writes its history too (history.h5, history.csv)")
    ap.add_argument("--quick", action="store_true", help="16 runs, 2 repetitions: a smoke test of the benchmark")
    args = ap.parse_args()
    if args.quick:
        args.runs, args.repeats = 16, 2
    logging.getLogger("distributed").setLevel(logging.ERROR)
    import distributed  # noqa: F401 - configures its loggers; silence them after

    logging.getLogger("distributed").setLevel(logging.ERROR)
    from fingersim.sweep.cluster import local_cores

    t_start = time.perf_counter()
    load_start = os.getloadavg()[0]
    plan = plan_of(args.runs)
    root = Path(tempfile.mkdtemp(prefix="fingersim-sweep-bench-"))
    reps: list[dict[int, dict]] = []
    try:
        for k in range(args.repeats):
            rep = {}
            for w in (0, 1, 2):
                rep[w] = timed_sweep(plan, w, root, args.history)
                r = rep[w]
                print(f"repetition {k + 1}/{args.repeats}, {'in-process' if w == 0 else f'{w} worker(s)'}: "
                      f"{r['n']} runs in {r['makespan']:.2f} s ({r['n'] / r['makespan']:.2f} runs/s; "
                      f"warm-up {r['warm_s']:.2f} s; load {os.getloadavg()[0]:.2f})", flush=True)
            reps.append(rep)
    finally:
        shutil.rmtree(root, ignore_errors=True)

    med = statistics.median
    n = args.runs
    makespan = {w: med(r[w]["makespan"] for r in reps) for w in (0, 1, 2)}
    speedups = [r[1]["makespan"] / r[2]["makespan"] for r in reps]
    one = [r[1] for r in reps]
    engine = med(x for r in one for x in r["engine"])
    results_write = med(x for r in one for x in r["results_write"])
    sweep_io = med(x for r in one for x in r["sweep_io"])
    scheduling = med(r["makespan"] / r["n"] - (sum(r["engine"]) + sum(r["results_write"]) + sum(r["sweep_io"])) / r["n"]
                     for r in one)
    overhead = sweep_io + scheduling
    vs_in_process = med((r[1]["makespan"] - r[0]["makespan"]) / n for r in reps)
    figures = {
        "runs": n, "repeats": args.repeats, "cores": local_cores(), "history": args.history,
        "makespan_in_process": makespan[0], "makespan_1": makespan[1], "makespan_2": makespan[2],
        "throughput_in_process": n / makespan[0], "throughput_1": n / makespan[1], "throughput_2": n / makespan[2],
        "speedup_2_workers": med(speedups), "speedups_2_workers": speedups,
        "speedup_target": 0.85 * 2,
        "engine_s": engine, "results_write_s": results_write, "sweep_io_s": sweep_io, "scheduling_s": scheduling,
        "overhead_s": overhead, "overhead_share": overhead / (1.0 + overhead),
        "overhead_share_measured": overhead / (engine + results_write + overhead),
        "scheduling_vs_in_process_s": vs_in_process,
        "speedup_2_vs_in_process": med(r[0]["makespan"] / r[2]["makespan"] for r in reps),
        "utilisation_1": med(busy(r[1]) for r in reps), "utilisation_2": med(busy(r[2]) for r in reps),
        "speedup_at_equal_run_speed": med(2 * busy(r[2]) / busy(r[1]) for r in reps),
        "engine_s_in_process": med(x for r in reps for x in r[0]["engine"]),
        "engine_s_1": engine, "engine_s_2": med(x for r in reps for x in r[2]["engine"]),
        "warm_s_1": med(r[1]["warm_s"] for r in reps), "warm_s_2": med(r[2]["warm_s"] for r in reps),
        "workers_used_2": min(r[2]["workers_used"] for r in reps),
        "loadavg_1min_start": load_start, "loadavg_1min_end": os.getloadavg()[0],
        "benchmark_wall_s": time.perf_counter() - t_start,
    }
    print(f"\n{n} runs of {engine:.3f} s (engine) + {results_write:.3f} s (results) each; medians of {args.repeats}:")
    for w, label in ((0, "in this process"), (1, "1 worker"), (2, "2 workers")):
        print(f"  {label:16s} {makespan[w]:7.2f} s  {n / makespan[w]:6.2f} runs/s")
    print(f"  speed-up on 2 workers: {figures['speedup_2_workers']:.3f} (linear 2; target >= 1.70), "
          f"per repetition {', '.join(f'{s:.3f}' for s in speedups)}")
    print(f"  engine time per run (median): {figures['engine_s_in_process'] * 1e3:.1f} ms in this process, "
          f"{engine * 1e3:.1f} ms on 1 worker, {figures['engine_s_2'] * 1e3:.1f} ms on 2 workers "
          "(the other tenants of the machine change it between phases)")
    print(f"  worker utilisation: {100 * figures['utilisation_1']:.1f} % on 1 worker, "
          f"{100 * figures['utilisation_2']:.1f} % on 2 workers; the speed-up at equal run speed "
          f"2 x util_2 / util_1 = {figures['speedup_at_equal_run_speed']:.3f}")
    print(f"  per run: engine {engine * 1e3:.1f} ms, results write {results_write * 1e3:.1f} ms, "
          f"sweep I/O {sweep_io * 1e3:.2f} ms, scheduling {scheduling * 1e3:.2f} ms "
          f"(Dask against a plain loop: {vs_in_process * 1e3:.2f} ms)")
    print(f"  overhead {overhead * 1e3:.2f} ms per run: {100 * figures['overhead_share']:.2f} % of a 1 s run "
          f"(target < 10 %); {100 * figures['overhead_share_measured']:.2f} % of this benchmark's runs")
    print(f"total {figures['benchmark_wall_s']:.1f} s")
    print(json.dumps(figures))
    return 0


if __name__ == "__main__":
    sys.exit(main())

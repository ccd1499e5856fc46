r"""Nanoseconds per sample of the skin-delay compensation filter (fingersim.sensing).

Run with the project's interpreter::

    .venv/bin/python benchmarks/sensing_compensate.py [--samples N] [--repeat R]

Figures
-------
run
    ``Compensator.run`` on N samples of white noise (default 10^6) after a first call has compiled
    (or loaded) the kernel: the median, min and max over R repetitions (default 7), per sample, for
    the two shipped Prony materials (gls40_silicone: 2 terms; poly74_45_polyurethane: 3 terms),
    without and with the output's low-pass (tau_r = 5 ms). The target is <= 1 us per sample.
step
    ``Compensator.step`` called from Python, one sample per call, on 10^5 samples (N / 10): the
    Python call's overhead dominates; the figure is what a Python streaming loop pays per sample.
    From numba code, ``compensate_step`` costs what ``run`` costs per sample.
It ends with one line of JSON holding every figure.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import time

import numpy as np

from fingersim.sensing import Compensator

MATERIALS = ("gls40_silicone", "poly74_45_polyurethane")


def per_sample(fn, n: int, repeat: int) -> list[float]:
    out = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        out.append((time.perf_counter() - t0) / n * 1e9)
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=1_000_000)
    ap.add_argument("--repeat", type=int, default=7)
    a = ap.parse_args()
    n, rep = a.samples, max(1, a.repeat)
    x = np.random.default_rng(0).standard_normal(n)
    xs = x[: max(1, n // 10)].tolist()
    figures: dict = {"samples": n, "repeat": rep, "dt_s": 1e-3}
    t_start = time.perf_counter()
    for mat in MATERIALS:
        for tr in (0.0, 5e-3):
            c = Compensator(mat, 1e-3, tau_r=tr)
            c.run(x[:10])  # compile or load the kernel
            ts = per_sample(lambda: c.run(x), n, rep)
            key = f"{mat}_tau_r_{tr * 1e3:g}ms"
            figures[f"run_ns_per_sample_{key}"] = statistics.median(ts)
            figures[f"run_ns_per_sample_{key}_min"] = min(ts)
            figures[f"run_ns_per_sample_{key}_max"] = max(ts)
            print(f"run  {key:45s} median {statistics.median(ts):7.1f} ns/sample "
                  f"(min {min(ts):.1f}, max {max(ts):.1f}; {rep} x {n} samples)")
        c = Compensator(mat, 1e-3)
        step = c.step
        c.step(0.0)

        def loop():
            for v in xs:
                step(v)

        ts = per_sample(loop, len(xs), max(1, rep // 2))
        figures[f"step_us_per_sample_{mat}"] = statistics.median(ts) / 1e3
        print(f"step {mat:45s} median {statistics.median(ts) / 1e3:7.3f} us/sample (Python call per sample, "
              f"{len(xs)} samples)")
    worst = max(v for k, v in figures.items() if k.startswith("run_ns_per_sample_") and not k.endswith(("_min", "_max")))
    figures["run_us_per_sample_worst_median"] = worst / 1e3
    figures["run_target_1us_met"] = worst / 1e3 <= 1.0
    figures["machine"] = {"cpu": platform.processor() or platform.machine(), "python": platform.python_version(),
                          "nproc": len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()}
    figures["benchmark_wall_s"] = time.perf_counter() - t_start
    print(f"worst median of run: {worst:.1f} ns/sample ({'meets' if worst <= 1000 else 'misses'} the 1 us target)")
    print(json.dumps(figures))
    return 0


if __name__ == "__main__":
    sys.exit(main())

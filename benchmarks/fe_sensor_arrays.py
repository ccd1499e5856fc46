r"""What sensor arrays cost: the default fingertip case (the 17 s creep-recovery protocol) with no
array and with one line of 100 points at 1 mm depth (U2, LE22, S22, pressure, mises).

Run with the project's interpreter::

    .venv/bin/python benchmarks/fe_sensor_arrays.py [--repeat N] [--points 100]

The two cases are run alternately ``--repeat`` times after a first discarded pair (it compiles
or loads the kernels). Figures per run: the engine's ``wall_time`` (procedure and recording) and
the model build (mesh, and for the arrays the location of their points). The last line is ONE
JSON object: the minimum and the median of each, and ``overhead`` = the ratio of the medians
minus 1 (target <= 0.10), ``overhead_min`` of the minima.
"""
from __future__ import annotations

import argparse
import json
import statistics
import time

from fingersim.case import parse_case
from fingersim.engine.fe import run
from fingersim.model.fe.build import build_fe_model


def case(points: int):
    arrays = [] if points == 0 else [{"name": "line", "kind": "line", "x": ["0 mm", "6 mm"], "n": points,
                                      "depth": "1 mm", "quantities": ["U2", "LE22", "S22", "pressure", "mises"]}]
    return parse_case({"engine": "fe", "sensor_arrays": arrays})


def once(points: int) -> tuple[float, float]:
    c = case(points)
    t0 = time.perf_counter()
    model = build_fe_model(c)
    build = time.perf_counter() - t0
    out = run(model, c.procedure, c.frame_times())
    return out.wall_time, build


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--points", type=int, default=100)
    args = ap.parse_args()
    once(0), once(args.points)  # compile / load the kernels
    runs = {"none": [], "arrays": []}
    for k in range(args.repeat):
        for label, n in (("none", 0), ("arrays", args.points)):
            wall, build = once(n)
            runs[label].append({"wall_time": wall, "build": build})
            print(f"{k} {label:6s} wall {wall:.3f} s build {build:.3f} s", flush=True)
    med = {k: statistics.median(r["wall_time"] for r in v) for k, v in runs.items()}
    mins = {k: min(r["wall_time"] for r in v) for k, v in runs.items()}
    build = {k: statistics.median(r["build"] for r in v) for k, v in runs.items()}
    print(json.dumps({"points": args.points, "median_wall_time": med, "min_wall_time": mins, "median_build": build,
                      "overhead": med["arrays"] / med["none"] - 1.0,
                      "overhead_min": mins["arrays"] / mins["none"] - 1.0,
                      "runs": runs}))


if __name__ == "__main__":
    main()

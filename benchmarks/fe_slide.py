r"""Wall time of the FE fingertip's press-hold-slide against a frictional flat, and its ratio to the
frictionless press on the same mesh over the same increments.

Run with the project's interpreter::

    .venv/bin/python benchmarks/fe_slide.py [--dof 13000] [--repeat 3] [--backend auto|splu|pardiso]

The slide: the full fingertip section (3 mm silicone skin, F-bar, Prony), a flat indenter with
mu = 0.8 pressed to 1 N under force control over 0-1 s, held to 2 s, then dragged 5 mm at
10 mm/s under displacement control with the normal force held (2-2.5 s): stick, partial slip
and gross slip. The press: the same mesh, material and normal load with the frictionless
plate, over the same 2.5 s. Both take fixed increments of 0.05 s (CETOL out of the way), so
they solve the same number of increments: 50.

The two run alternately ``--repeat`` times after a small run that compiles (or loads) the
kernels; the figures are the medians, and ``slide_over_press`` is the median of the ratios of
each pair (the machine's load changes slowly against one pair). The last line is ONE JSON object:
``slide_wall_time_13k``, ``press_wall_time_13k`` [s] (the engine's ``wall_time``: the procedure
and its recording), ``slide_over_press`` [-] (target <= 2), the Newton iterations and
factorisations of both, ``n_dof``, ``increments``, ``backend``.
"""
from __future__ import annotations

import argparse
import json
import logging
import statistics
import time

from fingersim.case.io import parse_case
from fingersim.engine.fe import run as run_fe
from fingersim.engine.fe.linear import default_backend
from fingersim.model.fe.build import build_fe_model
from fingersim.model.fe.geometry import geometry_for_dof

DT = 0.05  # [s] the fixed increment of both runs


def cases(dof: int) -> tuple:
    g = geometry_for_dof(dof, skin_thickness="3 mm", n_through=4, section="full")
    geo = {"skin_thickness": "3 mm", "refinement": g.refinement, "n_through": g.n_through, "section": "full",
           "out_of_plane_thickness": "10 mm"}
    mat = {"name": "gls40_silicone", "formulation": "fbar"}
    proc = {"duration": "2.5 s", "initial_increment": f"{DT} s", "max_increment": f"{DT} s", "cetol": 1.0}
    slide = parse_case({
        "engine": "fe", "name": "fingertip_slide", "geometry": geo, "material": mat, "procedure": proc,
        "indenter": {"shape": "flat", "mu": 0.8,
                     "normal": {"control": "force", "time": ["0 s", "1 s", "2.5 s"], "force": ["0 N", "1 N", "1 N"]},
                     "tangential": {"control": "displacement", "time": ["0 s", "2 s", "2.5 s"],
                                    "displacement": ["0 mm", "0 mm", "5 mm"]}}})
    press = parse_case({
        "engine": "fe", "name": "fingertip_press", "geometry": geo, "material": mat, "procedure": proc,
        "plate": {"control": "force", "time": ["0 s", "1 s", "2.5 s"], "force": ["0 N", "1 N", "1 N"]}})
    return slide, press


def one_run(case, backend: str) -> dict:
    model = build_fe_model(case)
    t0 = time.perf_counter()
    out = run_fe(model, case.procedure, [case.procedure.duration], backend=backend)
    info = out.statistics()
    info["outer_time"] = time.perf_counter() - t0
    if out.history.contact is not None:
        c = out.history.contact.scalars
        info["final_RF1_over_RF2"] = float(c["RF1"][-1] / c["normal_force"][-1])
        info["final_stick_ratio"] = float(c["stick_ratio"][-1])
    return info


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--dof", type=int, default=13000)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--backend", default="auto", choices=["auto", "splu", "pardiso"])
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.WARNING)
    backend = default_backend() if args.backend == "auto" else args.backend
    print(f"backend: {backend}")
    for c in cases(800):
        one_run(c, backend)  # compile / load the kernels
    slide, press = cases(args.dof)
    s_runs, p_runs, ratios = [], [], []
    for k in range(max(1, args.repeat)):
        p = one_run(press, backend)
        s = one_run(slide, backend)
        p_runs.append(p)
        s_runs.append(s)
        ratios.append(s["wall_time"] / p["wall_time"])
        print(f"pair {k + 1}: slide {s['wall_time']:6.2f} s ({s['newton_iterations']} Newton, "
              f"{s['factorizations']} factorisations), press {p['wall_time']:6.2f} s ({p['newton_iterations']} "
              f"Newton, {p['factorizations']} factorisations), ratio {ratios[-1]:.2f}")
    s0 = s_runs[0]
    out = {
        "slide_wall_time_13k": statistics.median(r["wall_time"] for r in s_runs),
        "press_wall_time_13k": statistics.median(r["wall_time"] for r in p_runs),
        "slide_over_press": statistics.median(ratios),
        "slide_newton_iterations": s0["newton_iterations"], "slide_factorizations": s0["factorizations"],
        "press_newton_iterations": p_runs[0]["newton_iterations"], "press_factorizations": p_runs[0]["factorizations"],
        "n_dof": s0["n_dof"], "increments": s0["increments"], "press_increments": p_runs[0]["increments"],
        "final_RF1_over_RF2": s0["final_RF1_over_RF2"], "final_stick_ratio": s0["final_stick_ratio"],
        "backend": backend, "repeat": len(ratios),
    }
    print(f"{out['n_dof']} DOF, {out['increments']} increments: slide {out['slide_wall_time_13k']:.2f} s, press "
          f"{out['press_wall_time_13k']:.2f} s (medians), slide/press {out['slide_over_press']:.2f} (target <= 2)")
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

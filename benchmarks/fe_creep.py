r"""Wall time of the FE fingertip's creep-recovery step (the artificial-skin paper's protocol) at about 3k, 13k and 50k DOF.

Run with the project's interpreter::

    .venv/bin/python benchmarks/fe_creep.py [--quick] [--sizes 3000 13000 50000]
        [--materials poly74_45_polyurethane gls40_silicone] [--backend auto|splu|pardiso] [--repeat N]
        [--peer-repeat N | --no-peer]

The protocol of Cabibihan, Abu Basha & Sadasivuni 2016 (ICSR): plate force 0 -> 10 N over 0-1 s, hold to 6 s, release over 6-7 s, free
recovery to 17 s (the case defaults), out-of-plane thickness 10 mm, on the 3 mm uniform-skin
fingertip; the mesh of each size is ``geometry_for_dof(n, skin_thickness="3 mm", n_through=4)``
(its ``refinement`` and ``n_through`` go into the case). Each run goes through
``build_fe_model`` + ``fingersim.engine.fe.run`` as ``fingersim run`` does (histories, sensor output and
frames recorded), with the linear solver ``--backend``: ``auto`` takes ``pardiso`` where
``py-mkl-pardiso`` imports (MKL PARDISO, analysis kept per pattern), else ``splu`` (SuperLU with
the ordering kept per pattern).

Figures per run: the wall time of the step (the engine's ``wall_time``: procedure and
recording, not the mesh build or the JIT), increments, Newton iterations (accepted attempts),
factorisations (all attempts, cutbacks included), and the shares of the wall time spent in
the assembly (internal force + tangent) and in the factorisation + solves. With ``--repeat``
the fastest of the repetitions is kept. A first small run compiles (or loads) the kernels and
is discarded.

The last line is ONE JSON object: ``wall_time_13k`` [s], ``assembly_share`` and
``factorization_share`` [-] (the run on the mesh nearest 13k DOF with the first material),
``backend``, and ``runs`` (every run's figures).

Peer: where ``/usr/bin/python3 -c "import dolfinx"`` works (Debian python3-dolfinx 0.5), the same
discrete problem runs in FEniCSx too (``benchmarks/peers/fe_peer_problem.py``: the CPE6 = P2
variant of the 13k-DOF fingertip, displacement-controlled so that both codes take the same
increments, dolfinx with a penalty plate; see docs/fe.md, "FEniCSx peer"). The two are run
alternately ``--peer-repeat`` times and the JSON gets ``dolfinx_ratio`` = the median dolfinx
time over the median fingersim time (>1: fingersim is faster), ``fingersim_peer_wall_time``,
``dolfinx_wall_time`` [s] and the agreement of the two (``peer_rf2_max_rel_diff``); without
dolfinx these are null.

Targets: the whole protocol in <= 4 s at ~13k DOF (FEniCSx takes ~20 s for a
comparable P2 problem), assembly <= 30 % of it.
"""
from __future__ import annotations

import argparse
import json
import logging
import subprocess
import sys
import time
from pathlib import Path

from fingersim.case.io import parse_case
from fingersim.engine.fe.linear import default_backend
from fingersim.engine.fe import run as run_fe
from fingersim.model.fe.build import build_fe_model
from fingersim.model.fe.geometry import geometry_for_dof

sys.path.insert(0, str(Path(__file__).parent / "peers"))
from fe_peer_problem import run_comparison  # noqa: E402


def available_backend(requested: str) -> str:
    return default_backend() if requested == "auto" else requested


def one_run(dof: int, material: str, backend: str) -> dict:
    g = geometry_for_dof(dof, skin_thickness="3 mm", n_through=4)
    geo = {"skin_thickness": "3 mm", "refinement": g.refinement, "n_through": g.n_through,
           "out_of_plane_thickness": "10 mm"}
    case = parse_case({"engine": "fe", "geometry": geo, "material": {"name": material}})
    model = build_fe_model(case)
    frames = [0.0] + case.frame_times()
    t0 = time.perf_counter()
    out = run_fe(model, case.procedure, frames, backend=backend)
    outer = time.perf_counter() - t0
    history, info = out.history, out.statistics()
    wt = info["wall_time"]
    le = history.sensors["surface"]["LE22"] if "surface" in history.sensors else None
    return {
        "target_dof": dof, "n_dof": info["n_dof"], "material": material, "backend": info["linear_solver"],
        "wall_time": wt, "outer_time": outer, "increments": info["increments"],
        "newton_iterations": info["newton_iterations"], "factorizations": info.get("factorizations"),
        "assembly_share": info["assembly_time"] / wt, "factorization_share": info["factor_time"] / wt,
        "plate_U2_min": float(history.plate_U2.min()),
        "surface_LE22_at_6s": (float(le[abs(history.t - 6.0).argmin()]) if le is not None else None),
    }


def dolfinx_version() -> str | None:
    """The version of dolfinx under /usr/bin/python3, or None (absent, or no such interpreter)."""
    try:
        out = subprocess.run(["/usr/bin/python3", "-c", "import dolfinx; print(dolfinx.__version__)"],
                             capture_output=True, text=True, timeout=60)
    except (OSError, subprocess.TimeoutExpired):
        return None
    return out.stdout.strip() or None if out.returncode == 0 else None


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[3000, 13000, 50000])
    ap.add_argument("--materials", nargs="+", default=["poly74_45_polyurethane", "gls40_silicone"])
    ap.add_argument("--backend", default="auto", choices=["auto", "splu", "pardiso"])
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--quick", action="store_true", help="3k and 13k, the first material only")
    ap.add_argument("--peer-repeat", type=int, default=3, help="alternated fingersim/dolfinx pairs")
    ap.add_argument("--no-peer", action="store_true", help="skip the FEniCSx comparison")
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.WARNING)
    sizes = [3000, 13000] if args.quick else args.sizes
    materials = args.materials[:1] if args.quick else args.materials
    backend = available_backend(args.backend)
    print(f"backend: {backend}")
    one_run(800, materials[0], backend)  # compile / load the kernels
    runs = []
    for dof in sizes:
        for mat in materials:
            best = None
            for _ in range(max(1, args.repeat)):
                r = one_run(dof, mat, backend)
                if best is None or r["wall_time"] < best["wall_time"]:
                    best = r
            runs.append(best)
            print(f"{best['n_dof']:6d} DOF  {mat:24s} wall {best['wall_time']:7.2f} s  "
                  f"increments {best['increments']:3d}  Newton {best['newton_iterations']:4d}  "
                  f"factorisations {best['factorizations']}  assembly {100 * best['assembly_share']:4.1f} %  "
                  f"factorisation {100 * best['factorization_share']:4.1f} %")
    ref = min((r for r in runs if r["material"] == materials[0]), key=lambda r: abs(r["n_dof"] - 13000))
    out = {"wall_time_13k": ref["wall_time"], "assembly_share": ref["assembly_share"],
           "factorization_share": ref["factorization_share"], "n_dof_13k": ref["n_dof"],
           "material_13k": ref["material"], "backend": backend, "dolfinx": dolfinx_version(), "runs": runs}
    peer = {"dolfinx_ratio": None, "fingersim_peer_wall_time": None, "dolfinx_wall_time": None,
            "peer_n_dof": None, "peer_rf2_max_rel_diff": None}
    if out["dolfinx"] is None:
        print("dolfinx: not importable by /usr/bin/python3, FEniCSx comparison skipped")
    elif not args.no_peer:
        cmp_ = run_comparison(target_dof=13000, repeat=max(1, args.peer_repeat), backend=backend)
        peer = {"dolfinx_ratio": cmp_["dolfinx_ratio"], "fingersim_peer_wall_time": cmp_["fingersim_wall_time"],
                "dolfinx_wall_time": cmp_["dolfinx_wall_time"], "peer_n_dof": cmp_["n_dof"],
                "peer_rf2_max_rel_diff": cmp_["rf2_max_rel_diff"]}
        print(f"FEniCSx peer (CPE6/P2, {cmp_['n_dof']} DOF, displacement-controlled, medians of "
              f"{max(1, args.peer_repeat)} alternated pairs): fingersim {cmp_['fingersim_wall_time']:.2f} s, "
              f"dolfinx {cmp_['dolfinx_wall_time']:.2f} s, ratio dolfinx/fingersim {cmp_['dolfinx_ratio']:.2f}; "
              f"RF2 agreement {cmp_['rf2_max_rel_diff']:.1e}")
    out.update(peer)
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())

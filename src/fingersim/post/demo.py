"""`make demo`: the seed studies, their results and figures, and the honest comparison.

Seed 000 claims stick-slip-then-stop at 340 gf and convergence to uniform motion at 280 gf, with
F_T = 6.9 N. Momentum balance forbids both (mu F_N < F_T in both cases). The demo runs the
literal cases, the reading F_T = 4.6 N that reproduces the qualitative picture at 340 gf, and a
spring-driven load that gives uniform sliding, and writes a table that puts them side by side.

Seed 001 (the FE fingertip): the materials x skin thickness study of :mod:`fingersim.post.study`
on the default meshes (about 30-40 s for the six runs at the time of writing), its table beside
the seed's findings, in ``<out>/seed001/``.

The regime map and the study are sweeps (:mod:`fingersim.sweep`); the demo runs both on one local
Dask cluster (one worker process per core), started once.
"""
from __future__ import annotations

from pathlib import Path
from typing import Callable

import numpy as np

from fingersim.results.io import atomic_path, write_json, write_text

SEED000 = [
    ("seed000_340gf", "stick-slip, then stop"),
    ("seed000_280gf", "stick-slip, then uniform motion"),
    ("seed000_reading_4p6N_340gf", "(reading of the 340 gf claim)"),
    ("seed000_reading_4p6N_280gf", "(same reading at 280 gf)"),
    ("seed000_spring_drive_280gf", "(uniform motion through a spring drive)"),
]


def run_demo(out: Path, progress: Callable[[int, int, str], None] | None = None,
             map_points: int = 7, seed001: bool = True, seed001_quick: bool = False, **where) -> list[str]:
    """The demo into ``out``. ``where`` chooses the cluster of the map and the study as for
    :func:`fingersim.sweep.run_sweep` (default: one local cluster for both)."""
    from fingersim.sweep.cluster import local_cluster, local_cores

    if where:
        return _run_demo(out, progress, map_points, seed001, seed001_quick, where)
    executor = local_cluster(local_cores())
    try:
        return _run_demo(out, progress, map_points, seed001, seed001_quick, {"client": executor.client})
    finally:
        executor.close()


def _run_demo(out: Path, progress, map_points: int, seed001: bool, seed001_quick: bool, where: dict) -> list[str]:
    from fingersim.api import run, shipped_case
    from fingersim.errors import SimulationError
    from fingersim.post.regime_map import plot_map, regime_map, write_map_table

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    from fingersim.post.study import STUDIES

    n001 = len(STUDIES["seed001"]) if seed001 else 0
    total = len(SEED000) + 1 + n001
    rows = []
    results = {}
    for i, (name, claim) in enumerate(SEED000):
        if progress:
            progress(i, total, name)
        case = shipped_case(name)
        try:
            res = run(case)
        except SimulationError as err:
            res = err.partial
        res.write(out / name)
        results[name] = res
        s = res.summary
        rows.append({"case": name, "seed_claim": claim, "regime": s["regime"], "r": s["r"],
                     "F_T [N]": s["F_T"], "F_N [N]": s["F_N"],
                     "final_velocity [m/s]": s["final_velocity"],
                     "final_acceleration [m/s^2]": s["final_acceleration"],
                     "theory_acceleration [m/s^2]": s["sliding_acceleration_theory"],
                     "slip_distance [m]": s["slip_distance"], "stick_slip_episodes": s["stick_slip_episodes"]})
    if progress:
        progress(len(SEED000), total, "regime map")
    base = shipped_case("seed000_340gf")
    FN = np.linspace(1.0, 5.0, map_points)  # [N]
    FT = np.linspace(0.5, 9.0, map_points)  # [N]
    # overwrite: the demo's own directories, made again whatever an earlier demo left there
    pts = regime_map(base, FN, FT, out=out / "regime_map", overwrite=True, **where)
    write_map_table(pts, out / "regime_map" / "regime_map.csv")
    plot_map(pts, base.contact.mu, out / "regime_map" / "regime_map.png",
             title="seed 000 lattice: regime over F_N x F_T (mu = 1.5, 1 s)")
    overview(results, out / "seed000_overview.png")
    write_json(out / "seed000_comparison.json", {"rows": rows})
    lines = [f"{'case':30s} {'seed claims':40s} {'fingersim':22s} {'r':>6s} {'a [m/s^2]':>10s}"]
    for r in rows:
        spring = "spring" in r["case"]  # r = F_T/(mu F_N) needs a given F_T; a spring's depends on the motion
        ratio = "   n/a" if spring else f"{r['r']:6.3f}"
        acc = r["final_acceleration [m/s^2]"]
        lines.append(f"{r['case']:30s} {r['seed_claim']:40s} {r['regime']:22s} {ratio} "
                     f"{acc + 0.0 if abs(acc) >= 5e-4 else 0.0:10.3f}")
    text = "\n".join(lines) + "\n"
    write_text(out / "seed000_comparison.txt", text)
    lines = lines + [f"wrote {out}/ (per-case directories, regime_map/, seed000_overview.png)"]
    if seed001:
        lines += [""] + _seed001(out, progress, total, quick=seed001_quick, where=where)
    if progress:
        progress(total, total, "done")
    return lines


def _seed001(out: Path, progress, total: int, quick: bool, where: dict) -> list[str]:
    """The seed 001 study (FE fingertip) in ``out/seed001``: its table and verdicts."""
    from fingersim.post.study import STUDIES, run_study

    done = total - len(STUDIES["seed001"])
    cb = (lambda p: progress(done + p.done, total, p.last or "seed001")) if progress else None
    res = run_study("seed001", out / "seed001", quick=quick, progress=cb, overwrite=True, **where)
    return res.lines + [f"wrote {out}/seed001/ (study.csv, study.png, one directory per run)"]


def overview(results: dict, path: Path) -> Path:
    """Four panels: x(t) of e1..e5 for the literal cases and the reading (seed Fig. 2 style)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = ["seed000_340gf", "seed000_280gf", "seed000_reading_4p6N_340gf", "seed000_spring_drive_280gf"]
    titles = ["literal 340 gf, F_T = 6.9 N", "literal 280 gf, F_T = 6.9 N",
              "reading: 340 gf, F_T = 4.6 N", "280 gf, spring drive 20 mm/s"]
    fig, axes = plt.subplots(2, 2, figsize=(10, 6.4))
    for ax, name, title in zip(axes.flat, names, titles):
        res = results.get(name)
        if res is None:
            ax.set_visible(False)
            continue
        m, tr = res.model, res.trajectory
        X = res.positions()
        for node in m.contact_nodes:
            ax.plot(tr.t, 1e3 * (X[:, node, 0] - X[0, node, 0]), lw=1.1, label=m.node_names[node])
        s = res.summary
        ratio = "" if "spring" in name else f" (r = {s['r']:.2f})"
        ax.set_title(f"{title}\n-> {s['regime'].replace('_', ' ')}{ratio}", fontsize=9)
        ax.set_xlabel("time [s]")
        ax.set_ylabel("x displacement [mm]")
        if name in ("seed000_340gf", "seed000_280gf"):  # metres of sliding: log scale
            ax.set_yscale("symlog", linthresh=1.0)
        ax.grid(alpha=0.3)
    axes.flat[0].legend(ncol=5, fontsize=7)
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=120, format="png")
    plt.close(fig)
    return path

r"""fingersim's FE creep problem against its FEniCSx (dolfinx 0.5) peer: the shared problem, both runs, the comparison.

Run with the project's interpreter (the peer runs under /usr/bin/python3, see
``benchmarks/peers/dolfinx_creep.py``)::

    .venv/bin/python benchmarks/peers/fe_peer_problem.py [--dof 13000] [--repeat 3]
        [--penalty-factor 1e4] [--plate-u2 -0.3166e-3] [--protocol paper|short] [--elastic]

The shared problem
------------------
* Mesh: fingersim's gmsh fingertip, 6-node triangles, ``geometry_for_dof(N,
  skin_thickness="3 mm", element="CPE6", n_through=4)`` through ``parse_case`` + ``build_fe_model`` (so the
  supports, the contact candidates, the plate height and the sensors are fingersim's own:
  base and bone interface held, ``u_x = 0`` on x = 0; sensors ``surface`` and ``above_bone``).
  Out-of-plane thickness 10 mm.
* Material: ``poly74_45_polyurethane`` (Ogden N = 2, nu = 0.475, Prony 3 terms, long-term
  moduli -> the instantaneous constants ``Prony.instantaneous``), ``formulation = "standard"``
  (CPE6, 3-point rule). ``--elastic``: the instantaneous Ogden alone.
* Plate: displacement-controlled, U2 = 0 -> ``plate_u2`` over 0-1 s, hold to 6 s, back to 0
  over 6-7 s, rest to 17 s (``--protocol short``: 0-0.5-1.5-2-3 s, for the test).
  ``DEFAULT_PLATE_U2`` = -0.3166 mm is fingersim's plate U2 at t = 1 s of the force-controlled
  published case (10 N) on this mesh at 13k DOF (9.99999 N; 2.5k DOF: -0.31652 mm), so the peak
  force is the published 10 N.
* Increments: fingersim runs first (adaptive, CETOL); the peer steps exactly its accepted
  increment times (``FEHistory.t``).

Timing: fingersim's ``wall_time`` is the engine's clock (the procedure and its recording,
as ``benchmarks/fe_creep.py``), after a warm-up run that loads the numba kernels; the peer's
is its time loop (Newton, history updates, output), its JIT/cache load reported apart as
``compile_time``. With ``--repeat`` the runs alternate fingersim, dolfinx, fingersim, ... and
the medians are quoted (a shared 2-core machine). fingersim assembles with numba threads;
the peer runs one MPI process (PETSc / MUMPS serial).

The last line printed is ONE JSON object: ``fingersim_wall_time``, ``dolfinx_wall_time``,
``dolfinx_ratio`` (dolfinx / fingersim), ``dolfinx_compile_time``, ``n_dof``, ``increments``,
Newton iterations of both, ``rf2_max_rel_diff`` (max over the increments of |dRF2| / max|RF2|),
``le22_max_abs_diff`` / ``le22_max_rel_diff`` and ``u2_max_rel_diff`` per sensor,
``max_penetration`` [m], and the per-run figures.

Lead's entry point: :func:`run_comparison`.
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from fingersim.case.io import parse_case
from fingersim.engine.fe.assembly import Assembler
from fingersim.engine.fe.output import FEOutput
from fingersim.engine.fe import run as run_fe
from fingersim.materials.viscoelastic import Prony, prony_weights
from fingersim.model.fe.build import build_fe_model, build_material
from fingersim.model.fe.geometry import element_areas, geometry_for_dof

SYSTEM_PYTHON = "/usr/bin/python3"
PEER = Path(__file__).resolve().parent / "dolfinx_creep.py"
DEFAULT_PLATE_U2 = -0.3166e-3  # [m] fingersim's U2 at t = 1 s under the published 10 N (13k DOF, CPE6)
DEFAULT_PENALTY_FACTOR = 1e4  # [-] k = factor * E0 * t; see the test for the penetration it gives
PROTOCOLS = {
    "paper": (["0 s", "1 s", "6 s", "7 s", "17 s"], [0.0, 1.0, 1.0, 0.0, 0.0], ["1 s", "6 s", "7 s", "8 s", "17 s"]),
    "short": (["0 s", "0.5 s", "1.5 s", "2 s", "3 s"], [0.0, 1.0, 1.0, 0.0, 0.0], ["0.5 s", "1.5 s", "2 s", "3 s"]),
}
MATERIAL = "poly74_45_polyurethane"


# ---------------------------------------------------------------------------------------------
# the problem, from fingersim
# ---------------------------------------------------------------------------------------------

def build_case(target_dof: int = 13000, plate_u2: float = DEFAULT_PLATE_U2, protocol: str = "paper",
               material: str = MATERIAL, control: str = "displacement"):
    """The FE case (CPE6, standard formulation, displacement-controlled plate) of the comparison."""
    g = geometry_for_dof(target_dof, skin_thickness="3 mm", element="CPE6", n_through=4)
    geo = {"skin_thickness": "3 mm", "refinement": g.refinement, "n_through": g.n_through,
           "out_of_plane_thickness": "10 mm", "element": "CPE6"}
    times, shape, frames = PROTOCOLS[protocol]
    plate = {"control": control, "time": times}
    if control == "displacement":
        plate["displacement"] = [f"{plate_u2 * s!r} m" for s in shape]
    else:
        plate["force"] = [f"{10.0 * s!r} N" for s in shape]
    return parse_case({"engine": "fe", "geometry": geo,
                       "material": {"name": material, "formulation": "standard"}, "plate": plate,
                       "procedure": {"duration": times[-1]}, "output": {"frames": frames}})


def build_model(case, elastic: bool = False):
    """fingersim's FEModel of the case (``elastic``: the instantaneous Ogden of the material alone)."""
    mat = build_material(case)
    if elastic:
        mat = getattr(mat, "instantaneous", mat)
    return build_fe_model(case, material=mat)


def run_fingersim(case, model, backend: str = "auto") -> FEOutput:
    """fingersim's run of the case (``wall_time``: the engine's, not the mesh build)."""
    return run_fe(model, case.procedure, [0.0] + list(case.output.frames), backend=backend)


def write_problem(path, case, model, increment_times, penalty_factor: float = DEFAULT_PENALTY_FACTOR,
                  check_u=None, check_w_iso=None) -> Path:
    """The problem file the peer reads (npz, SI units, fingersim's node numbering)."""
    mat = model.material
    viscous = isinstance(mat, Prony)
    inst = mat.instantaneous if viscous else mat
    if len(inst.D) != 1:
        raise ValueError("the peer writes U_vol = (J - 1)^2 / D1 only")
    if viscous and any(k != 0.0 for k in mat.k):
        raise ValueError("the peer has no volumetric Prony terms (k_i = 0 only)")
    if model.formulation != "standard" or model.mesh.kind != "CPE6":
        raise ValueError("the peer is the CPE6 'standard' element")
    if model.control != "displacement":
        raise ValueError("the peer's plate is displacement-controlled")
    names = list(model.sensors)
    arrays = dict(
        nodes=model.mesh.nodes, elements=model.mesh.elements, fixed=model.fixed, surface=model.surface,
        h0=model.h0, thickness=model.thickness, amp_time=model.amp_time, amp_value=model.amp_value,
        mu=np.array(inst.mu), alpha=np.array(inst.alpha), D1=inst.D[0], viscous=int(viscous),
        g=np.array(mat.g if viscous else []), tau=np.array(mat.tau if viscous else []),
        increment_times=np.asarray(increment_times, dtype=float), penalty_factor=float(penalty_factor),
        tolerance=case.procedure.tolerance * 1.0,  # [N]: fingersim's force scale is 1 N under displacement control
        max_iterations=case.procedure.max_iterations,
        sensor_names=np.array(names), sensor_nodes=np.array([model.sensors[n] for n in names], dtype=np.int64),
    )
    if check_u is not None:
        arrays["check_u"] = np.asarray(check_u, dtype=float)
        arrays["check_w_iso"] = np.asarray(check_w_iso, dtype=float)
    path = Path(path)
    np.savez(path, **arrays)
    return path


def dolfinx_available() -> str | None:
    """None if /usr/bin/python3 imports dolfinx, else why not."""
    if not Path(SYSTEM_PYTHON).exists():
        return f"{SYSTEM_PYTHON} does not exist"
    try:
        out = subprocess.run([SYSTEM_PYTHON, "-c", "import dolfinx"], capture_output=True, text=True, timeout=120)
    except (OSError, subprocess.TimeoutExpired) as err:
        return f"{SYSTEM_PYTHON} -c 'import dolfinx' could not run: {err}"
    if out.returncode != 0:
        last = (out.stderr.strip().splitlines() or ["(no message)"])[-1]
        return f"{SYSTEM_PYTHON} cannot import dolfinx ({last}); install the Debian package python3-dolfinx"
    return None


def run_peer(problem: Path, out: Path, penalty_factor: float | None = None, predictor: str = "rate",
             cache_dir: str | None = None, timeout: float = 1800) -> dict:
    """Run the dolfinx peer on a problem file; its JSON as a dict."""
    cmd = [SYSTEM_PYTHON, str(PEER), str(problem), str(out), "--predictor", predictor]
    if penalty_factor is not None:
        cmd += ["--penalty-factor", repr(float(penalty_factor))]
    if cache_dir is not None:
        cmd += ["--cache-dir", str(cache_dir)]
    env = dict(os.environ)
    env.pop("PYTHONPATH", None)  # the venv's path must not leak into the system interpreter
    env.pop("VIRTUAL_ENV", None)
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, env=env)
    if proc.returncode not in (0, 3) or not Path(out).exists():
        raise RuntimeError(f"the dolfinx peer failed (exit {proc.returncode}):\n{proc.stdout}\n{proc.stderr}")
    with open(out) as fh:
        return json.load(fh)


# ---------------------------------------------------------------------------------------------
# the comparison
# ---------------------------------------------------------------------------------------------

def compare(history, peer: dict) -> dict:
    """Agreement of the two histories, increment by increment (same times)."""
    t_fs = np.asarray(history.t)
    t_dx = np.asarray(peer["t"])
    if len(t_fs) != len(t_dx) or np.abs(t_fs - t_dx).max() > 1e-12:
        raise ValueError("the two runs do not share their increment times")
    rf_fs = np.asarray(history.plate_RF2)
    rf_dx = np.asarray(peer["RF2"])
    out = {
        "rf2_max_rel_diff": float(np.abs(rf_fs - rf_dx).max() / np.abs(rf_fs).max()),
        "rf2_max_abs_diff": float(np.abs(rf_fs - rf_dx).max()),
        "rf2_peak_fingersim": float(rf_fs.max()), "rf2_peak_dolfinx": float(rf_dx.max()),
        "plate_u2_max_abs_diff": float(np.abs(np.asarray(history.plate_U2) - np.asarray(peer["plate_U2"])).max()),
        "max_penetration": float(max(peer["max_penetration"])),
        "contact_half_width_max_abs_diff": float(np.abs(np.asarray(history.contact_half_width)
                                                        - np.asarray(peer["contact_half_width"])).max()),
        "sensors": {},
    }
    le_abs, le_rel, u_rel = {}, {}, {}
    for name, s in history.sensors.items():
        p = peer["sensors"][name]
        le_f, le_d = np.asarray(s["LE22"]), np.asarray(p["LE22"])
        u_f, u_d = np.asarray(s["U2"]), np.asarray(p["U2"])
        le_abs[name] = float(np.abs(le_f - le_d).max())
        le_rel[name] = le_abs[name] / float(np.abs(le_f).max())
        u_rel[name] = float(np.abs(u_f - u_d).max() / np.abs(u_f).max())
        out["sensors"][name] = {"LE22_max_abs_diff": le_abs[name], "LE22_max_rel_diff": le_rel[name],
                                "U2_max_abs_diff": float(np.abs(u_f - u_d).max()), "U2_max_rel_diff": u_rel[name],
                                "LE22_peak": float(np.abs(le_f).max()), "U2_peak": float(np.abs(u_f).max())}
    out["le22_max_abs_diff"] = le_abs
    out["le22_max_rel_diff"] = le_rel
    out["u2_max_rel_diff"] = u_rel
    return out


def geometry_checks(model, peer: dict) -> dict:
    """The peer's mesh against fingersim's: area (the P2 cells and their node permutation), the
    node map (dof coordinates vs nodes) and the quadrature element's points."""
    area = float(element_areas(model.mesh).sum())
    return {"area_rel_diff": abs(peer["area"] - area) / area, "node_map_error": peer["node_map_error"],
            "quadrature_check": peer["quadrature_check"]}


def internal_force_check(model, frames, dt: float = 0.2) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Displacements, w_iso and fingersim's internal forces for the constitutive cross-check.

    Two fields: the frame with the largest deformation and twice it, each with the instantaneous
    elastic law (w_iso = 1) and, for a Prony material, with the viscous split of a first
    increment dt from rest (zero history: S = S0vol + w_iso S0iso, w_iso = 1 - sum g_i a_i).
    """
    mesh, mat = model.mesh, model.material
    fr = max(frames, key=lambda f: float(np.abs(f.u).max()))
    us = [fr.u.ravel().copy(), 2.0 * fr.u.ravel()]
    inst = mat.instantaneous if isinstance(mat, Prony) else mat
    asm_e = Assembler(mesh, inst, thickness=model.thickness, formulation="standard")
    U, W, F = [], [], []
    for u in us:
        U.append(u)
        W.append(1.0)
        F.append(asm_e.assemble(u, tangent=False).f_int.copy())
    if isinstance(mat, Prony):
        asm_v = Assembler(mesh, mat, thickness=model.thickness, formulation="standard")
        w = 1.0 - sum(g * prony_weights(dt / tau)[1] for g, tau in zip(mat.g, mat.tau))
        for u in us:
            U.append(u)
            W.append(w)
            F.append(asm_v.assemble(u, dt=dt, state_old=asm_v.new_state(), state_new=asm_v.new_state(),
                                    tangent=False).f_int.copy())
    return np.array(U), np.array(W), np.array(F)


def _warmup():
    """Load (or compile) fingersim's numba kernels on a tiny CPE6 model, once per process."""
    if getattr(_warmup, "done", False):
        return
    case = build_case(800, protocol="short")
    run_fingersim(case, build_model(case))
    _warmup.done = True


def run_comparison(target_dof: int = 13000, repeat: int = 1, plate_u2: float = DEFAULT_PLATE_U2,
                   penalty_factor: float = DEFAULT_PENALTY_FACTOR, protocol: str = "paper",
                   elastic: bool = False, predictor: str = "rate", backend: str = "auto",
                   check_internal_force: bool = False, workdir: str | None = None,
                   cache_dir: str | None = None, verbose: bool = False, histories: bool = False) -> dict:
    """Build the shared problem, run fingersim and the dolfinx peer (``repeat`` times, alternating)
    and compare them. Returns a dict with ``fingersim_wall_time``, ``dolfinx_wall_time`` (medians
    [s]), ``dolfinx_ratio`` (dolfinx / fingersim), ``dolfinx_compile_time`` [s], ``n_dof``,
    ``increments``, the agreement figures of :func:`compare` (of the first run pair: the runs are
    deterministic) and ``runs`` (every run's figures); ``histories=True`` adds ``histories``
    (both codes' per-increment histories). Raises RuntimeError if dolfinx is absent (test with
    :func:`dolfinx_available` first).
    """
    why = dolfinx_available()
    if why is not None:
        raise RuntimeError(why)
    _warmup()
    case = build_case(target_dof, plate_u2=plate_u2, protocol=protocol)
    model = build_model(case, elastic=elastic)
    tmp = tempfile.TemporaryDirectory(prefix="fe_peer_") if workdir is None else None
    wd = Path(workdir if workdir is not None else tmp.name)
    wd.mkdir(parents=True, exist_ok=True)
    runs_fs, runs_dx = [], []
    agreement = None
    problem = None
    try:
        for k in range(max(1, int(repeat))):
            out = run_fingersim(case, model, backend=backend)
            history, frames, info = out.history, out.frames, out.statistics()
            runs_fs.append({k_: info[k_] for k_ in ("wall_time", "increments", "newton_iterations",
                                                   "factorizations", "assembly_time", "factor_time")})
            if verbose:
                print(f"fingersim  run {k}: {info['n_dof']} DOF, wall {info['wall_time']:.2f} s, "
                      f"{info['increments']} increments, {info['newton_iterations']} Newton", flush=True)
            if problem is None:
                chk = internal_force_check(model, frames) if check_internal_force else (None, None, None)
                problem = write_problem(wd / "problem.npz", case, model, history.t, penalty_factor,
                                        check_u=chk[0], check_w_iso=chk[1])
                first_history, chk_f = history, chk[2]
            elif not np.array_equal(history.t, first_history.t):
                raise RuntimeError("fingersim's increments changed between repetitions")
            peer = run_peer(problem, wd / f"peer_{k}.json", predictor=predictor, cache_dir=cache_dir)
            runs_dx.append({k_: peer[k_] for k_ in ("wall_time", "compile_time", "setup_time", "import_time",
                                                   "newton_iterations_total", "increments", "time_split")})
            if verbose:
                print(f"dolfinx    run {k}: wall {peer['wall_time']:.2f} s, compile {peer['compile_time']:.2f} s, "
                      f"{peer['newton_iterations_total']} Newton, failures {len(peer['failures'])}", flush=True)
            if agreement is None:
                agreement = compare(first_history, peer)
                agreement["dolfinx_failures"] = peer["failures"]
                agreement["dolfinx_linear_solver"] = peer["linear_solver"]
                agreement["penalty"] = peer["penalty"]
                agreement.update(geometry_checks(model, peer))
                if chk_f is not None:
                    fd = np.asarray(peer["f_int_check"])
                    agreement["f_int_max_rel_diff"] = float(np.max(np.abs(fd - chk_f).max(axis=1)
                                                                   / np.abs(chk_f).max(axis=1)))
                first_peer = peer
    finally:
        if tmp is not None:
            tmp.cleanup()
    fs = statistics.median(r["wall_time"] for r in runs_fs)
    dx = statistics.median(r["wall_time"] for r in runs_dx)
    out = {
        "fingersim_wall_time": fs, "dolfinx_wall_time": dx, "dolfinx_ratio": dx / fs,
        "dolfinx_compile_time": statistics.median(r["compile_time"] for r in runs_dx),
        "dolfinx_compile_time_first": runs_dx[0]["compile_time"],
        "n_dof": int(model.mesh.n_dof), "n_elem": int(model.mesh.n_elem), "increments": runs_fs[0]["increments"],
        "fingersim_newton_iterations": runs_fs[0]["newton_iterations"],
        "dolfinx_newton_iterations": runs_dx[0]["newton_iterations_total"],
        "plate_u2": plate_u2, "protocol": protocol, "elastic": elastic, "predictor": predictor,
        "penalty_factor": penalty_factor, "repeat": len(runs_fs), "backend": backend,
        **agreement,
        "runs": {"fingersim": runs_fs, "dolfinx": runs_dx},
    }
    if histories:
        out["histories"] = {"fingersim": _history_dict(first_history), "dolfinx": first_peer}
    return out


def _history_dict(h) -> dict:
    return {"t": h.t.tolist(), "RF2": h.plate_RF2.tolist(), "plate_U2": h.plate_U2.tolist(),
            "newton_iterations": h.newton_iterations.tolist(), "cutbacks": h.cutbacks.tolist(),
            "contact_half_width": h.contact_half_width.tolist(),
            "sensors": {n: {k: np.asarray(v).tolist() for k, v in s.items()} for n, s in h.sensors.items()}}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--dof", type=int, default=13000)
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--plate-u2", type=float, default=DEFAULT_PLATE_U2, help="[m], negative = down")
    ap.add_argument("--penalty-factor", type=float, default=DEFAULT_PENALTY_FACTOR)
    ap.add_argument("--protocol", choices=sorted(PROTOCOLS), default="paper")
    ap.add_argument("--elastic", action="store_true", help="the instantaneous Ogden alone (no Prony)")
    ap.add_argument("--predictor", choices=["rate", "none"], default="rate")
    ap.add_argument("--check-internal-force", action="store_true")
    ap.add_argument("--cache-dir", default=None, help="the peer's JIT cache (a fresh directory = cold compile)")
    ap.add_argument("--workdir", default=None, help="keep the problem and peer files here")
    ap.add_argument("--histories", default=None, help="write both histories to this JSON file")
    args = ap.parse_args(argv)
    why = dolfinx_available()
    if why is not None:
        print(f"dolfinx peer skipped: {why}")
        print(json.dumps({"dolfinx": None, "reason": why}))
        return 0
    t0 = time.perf_counter()
    out = run_comparison(args.dof, repeat=args.repeat, plate_u2=args.plate_u2, penalty_factor=args.penalty_factor,
                         protocol=args.protocol, elastic=args.elastic, predictor=args.predictor,
                         check_internal_force=args.check_internal_force, workdir=args.workdir,
                         cache_dir=args.cache_dir, verbose=True, histories=bool(args.histories))
    hist = out.pop("histories", None)
    if args.histories:
        with open(args.histories, "w") as fh:
            json.dump(hist, fh)
    print(f"{out['n_dof']} DOF, {out['increments']} increments: fingersim {out['fingersim_wall_time']:.2f} s "
          f"({out['fingersim_newton_iterations']} Newton), dolfinx {out['dolfinx_wall_time']:.2f} s "
          f"({out['dolfinx_newton_iterations']} Newton; compile {out['dolfinx_compile_time']:.2f} s), "
          f"ratio {out['dolfinx_ratio']:.2f} (medians of {out['repeat']})")
    print(f"RF2 max rel diff {out['rf2_max_rel_diff']:.3g} (peak {out['rf2_peak_fingersim']:.4g} N), "
          f"max penetration {out['max_penetration']:.3g} m, "
          + ", ".join(f"{n}: LE22 {v['LE22_max_abs_diff']:.3g} abs / {v['LE22_max_rel_diff']:.3g} rel, "
                      f"U2 {v['U2_max_rel_diff']:.3g} rel" for n, v in out["sensors"].items()))
    if "f_int_max_rel_diff" in out:
        print(f"internal force identity: max rel diff {out['f_int_max_rel_diff']:.3g}")
    print(f"(total {time.perf_counter() - t0:.1f} s)")
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())

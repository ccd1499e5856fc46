"""Write a synthetic motion-capture recording of the shipped lumped finger, and its fit file, to
try `fingersim fit lumped` on.

The recording: the shipped case ``slide_reading_4p6N_340gf`` (k_T = 31900 N/m, mu = 1.5) run for
0.1 s; markers on e1, e3, e5 and the bone s3, sampled at 1 kHz from 20 ms before the load,
in a camera frame shifted by (100, -50) mm, with 5 um of Gaussian noise (seed 0)::

    python examples/fit/make_markers.py results/markers
    fingersim fit lumped slide_reading_4p6N_340gf results/markers/markers.csv \\
        --vary k_T,mu --fit-file results/markers/fit.toml --out results/markers/fit

(the fit starts from the case's own values; edit the case's k_T and mu to start elsewhere).
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

import fingersim as fs

CASE = "slide_reading_4p6N_340gf"
MARKERS = {"m1": "e1", "m3": "e3", "m5": "e5", "bone": "s3"}
FRAME = (0.100, -0.050)  # [m] camera origin in the case frame
NOISE = 5e-6  # [m]
LEAD = 0.020  # [s] recording before the load


def write(out: Path, duration: float = 0.1, seed: int = 0) -> tuple[Path, Path]:
    out.mkdir(parents=True, exist_ok=True)
    case = fs.shipped_case(CASE)
    case = case.model_copy(update={"integrator": case.integrator.model_copy(update={"duration": duration}),
                                   "output": case.output.model_copy(update={"every": 1})})
    res = fs.run(case, check_stability=False)
    X = res.positions()  # (n_rec, n_node, 2) [m]
    names = list(res.model.node_names)
    t_model = np.arange(-int(round(LEAD * 1e3)), int(round(duration * 1e3)) + 1) * 1e-3
    rng = np.random.default_rng(seed)
    cols = {"time [ms]": 1e3 * (t_model + LEAD)}
    for marker, node in MARKERS.items():
        for ax, name in ((0, "x"), (1, "y")):
            x = np.interp(t_model, res.trajectory.t, X[:, names.index(node), ax])  # at rest before t = 0
            cols[f"{name}_{marker} [mm]"] = 1e3 * (x - FRAME[ax] + NOISE * rng.standard_normal(x.size))
    csv = out / "markers.csv"
    lines = [",".join(cols)] + [",".join(f"{v:.6f}" for v in row) for row in zip(*cols.values())]
    csv.write_text("\n".join(lines) + "\n")
    fit = out / "fit.toml"
    fit.write_text(
        "# synthetic recording of examples/fit/make_markers.py\n"
        "[time]\n"
        f'offset = "{LEAD * 1e3:g} ms"   # the load starts {LEAD * 1e3:g} ms into the recording\n'
        'before = "rest"     # before it the finger is at rest in its reference state\n'
        "[markers]\n" + "".join(f'{m} = "{n}"\n' for m, n in MARKERS.items()) +
        "[positions]\n"
        'reference = "offset"   # the camera frame is shifted by an unknown constant\n'
        "[bounds]\n"
        'k_T = ["10 kN/m", "100 kN/m"]\n'
        "mu = [0.5, 3.0]\n")
    return csv, fit


if __name__ == "__main__":
    target = Path(sys.argv[1] if len(sys.argv) > 1 else "results/markers")
    for p in write(target):
        print(f"wrote {p}")

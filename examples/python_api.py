"""The Python API in a few lines: a shipped case, values changed by their dotted path (validated as
a case file would be), runs, their run directories.

    python examples/python_api.py [OUT]          # default OUT: results/python_api

Three friction coefficients on the lumped finger pressed with 340 gf and pulled with 4.6 N:
r = F_T / (mu F_N) decides whether it stops or slides (r > 1 slides: momentum balance).
"""
from __future__ import annotations

import sys
from pathlib import Path

import fingersim as fs

out = Path(sys.argv[1] if len(sys.argv) > 1 else "results/python_api")
case = fs.shipped_case("slide_reading_4p6N_340gf")
for mu in (1.0, 1.5, 2.0):
    c = case.replace({"contact.mu": mu, "integrator.duration": "0.3 s", "name": f"reading_mu{mu:g}"})
    res = fs.run(c)
    s = res.summary
    print(f"mu = {mu:g}: r = {s['r']:.3f}, {s['regime']}, slid {1e3 * s['slip_distance']:.3g} mm")
    fs.write(res, out / c.name, figures=False)
print(f"wrote {out}/")

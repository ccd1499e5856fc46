"""An FE fingertip under a protocol of your own: the output frames and the recovery reference
follow the case's load table, not the 17 s creep protocol of the artificial-skin paper
(Cabibihan, Abu Basha & Sadasivuni 2016, ICSR).

    python examples/fe_own_protocol.py [OUT]     # default OUT: results/fe_own_protocol

A 3 mm silicone skin pressed with 5 N (ramped over 0.5 s), held 3 s, released over 0.5 s, and left
to recover for 4 s, on a coarse mesh (a few seconds).
"""
from __future__ import annotations

import sys
from pathlib import Path

import fingersim as fs

out = Path(sys.argv[1] if len(sys.argv) > 1 else "results/fe_own_protocol")
case = fs.shipped_case("skin_recovery_gls40_silicone_3mm").replace({
    "name": "silicone_5N_3s",
    "geometry.refinement": 0.5,
    "plate.time": ["0 s", "0.5 s", "3.5 s", "4 s", "8 s"],
    "plate.force": ["0 N", "5 N", "5 N", "0 N", "0 N"],
    "procedure.duration": "8 s",
})
print(f"frames at {case.frame_times()} s; release at {case.release_time()} s")
res = fs.run(case)
for reading, rec in res.summary["sensors"]["surface"]["recovery"].items():
    t = rec["recovery_time"]
    print(f"recovery time, reference LE22 at {rec['t_ref']:g} s: "
          + ("not recovered within the run" if t is None else f"{t:.3g} s"))
fs.write(res, out)
print(f"wrote {out}/")

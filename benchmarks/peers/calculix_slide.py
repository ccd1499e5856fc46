"""fingersim against CalculiX on the frictional slide of ``tests/peer/test_calculix_slide.py``:
the RF1, RF2 of both at every output time, their relative differences and the wall times.

    .venv/bin/python benchmarks/peers/calculix_slide.py [--threads N]

Needs ``ccx`` on PATH (Debian calculix-ccx); fingersim itself never uses it.
"""
from __future__ import annotations

import argparse
import importlib.util
import sys
import tempfile
from pathlib import Path


ROOT = Path(__file__).resolve().parents[2]
_TEST = ROOT / "tests" / "peer" / "test_calculix_slide.py"
_spec = importlib.util.spec_from_file_location("test_calculix_slide", _TEST)
peer = importlib.util.module_from_spec(_spec)
sys.modules.setdefault("test_calculix_slide", peer)
_spec.loader.exec_module(peer)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--threads", type=int, default=1, help="OpenMP threads of ccx")
    args = ap.parse_args()
    if peer.deck.ccx_path() is None:
        sys.exit("ccx is not on PATH")
    with tempfile.TemporaryDirectory() as tmp:
        r = peer.run_both(Path(tmp), ccx_threads=args.threads)
    fs = r["fs"]
    print(f"{'t [s]':>6} {'U1 [mm]':>8} {'state':>7} {'RF1 fs':>9} {'RF1 ccx':>9} {'d1 %':>6} "
          f"{'RF2 fs':>9} {'RF2 ccx':>9} {'d2 %':>6}")
    for i, t in enumerate(r["t"]):
        state = "press" if t <= 1.0 else ("partial" if fs["n_stuck"][i] else "gross")
        d1 = (r["RF1"][i] - fs["RF1"][i]) / abs(fs["RF1"][i]) * 100 if t > 1.0 else float("nan")
        d2 = (r["RF2"][i] - fs["RF2"][i]) / abs(fs["RF2"][i]) * 100
        print(f"{t:6.3f} {fs['U1'][i] * 1e3:8.4f} {state:>7} {fs['RF1'][i]:9.5f} {r['RF1'][i]:9.5f} {d1:6.2f} "
              f"{fs['RF2'][i]:9.5f} {r['RF2'][i]:9.5f} {d2:6.2f}")
    print(f"wall time: fingersim {r['fs_time']:.1f} s, ccx {r['ccx_time']:.1f} s ({args.threads} thread(s))")


if __name__ == "__main__":
    main()

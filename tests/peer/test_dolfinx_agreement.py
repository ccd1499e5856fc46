r"""fingersim's FE creep problem against its FEniCSx (dolfinx 0.5) peer (``benchmarks/peers``).

Both codes solve the same discrete problem (``benchmarks/peers/dolfinx_creep.py``): the 3 mm
fingertip on fingersim's CPE6 mesh (P2 displacement on the P2 geometry, the 3-point rule,
``formulation = "standard"``), the polyurethane's Ogden + Prony law in Simo's Lagrangian form
with fingersim's linear-in-time recursion, the same supports, a displacement-controlled rigid
plate and the same increments (the peer steps fingersim's accepted increment times). The one
difference is the contact: fingersim holds its active nodes exactly on the plate, the peer
pushes penetrating nodes back with a nodal penalty ``k`` [N/m], so they sit ``p_i = lambda_i /
k`` above the plate's height.

Tolerance. The penalty solution is the exact-constraint solution for a plate lowered by the
penetrations, ``p_i`` instead of 0 at each contact node. To first order, every output then moves
by ``(d output / d |d|) p``; with ``m = dln(out)/dln|d|`` of order 1 (RF2 grows like |d|^m with
m ~ 1.1-1.5 while the contact spreads; the strains and U2 roughly linearly), the relative error is
``~ m p_max / |d|``. The test allows ``C_PEN p_max / |d| + FLOOR``, ``C_PEN = 2`` (measured
0.5-0.95 on this mesh for RF2, LE22 and U2 at both sensors, the same at 13k DOF), ``FLOOR =
1e-7`` (Newton's 1e-8 N on a 10 N force and the round-off of the eigenvalue forms: the measured
differences keep falling like 1/k down to 6e-8 at k x 100). So the test checks two things: the
two codes agree to that first-order bound at two penalties, and the difference falls by about
the penalty ratio (x10 penalty: <= 0.2 x the difference; measured 0.100): a constitutive,
quadrature, boundary-condition or increment mismatch would leave a floor that does not shrink.

Also: the internal force of the two assemblies at the same displacement fields (the largest
frame and twice it; instantaneous elastic law, and the viscous split of a first increment)
agrees to 1e-10 relative (measured 6e-13): the constitutive updates are the same to round-off.
The elastic-only run (the instantaneous Ogden, no Prony) agrees to the same penalty bound.

Skipped when ``/usr/bin/python3 -c "import dolfinx"`` fails (CI has no dolfinx). Runtime about
9-10 s on the shared 2-core machine (two fingersim runs on 2.5k DOF with the short protocol
0-0.5-1.5-2-3 s, three peer runs of ~2 s each, imports included).
"""
from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
_spec = importlib.util.spec_from_file_location("fe_peer_problem", ROOT / "benchmarks" / "peers" / "fe_peer_problem.py")
fpp = importlib.util.module_from_spec(_spec)
sys.modules.setdefault("fe_peer_problem", fpp)
_spec.loader.exec_module(fpp)

TARGET_DOF = 2500
PROTOCOL = "short"
PENALTIES = (1e3, 1e4)  # penalty factors (k = factor x E0 x t): penetrations ~2e-8 and ~2e-9 m
C_PEN = 2.0
FLOOR = 1e-7
TIGHTENING = 0.2  # the difference at x10 penalty must be below this fraction of the difference at x1


@pytest.fixture(scope="module")
def dolfinx():
    why = fpp.dolfinx_available()
    if why is not None:
        pytest.skip(why)


def _run(tmp_path_factory, elastic: bool, penalties, check_internal_force: bool):
    case = fpp.build_case(TARGET_DOF, protocol=PROTOCOL)
    model = fpp.build_model(case, elastic=elastic)
    out = fpp.run_fingersim(case, model)
    history, frames = out.history, out.frames
    wd = tmp_path_factory.mktemp("dolfinx_elastic" if elastic else "dolfinx")
    chk = fpp.internal_force_check(model, frames) if check_internal_force else (None, None, None)
    problem = fpp.write_problem(wd / "problem.npz", case, model, history.t, penalties[0],
                                check_u=chk[0], check_w_iso=chk[1])
    peers = {k: fpp.run_peer(problem, wd / f"peer_{k:g}.json", penalty_factor=k) for k in penalties}
    return {"case": case, "model": model, "history": history, "output": out, "peers": peers, "f_check": chk[2]}


@pytest.fixture(scope="module")
def viscous(dolfinx, tmp_path_factory):
    return _run(tmp_path_factory, elastic=False, penalties=PENALTIES, check_internal_force=True)


@pytest.fixture(scope="module")
def elastic(dolfinx, tmp_path_factory):
    return _run(tmp_path_factory, elastic=True, penalties=PENALTIES[1:], check_internal_force=False)


def _errors(run, k):
    c = fpp.compare(run["history"], run["peers"][k])
    errs = {"RF2": c["rf2_max_rel_diff"]}
    for name, s in c["sensors"].items():
        errs[f"{name} LE22"] = s["LE22_max_rel_diff"]
        errs[f"{name} U2"] = s["U2_max_rel_diff"]
    return c, errs


def _bound(c, run):
    return C_PEN * c["max_penetration"] / abs(run["case"].plate.displacement[1]) + FLOOR


def test_same_mesh_increments_and_converged(viscous):
    h = viscous["history"]
    for k, peer in viscous["peers"].items():
        assert peer["failures"] == [], f"penalty {k:g}: Newton did not converge at {peer['failures']}"
        assert np.array_equal(np.asarray(peer["t"]), h.t)
        geo = fpp.geometry_checks(viscous["model"], peer)
        assert geo["area_rel_diff"] < 1e-12  # the P2 cells, permuted from gmsh order, are fingersim's
        assert geo["node_map_error"] < 1e-15
        assert geo["quadrature_check"] < 1e-12
    # the comparison is not vacuous: the seed's ~10 N and strains of several %
    assert h.plate_RF2.max() > 9.0
    assert np.abs(h.sensors["surface"]["LE22"]).max() > 0.05
    assert h.plate_RF2[-1] == 0.0


def test_internal_force_identity(viscous):
    peer = viscous["peers"][PENALTIES[0]]
    f_fs = viscous["f_check"]
    f_dx = np.asarray(peer["f_int_check"])
    rel = np.abs(f_dx - f_fs).max(axis=1) / np.abs(f_fs).max(axis=1)
    assert f_fs.shape[0] == 4  # elastic and viscous split, two displacement fields each
    assert rel.max() < 1e-10, rel


@pytest.mark.parametrize("k", PENALTIES)
def test_histories_agree_within_penalty_bound(viscous, k):
    c, errs = _errors(viscous, k)
    bound = _bound(c, viscous)
    bad = {n: e for n, e in errs.items() if not e <= bound}
    assert not bad, f"penalty {k:g}: {bad} above {bound:.3g} (max penetration {c['max_penetration']:.3g} m)"


def test_agreement_tightens_with_the_penalty(viscous):
    c0, e0 = _errors(viscous, PENALTIES[0])
    c1, e1 = _errors(viscous, PENALTIES[1])
    ratio = PENALTIES[1] / PENALTIES[0]
    assert c1["max_penetration"] < 1.5 * c0["max_penetration"] / ratio
    for name in e0:
        assert e1[name] <= TIGHTENING * e0[name], f"{name}: {e0[name]:.3g} -> {e1[name]:.3g}"


def test_elastic_only_agrees(elastic):
    k = PENALTIES[1]
    peer = elastic["peers"][k]
    assert not peer["viscous"] and peer["failures"] == []
    c, errs = _errors(elastic, k)
    bound = _bound(c, elastic)
    assert elastic["history"].plate_RF2.max() > 9.0
    bad = {n: e for n, e in errs.items() if not e <= bound}
    assert not bad, f"elastic: {bad} above {bound:.3g}"

"""What the lumped engine hands over: one LumpedOutput, its status, and the error that carries it."""
import numpy as np
import pytest

from fingersim.case import parse_case
from fingersim.case.lumped import Guards, Integrator, Output, Solver
from fingersim.engine.lumped.output import OPEN, SLIP, STICK, LumpedOutput
from fingersim.engine.lumped.simulate import LumpedState, simulate
from fingersim.engine.output import EngineOutput
from fingersim.errors import SimulationError
from fingersim.model.lumped import build_lumped_model

SEED_LOAD = {"node": "s3", "fx": "4.6 N", "fy": "-340 gf"}
# F_T > 2 F_N while stuck (mu large): the linearised lattice's free rotation runs away
OVERTURN = {"contact": {"mu": 5.0}, "loads": [{"node": "s3", "fx": "8 N", "fy": "-200 gf"}]}


def sections(case):
    return case.integrator, case.solver, case.output, case.guards


def test_a_run_that_ends_is_ok_and_an_engine_output():
    case = parse_case({"loads": [SEED_LOAD], "integrator": {"duration": "50 ms"}, "output": {"every": 10}})
    out = simulate(build_lumped_model(case), *sections(case))
    assert isinstance(out, LumpedOutput) and isinstance(out, EngineOutput)
    assert out.status == "ok" and out.message is None and out.wall_time > 0
    assert out.steps == 500 and len(out.t) == 51 and out.t[-1] == pytest.approx(0.05)
    assert out.cstatus.dtype == np.int8 and set(np.unique(out.cstatus)) <= {OPEN, STICK, SLIP}
    assert out.q.shape == (51, 30) and out.p.shape == (51, 10) and out.cstatus.shape == (51, 5)


def test_the_rotation_guard_stops_the_run():
    case = parse_case(OVERTURN)
    with pytest.raises(SimulationError) as ei:
        simulate(build_lumped_model(case), *sections(case))
    out = ei.value.partial
    assert isinstance(out, LumpedOutput)
    assert out.status == "stopped" and out.message == str(ei.value) and "overturned" in out.message


def test_an_lcp_the_solver_cannot_meet_fails_the_run():
    # one PGS sweep cannot reach 1e-12 on the five coupled contacts of the landing finger
    case = parse_case({"loads": [SEED_LOAD], "solver": {"lcp": "pgs", "max_iterations": 1, "tolerance": 1e-12}})
    with pytest.raises(SimulationError) as ei:
        simulate(build_lumped_model(case), *sections(case))
    out = ei.value.partial
    assert out.status == "failed" and "contact LCP failed" in out.message and "solver.tolerance" in out.message


def test_a_non_finite_state_fails_the_run():
    case = parse_case({"loads": [SEED_LOAD]})
    model = build_lumped_model(case)
    state = LumpedState.at_rest(model)
    state.q[5] = np.nan
    with pytest.raises(SimulationError) as ei:
        simulate(model, Integrator(duration="1 ms"), Solver(), Output(), Guards(), state=state)
    out = ei.value.partial
    assert out.status == "failed" and "non-finite" in out.message and out.steps == 0

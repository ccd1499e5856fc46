"""The history is streamed: memory follows what was simulated, and its full size is known before."""
import tracemalloc

import numpy as np
import pytest

from fingersim.case import parse_case
from fingersim.case.lumped import Integrator, Output
from fingersim.engine.lumped.simulate import history_bytes, simulate
from fingersim.errors import SimulationError
from fingersim.model.lumped import build_lumped_model

SEED_LOAD = {"node": "s3", "fx": "4.6 N", "fy": "-340 gf"}


def output_bytes(out) -> int:
    return sum(a.nbytes for a in (out.t, out.q, out.v, out.p, out.cstatus))


def warm_up(model, case):
    """A first short run: numba loads the kernels (tens of MB) before memory is traced."""
    simulate(model, Integrator(duration="1 ms"), case.solver, case.output, case.guards)


@pytest.mark.parametrize("every", [1, 3, 100])
def test_history_bytes_is_the_size_of_a_complete_run(every):
    case = parse_case({"loads": [SEED_LOAD], "integrator": {"duration": "0.25 s"}, "output": {"every": every}})
    model = build_lumped_model(case)
    out = simulate(model, case.integrator, case.solver, case.output, case.guards)
    rows = 2500 // every + 1
    # by hand: t, 30 q, 30 v, 10 p float64 and 5 CSTATUS int8 per row
    assert history_bytes(model, case.integrator, case.output) == rows * (8 * 71 + 5) == output_bytes(out)
    assert len(out.t) == rows


def test_an_impossible_history_is_known_before_the_run():
    model = build_lumped_model(parse_case({"loads": [SEED_LOAD]}))
    # 1e4 s at 0.1 ms, every step: 1e8 rows, 57 GB, which used to be allocated at the start
    assert history_bytes(model, Integrator(duration="1e4 s"), Output()) == (10 ** 8 + 1) * 573


def test_memory_follows_what_was_simulated(monkeypatch):
    import fingersim.engine.lumped.simulate as S

    monkeypatch.setattr(S, "CHUNK_ROWS", 1000)  # buffers of 1000 rows (0.6 MB) for a 20001-row run
    case = parse_case({"loads": [SEED_LOAD], "integrator": {"duration": "2 s"}})
    model = build_lumped_model(case)
    total = history_bytes(model, case.integrator, case.output)  # 11.5 MB
    row = 8 * (1 + 2 * 30 + 3 * 5)  # [bytes] a buffer row: t, q, v, p and CSTATUS as float64
    buffer = 1000 * row
    warm_up(model, case)
    traced = []
    tracemalloc.start()
    try:
        base = tracemalloc.get_traced_memory()[0]
        out = simulate(model, case.integrator, case.solver, case.output, case.guards,
                       progress=lambda done, n: traced.append((done / n, tracemalloc.get_traced_memory()[0] - base)))
        peak = tracemalloc.get_traced_memory()[1] - base
    finally:
        tracemalloc.stop()
    assert len(traced) >= 20  # calls of 1000 steps (or fewer, to fit a buffer)
    # the records held grow with the fraction simulated, a buffer ahead at most (a history
    # preallocated at the start would hold all of it from the first report on)
    for frac, held in traced:
        assert held < frac * total * row / 573 + 1.2 * buffer, (frac, held / total)
    assert traced[0][1] < 0.15 * total
    # joining the buffers into the output needs both for a moment
    assert output_bytes(out) == total and peak < 2.2 * total


def test_a_long_run_that_stops_early_takes_the_memory_of_what_it_ran():
    # the lattice overturns after 9 ms of a 1e4 s run
    case = parse_case({"contact": {"mu": 5.0}, "loads": [{"node": "s3", "fx": "8 N", "fy": "-200 gf"}],
                       "integrator": {"duration": "1e4 s"}})
    model = build_lumped_model(case)
    warm_up(model, case)
    tracemalloc.start()
    try:
        with pytest.raises(SimulationError) as ei:
            simulate(model, case.integrator, case.solver, case.output, case.guards)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    out = ei.value.partial
    assert out.status == "stopped" and len(out.t) == out.steps + 1 < 100
    assert peak < 25e6  # one record buffer (CHUNK_ROWS rows, 10 MB), not 57 GB
    assert np.all(np.isfinite(out.q))


@pytest.mark.parametrize("rows", [3, 4, 7, 64])
def test_the_history_is_the_same_whatever_the_buffers(monkeypatch, rows):
    """Records split over many small buffers (and calls cut to fit them) join into the history of
    one buffer, for a run that ends and for one that stops between two records."""
    import fingersim.engine.lumped.simulate as S

    runs = {"ends": ({"loads": [SEED_LOAD]}, "20.3 ms"),
            "stops": ({"contact": {"mu": 5.0}, "loads": [{"node": "s3", "fx": "8 N", "fy": "-200 gf"}]}, "20 ms")}

    def histories():
        out = {}
        for name, (body, duration) in runs.items():
            for every in (1, 3, 7, 50):
                case = parse_case({**body, "integrator": {"duration": duration}, "output": {"every": every}})
                try:
                    o = simulate(build_lumped_model(case), case.integrator, case.solver, case.output, case.guards)
                except SimulationError as err:
                    o = err.partial
                out[name, every] = o
        return out

    one = histories()
    monkeypatch.setattr(S, "CHUNK_ROWS", rows)
    many = histories()
    for key, a in one.items():
        b = many[key]
        assert (a.status, a.steps) == (b.status, b.steps), key
        for f in ("t", "q", "v", "p", "cstatus"):
            np.testing.assert_array_equal(getattr(a, f), getattr(b, f), err_msg=str(key))
    assert one["stops", 7].t[-1] == one["stops", 1].t[-1]  # the last good step, between records

"""Ctrl-C at any moment of a sweep: the clean-up runs to its end, the table is whole, and the
local cluster's workers never see the interrupt (tests/integration sends real SIGINTs)."""
import json
import signal
import subprocess
import sys
import threading

import pytest

import fingersim.sweep.runner as runner
from fingersim.sweep import SweepInterrupted, load_sweep, run_sweep
from fingersim.sweep.cluster import InProcess, _interrupt_deferred
from fingersim.sweep.table import read_table

GRID = '[vary]\n"loads[0].fx" = ["1 N", "4 N", "6 N"]\n"loads[0].fy" = ["-200 gf", "-340 gf"]\n'


def test_ctrl_c_in_the_last_table_write_is_noted_and_the_table_still_written(sweep_file, tmp_path, monkeypatch):
    plan = load_sweep(sweep_file(GRID))
    real = runner.write_table
    calls = []

    def interrupted_once(*args):
        calls.append(1)
        if len(calls) == 1:
            raise KeyboardInterrupt  # as if Ctrl-C landed in the middle of the write
        return real(*args)

    monkeypatch.setattr(runner, "write_table", interrupted_once)
    with pytest.raises(SweepInterrupted) as e:
        run_sweep(plan, tmp_path / "out", workers=0, table_interval=1e9)  # the only write: the last
    assert len(calls) == 2 and len(e.value.result.records) == 6
    assert list(read_table(tmp_path / "out")["run [-]"]) == list(range(6))
    assert json.loads((tmp_path / "out" / "sweep.json").read_text())["state"] == "interrupted"


def test_ctrl_c_while_the_executor_closes_is_noted(sweep_file, tmp_path, monkeypatch):
    calls = []

    def close(self):
        calls.append(1)
        if len(calls) == 1:
            raise KeyboardInterrupt

    monkeypatch.setattr(InProcess, "close", close, raising=False)
    with pytest.raises(SweepInterrupted):
        run_sweep(load_sweep(sweep_file(GRID)), tmp_path / "out", workers=0)
    assert len(calls) == 2 and len(read_table(tmp_path / "out")) == 6


def blocked_in_thread() -> set:
    got = {}
    t = threading.Thread(target=lambda: got.update(mask=signal.pthread_sigmask(signal.SIG_BLOCK, [])))
    t.start()
    t.join()
    return got["mask"]


def test_sigint_while_a_cluster_starts_is_held_then_delivered():
    with pytest.raises(KeyboardInterrupt):
        with _interrupt_deferred():
            signal.raise_signal(signal.SIGINT)  # held: not raised in here
            reached = True
            # what the cluster starts meanwhile inherits the block: threads, and processes
            assert signal.SIGINT in blocked_in_thread()
            code = ("import signal; print(signal.SIGINT in signal.pthread_sigmask(signal.SIG_BLOCK, []))")
            assert subprocess.run([sys.executable, "-c", code], capture_output=True, text=True).stdout.strip() == "True"
    assert reached
    assert signal.SIGINT not in signal.pthread_sigmask(signal.SIG_BLOCK, [])  # the mask is as before
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


def test_no_sigint_while_a_cluster_starts_raises_nothing():
    with _interrupt_deferred():
        pass
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
    assert signal.SIGINT not in blocked_in_thread()

"""Real Dask components for the sweep tests: a scheduler and workers started as separate
processes on 127.0.0.1 (``dask scheduler``, ``dask worker``), as a user's cluster would be."""
import os
import signal
import socket
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest
from distributed import Client

BIN = Path(sys.executable).parent
BASE = "slide_reading_4p6N_340gf"


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class ExternalCluster:
    """``dask scheduler`` and ``n`` single-threaded ``dask worker --no-nanny`` processes (a worker
    that is killed stays dead). Stopped, by the ids of the processes it started, at the end."""

    def __init__(self, n: int, tmp: Path):
        self.port = free_port()
        self.address = f"tcp://127.0.0.1:{self.port}"
        env = {**os.environ, "NUMBA_NUM_THREADS": "1", "DASK_DISTRIBUTED__LOGGING__DISTRIBUTED": "warning"}
        self.log = open(tmp / "dask.log", "w")
        kw = dict(stdout=self.log, stderr=subprocess.STDOUT, env=env, start_new_session=True, cwd=tmp)
        self.scheduler = subprocess.Popen([str(BIN / "dask"), "scheduler", "--host", "127.0.0.1", "--port",
                                           str(self.port), "--no-dashboard"], **kw)
        self.workers = [subprocess.Popen([str(BIN / "dask"), "worker", self.address, "--nthreads", "1",
                                          "--no-nanny", "--name", f"w{i}", "--host", "127.0.0.1",
                                          "--local-directory", str(tmp / f"w{i}")], **kw) for i in range(n)]
        deadline = time.monotonic() + 60
        while True:
            try:
                with Client(self.address, timeout=5) as c:
                    c.wait_for_workers(n, timeout=max(1.0, deadline - time.monotonic()))
                    self.pids = c.run(os.getpid)  # worker address -> pid
                break
            except OSError:
                if time.monotonic() > deadline:
                    raise
                time.sleep(0.3)

    def stop(self) -> None:
        # SIGTERM, then SIGKILL: a worker that has run tasks can take many seconds to close
        for p in self.workers + [self.scheduler]:
            if p.poll() is None:
                p.send_signal(signal.SIGTERM)
        deadline = time.monotonic() + 2.0
        for p in self.workers + [self.scheduler]:
            try:
                p.wait(timeout=max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
        self.log.close()


@pytest.fixture
def external_cluster(tmp_path_factory):
    clusters = []

    def start(n: int = 2) -> ExternalCluster:
        c = ExternalCluster(n, tmp_path_factory.mktemp("dask"))
        clusters.append(c)
        return c

    yield start
    for c in clusters:
        c.stop()


@pytest.fixture
def sweep_file(tmp_path):
    """``sweep_file(body)`` -> a sweep file on the base case with ``body`` appended."""
    def make(body: str, name: str = "sweep.toml") -> Path:
        p = tmp_path / name
        p.write_text(f'base = "{BASE}"\n' + textwrap.dedent(body))
        return p
    return make


"""The local cluster a sweep starts: everything on 127.0.0.1, Dask's HTTP servers without the
dashboard (only /health, on ports the system picks), the profiler off and SIGINT blocked in
every worker process, also in one its nanny restarted."""
import signal
import urllib.error
import urllib.request

import dask
import pytest
from distributed.comm.utils import get_tcp_server_addresses

from fingersim.sweep.cluster import local_cluster


@pytest.fixture(scope="module")
def local():
    ex = local_cluster(1)
    yield ex
    ex.close()


def get(port: int, path: str) -> int:
    try:
        with urllib.request.urlopen(f"http://127.0.0.1:{port}{path}", timeout=30) as r:
            return r.status
    except urllib.error.HTTPError as err:
        return err.code


def worker_state(dask_worker) -> dict:
    return {"http": get_tcp_server_addresses(dask_worker.http_server), "address": dask_worker.address,
            "profiler": "profile" in dask_worker.periodic_callbacks,
            "profile_config": dask.config.get("distributed.worker.profile.enabled"),
            "sigint_blocked": signal.SIGINT in signal.pthread_sigmask(signal.SIG_BLOCK, [])}


def test_the_scheduler_serves_no_dashboard_and_only_on_loopback(local):
    s = local.cluster.scheduler
    addresses = get_tcp_server_addresses(s.http_server)
    assert addresses and all(host == "127.0.0.1" for host, *_ in addresses)
    port = s.http_server.port
    assert port != 8787  # Dask's default, which another Dask on the machine may hold
    assert s.address.startswith("tcp://127.0.0.1:")
    assert get(port, "/health") == 200
    for page in ("/status", "/metrics", "/info/main/workers.html", "/json/counts.json"):
        assert get(port, page) == 404, page


@pytest.mark.parametrize("restarted", [False, True])
def test_every_worker_is_quiet_profiler_free_and_deaf_to_sigint(local, restarted):
    if restarted:
        local.client.restart()  # the nanny starts a new worker process
    states = list(local.client.run(worker_state).values())
    assert len(states) == 1
    w = states[0]
    assert w["address"].startswith("tcp://127.0.0.1:")
    assert all(host == "127.0.0.1" for host, *_ in w["http"])
    port = w["http"][0][1]
    assert get(port, "/health") == 200 and get(port, "/metrics") == 404
    assert not w["profiler"] and w["profile_config"] is False
    assert w["sigint_blocked"]

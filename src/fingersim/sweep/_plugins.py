"""Dask worker plugins of the local cluster (this module imports distributed at once, so only
:mod:`fingersim.sweep.cluster` imports it, when it starts a cluster)."""
from __future__ import annotations

import signal
import threading

from distributed.diagnostics.plugin import WorkerPlugin


class IgnoreInterrupt(WorkerPlugin):
    """Ctrl-C in a terminal reaches the whole process group. It is the sweep's to handle (it
    writes the table and stops the cluster); a local worker ignores it instead of dying with a
    traceback, and is stopped by its nanny when the sweep closes the cluster. (The local workers
    are started with SIGINT blocked already, see :func:`fingersim.sweep.cluster.local_cluster`,
    when Dask's threads are started with them; this is the second line, for the others.)"""

    name = "fingersim-ignore-interrupt"

    def setup(self, worker) -> None:
        if threading.current_thread() is threading.main_thread():
            signal.signal(signal.SIGINT, signal.SIG_IGN)

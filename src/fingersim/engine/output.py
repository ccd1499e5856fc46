"""What an engine hands over: one shape for both engines.

Each engine's run function returns a subclass of :class:`EngineOutput` (the lumped engine's
:class:`~fingersim.engine.lumped.output.LumpedOutput`, the FE engine's
:class:`~fingersim.engine.fe.output.FEOutput`): the recorded data of the run plus its status.
On a numerical failure, or when a guard stops the run, the engine raises
:class:`~fingersim.errors.SimulationError` whose ``partial`` is the same output type holding
the run up to its last good (converged, guard-passing) step, with ``status`` ``"failed"`` or
``"stopped"`` and ``message`` the diagnosis. The results layer wraps an output with its case and
model; post-processing reads it. Engines never write files and never print.
"""
from __future__ import annotations

from dataclasses import dataclass

STATUSES = ("ok", "stopped", "failed")
"""ok: the run reached its end; stopped: a guard ended it (the physics left the model's range of
validity); failed: a numerical failure (the solver could not go on)."""


@dataclass(kw_only=True)
class EngineOutput:
    """Status and cost of a run, common to both engines."""

    status: str = "ok"  # one of STATUSES
    message: str | None = None  # the diagnosis when status is not "ok"
    wall_time: float = 0.0  # [s] the engine's own time

    def __post_init__(self):
        if self.status not in STATUSES:
            raise ValueError(f"status = {self.status!r}: one of {', '.join(STATUSES)}")

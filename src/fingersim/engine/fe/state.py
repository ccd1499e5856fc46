"""The mutable side of an FE run: the converged state and the record of the increments.

The model (:class:`fingersim.model.fe.model.FEModel`) never changes during a run; an
:class:`FEState` is the converged solution at one time t: the nodal displacements u, the
plate's U2 d, the active contact set and the Prony history (the internal variables Q_i and the
instantaneous isochoric stress of every integration point, :mod:`fingersim.materials.viscoelastic`).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class FEState:
    """The converged state at time t."""

    t: float  # [s]
    u: np.ndarray  # (n_dof,) [m] nodal displacements (fixed DOFs zero)
    d: float  # [m] plate U2 (negative = down)
    active: np.ndarray  # (m,) bool over model.surface: held on the plate
    visc: np.ndarray  # (ne, nq, 2n+2, 4) [Pa] Prony history, or (0, 0, 0, 4) for an elastic law


@dataclass
class IncrementRecord:
    """One converged increment: where it ended and what it cost."""

    t: float  # [s] time at its end
    dt: float  # [s]
    iterations: int  # Newton iterations of the accepted attempt
    cutbacks: int  # attempts refused before it (Newton failure or CETOL)
    contact_passes: int  # active sets tried in the accepted attempt
    viscous_error: float  # [-] the CETOL measure of the increment


@dataclass
class RunLog:
    """The increments of a run and the time spent assembling and solving."""

    increments: list[IncrementRecord] = field(default_factory=list)
    assembly_time: float = 0.0  # [s] internal force and tangent
    factor_time: float = 0.0  # [s] factorisations and solves

    @property
    def newton_iterations(self) -> int:
        return int(sum(r.iterations for r in self.increments))


@dataclass(frozen=True)
class Increment:
    """A converged increment, as the procedure hands it to its observer (t = 0 first)."""

    state: FEState  # the converged state at its end
    visc_old: np.ndarray  # the Prony history at its start (the previous converged state's)
    f_int: np.ndarray  # (n_dof,) [N] internal force at the state (zeros at t = 0)
    mode: int  # the plate's control mode (fingersim.model.fe.model.CONTROL_MODES)
    record: IncrementRecord  # dt, Newton iterations, cutbacks, ...


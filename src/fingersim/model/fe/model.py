r"""The immutable FE model of one run: mesh, material laws, supports, plate and load protocol.

Materials: one law on every element (``material``), or one law per element set
(``regions``: :class:`MaterialRegion`, a partition of the elements: layers, a mesh file's
regions); :meth:`FEModel.material_regions` gives either as regions.

The plate is rigid, flat and frictionless, at height ``h0 + d(t)`` (``d`` its U2 [m], negative
= down; ``h0`` the highest contact candidate at t = 0). Its amplitude is piecewise linear::

    target(t) = interp(t, amp_time, amp_value)      [N] (force control) or [m] (displacement)

and the plate's control mode at time t is one of :data:`CONTROL_MODES`: displacement control
throughout when ``control == "displacement"``; under force control the plate pushes with
``F(t) > 0`` (:data:`FORCE_CONTROL`) and is released once ``F(t) = 0`` (:data:`RELEASED`: it
follows the surface at zero force). The mutable state of a run (displacements, Prony history,
the active contact set) lives in :class:`fingersim.engine.fe.state.FEState`.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fingersim.materials import Ogden, Prony
from fingersim.model.fe.indenters import Indenter
from fingersim.model.fe.mesh import Mesh

FORCE_CONTROL, DISP_CONTROL, RELEASED = 0, 1, 2
CONTROL_MODES = {FORCE_CONTROL: "force", DISP_CONTROL: "displacement", RELEASED: "released"}


@dataclass(frozen=True)
class MaterialRegion:
    """One material law on an element set."""

    name: str  # the element set (a layer, a mesh file's region; "all" for a model of one material)
    elements: np.ndarray  # (k,) int sorted element indices
    material: Ogden | Prony
    source: str = ""  # the material as the case names it (library name or file)


@dataclass(frozen=True)
class Axis:
    """One axis of an indenter's motion: a piecewise-linear table of the force on it [N] or of
    its displacement [m] (``control`` "force" | "displacement")."""

    control: str
    time: np.ndarray  # (p,) [s]
    value: np.ndarray  # (p,) [N] or [m]

    def target(self, t: float) -> float:
        return float(np.interp(t, self.time, self.value))


@dataclass(frozen=True)
class Prescribed:
    """A displacement table on DOFs (a ``[[boundary]]`` of kind displacement)."""

    name: str  # "<set>_<component>", e.g. "top_y"
    dofs: np.ndarray  # (k,) int the DOFs driven (all in FEModel.fixed)
    axis: Axis  # control "displacement": the value [m] of every DOF against time


@dataclass(frozen=True)
class IndenterDrive:
    """A rigid analytic indenter, its Coulomb law and its motion (instead of the plate).

    ``normal``: along y, a force table is the pressing force towards the finger [N] (>= 0) and a
    displacement table the reference point's U2 [m]; ``tangential``: along x, the force on the
    indenter along +x [N] or its U1 [m]. Friction ``mu = mu0 (p / p0)^(n - 1)``."""

    shape: Indenter
    mu0: float  # [-]
    n: float  # [-]
    p0: float  # [Pa]
    normal: Axis
    tangential: Axis

    @property
    def pressing(self) -> float:
        """+1 when the object presses along +y (side below: the finger above it), else -1."""
        return 1.0 if self.shape.side == "below" else -1.0

    def breakpoints(self) -> np.ndarray:
        """[s] the tables' times, both axes."""
        return np.union1d(self.normal.time, self.tangential.time)


@dataclass(frozen=True)
class FEModel:
    """Everything constant in a run: mesh, material laws, boundary conditions, plate, protocol."""

    mesh: Mesh
    material: Ogden | Prony | None  # the law of every element; None when ``regions`` give them
    thickness: float  # [m] out-of-plane
    formulation: str  # "standard" | "fbar" (see fingersim.engine.fe.assembly)
    fixed: np.ndarray  # (k,) int DOFs held at zero (base, bone, symmetry x)
    surface: np.ndarray  # (m,) int contact candidate nodes (their y DOF is free)
    h0: float  # [m] plate height at t = 0 (touching the highest surface node)
    control: str  # "force" | "displacement"
    amp_time: np.ndarray  # (p,) [s] amplitude breakpoints
    amp_value: np.ndarray  # (p,) [N] (force control) or [m] (displacement control)
    duration: float  # [s] step time
    sensors: dict[str, int]  # name -> node index
    regions: tuple[MaterialRegion, ...] = ()  # a law per element set, a partition of the elements
    indenter: IndenterDrive | None = None  # a shaped, frictional object instead of the plate
    prescribed: tuple[Prescribed, ...] = ()  # displacement tables on DOFs of ``fixed``
    sensor_arrays: tuple = ()  # fingersim.model.fe.probes.SensorArrayPoints, located once

    def prescribe(self, u: np.ndarray, t: float) -> np.ndarray:
        """``u`` (n_dof,) [m] with the prescribed DOFs set to their tables' values at ``t`` [s] (in place)."""
        for p in self.prescribed:
            u[p.dofs] = p.axis.target(t)
        return u

    def prescribed_times(self) -> np.ndarray:
        """[s] the breakpoints of every prescribed table."""
        return np.unique(np.concatenate([p.axis.time for p in self.prescribed])) if self.prescribed else np.zeros(0)

    def __post_init__(self):
        if self.regions and self.mesh is not None:
            count = np.zeros(self.mesh.n_elem, dtype=np.int64)
            for r in self.regions:
                np.add.at(count, np.asarray(r.elements, dtype=np.int64), 1)
            if not np.all(count == 1):
                bad = int(np.flatnonzero(count != 1)[0])
                raise ValueError(f"regions: element {bad} is in {int(count[bad])} regions (each element in one)")

    def material_regions(self) -> tuple[MaterialRegion, ...]:
        """The laws per element set: ``regions``, or one region "all" of ``material``."""
        if self.regions:
            return self.regions
        return (MaterialRegion("all", np.arange(self.mesh.n_elem, dtype=np.int64), self.material),)

    def plate_target(self, t: float) -> float:
        """The amplitude at ``t`` [s]: plate force [N] or plate U2 [m]."""
        return float(np.interp(t, self.amp_time, self.amp_value))

    def mode(self, t: float) -> int:
        """The plate's control mode at ``t`` [s] (one of :data:`CONTROL_MODES`)."""
        if self.control == "displacement":
            return DISP_CONTROL
        return FORCE_CONTROL if self.plate_target(t) > 0.0 else RELEASED

    def segment(self, t: float) -> int:
        """Index k of the amplitude segment (t_k-1, t_k] holding ``t`` [s] (0 for t = 0), over the
        breakpoints of the plate's table and of every prescribed displacement table."""
        times = np.union1d(self.amp_time, self.prescribed_times()) if self.prescribed else self.amp_time
        return int(np.searchsorted(times, t * (1 - 1e-12) - 1e-15, side="left"))

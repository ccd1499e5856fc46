"""Case schema of the FE fingertip: geometry, material, plate, procedure, output, recovery.

Every dimensional value carries its unit in the file; after validation every field holds SI
floats. Defaults reproduce the creep-recovery protocol of Cabibihan, Abu Basha & Sadasivuni
(2016), "Recovery behavior of artificial skin materials after object contact" (ICSR 2016): a
10 N press ramped over 1 s, held to 6 s, released by 7 s, free recovery to 17 s; where the paper
is silent, the choices named in docs/fe.md: the uniform-skin geometry, a 10 mm out-of-plane
thickness, and a plate that follows the surface at zero force once the force is released.

The output frames and the release instant follow the case's own load table (:func:`phases`):
a 5 N press held 3 s gets its own frames and its own recovery reference, never the 17 s
protocol's.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Literal, Sequence

from pydantic import Field, field_validator, model_validator

from fingersim.case.fields import CaseName, Flag, Integer, Length, Quantity, Real, Text, Time
from fingersim.case.section import Section, field_error

PROTOCOL_TIMES = ["0 s", "1 s", "6 s", "7 s", "17 s"]
PROTOCOL_FORCE = ["0 N", "10 N", "10 N", "0 N", "0 N"]
FRAME_AFTER_RELEASE = 1.0  # [s] the default frames include this long after the release
PEAK_RTOL = 1e-9  # [-] an amplitude within this of the peak (or of zero) is at the peak (or zero)


@dataclass(frozen=True)
class Phases:
    """The phases of a load table [s]: the peak is first reached at ``t_load_end``, left at
    ``t_unload_start``, and the load is back to zero at ``t_release`` (None: never released)."""

    t_load_end: float
    t_unload_start: float
    t_release: float | None


def phases(times: Sequence[float], values: Sequence[float]) -> Phases:
    """The phases of a piecewise-linear load table (times [s], amplitudes; the magnitude counts).

    Raises ValueError for a table that is never loaded (every amplitude zero)."""
    t = [float(x) for x in times]
    a = [abs(float(x)) for x in values]
    peak = max(a)
    if not peak > 0.0:
        raise ValueError("the load table is zero throughout: never loaded")
    at_peak = [i for i, x in enumerate(a) if x >= peak * (1 - PEAK_RTOL)]
    i0, i1 = at_peak[0], at_peak[-1]
    zero = [i for i, x in enumerate(a) if i > i1 and x <= peak * PEAK_RTOL]
    return Phases(t[i0], t[i1], t[zero[0]] if zero else None)


class Geometry(Section):
    """The parametric fingertip section (half: symmetry at x = 0; full: both halves; base on y = 0),
    or a mesh file."""

    variant: Literal["uniform_skin", "fixed_outer"] = "uniform_skin"
    section: Literal["half", "full"] = Field(
        "half", description="half: x >= 0 with the symmetry line x = 0 (node set symmetry); full: both halves")
    skin_thickness: Quantity("length", gt=0) = Field("3 mm", description="skin thickness t [m]")
    bone_half_width: Quantity("length", gt=0) = Field("5 mm", description="uniform_skin: bone half-width [m]")
    bone_height: Quantity("length", gt=0) = Field("4 mm", description="uniform_skin: bone height [m]")
    outer_half_width: Quantity("length", gt=0) = Field("8 mm", description="fixed_outer: outer half-width [m]")
    outer_height: Quantity("length", gt=0) = Field("8 mm", description="fixed_outer: outer height [m]")
    element: Literal["CPE8", "CPE6"] = "CPE8"
    n_through: Integer | None = Field(None, ge=1, le=200, description="elements through the skin; default from contact_size")
    contact_size: Quantity("length", gt=0) = Field("0.25 mm", description="element size under the plate [m]")
    far_size: Quantity("length", gt=0) = Field("1 mm", description="element size at the base [m]")
    refine_width: Quantity("length", gt=0) = Field("4 mm", description="arc length refined under the plate [m]")
    refinement: Real = Field(1.0, gt=0, le=64, description="divides every element size [-]")
    out_of_plane_thickness: Quantity("length", gt=0) = Field(
        "10 mm", description="plane-strain slice thickness [m]; Abaqus' default is 1 length unit")
    mesh_file: Text | None = Field(None, description="a gmsh .msh (or any meshio) file with named regions")


class Material(Section):
    name: Text = Field("gls40_silicone", description="a library material, or a path to a material file")
    formulation: Literal["standard", "fbar"] = Field(
        "standard", description="fbar: locking-free for nu -> 0.5 (F-bar)")


BOUNDARY_KINDS = ("fixed", "roller_x", "roller_y")


class Boundary(Section):
    """A support on a named node set of the mesh (one ``[[boundary]]`` table).

    ``fixed``: u_x = u_y = 0 (Abaqus ENCASTRE / PINNED in 2D); ``roller_x``: u_x = 0, u_y free
    (Abaqus XSYMM: symmetry about a plane x = const); ``roller_y``: u_y = 0, u_x free (YSYMM).
    Without any ``[[boundary]]`` the geometry's own supports apply
    (:data:`fingersim.model.fe.build.DEFAULT_SUPPORTS`)."""

    set: Text = Field(..., description="a node set of the mesh (fingertip: base, bone, symmetry, surface; "
                      "block: bottom, top, left, right)")
    kind: Literal[BOUNDARY_KINDS] = Field(
        ..., description="fixed: u_x = u_y = 0; roller_x: u_x = 0 (Abaqus XSYMM); roller_y: u_y = 0 (YSYMM)")


class Plate(Section):
    """The rigid flat plate above the skin, frictionless, moving along y only."""

    control: Literal["force", "displacement"] = "force"
    time: list[Time] = Field(default_factory=lambda: list(PROTOCOL_TIMES), description="amplitude breakpoints [s]")
    force: list[Quantity("force", ge=0)] | None = Field(
        default_factory=lambda: list(PROTOCOL_FORCE), description="pressing force on the plate [N] (force control)")
    displacement: list[Length] | None = Field(
        None, description="plate U2 [m], negative = down (displacement control)")
    release: Literal["follow"] = Field(
        "follow", description="at zero force the plate follows the surface with zero force")

    @model_validator(mode="after")
    def _table(self):
        if len(self.time) < 2:
            raise ValueError("the amplitude needs at least two points")
        if self.time[0] != 0.0:
            raise ValueError("the amplitude must start at time 0 s")
        if any(b <= a for a, b in zip(self.time, self.time[1:])):
            raise ValueError("amplitude times must increase strictly")
        values = self.force if self.control == "force" else self.displacement
        if values is None:
            raise ValueError(f"control = {self.control!r} needs plate.{self.control}")
        if len(values) != len(self.time):
            raise ValueError(f"plate.{self.control} has {len(values)} values for {len(self.time)} times")
        if not any(v != 0.0 for v in values):
            raise ValueError(f"plate.{self.control} is zero throughout: the plate never presses")
        return self

    @property
    def amplitude(self) -> list[float]:
        """The controlled amplitude table: force [N] or displacement [m], per ``time``."""
        return list(self.force if self.control == "force" else self.displacement)

    def phases(self) -> Phases:
        return phases(self.time, self.amplitude)


class Procedure(Section):
    """The quasi-static viscous step (the analogue of Abaqus *VISCO)."""

    duration: Quantity("time", gt=0) = Field("17 s", description="step time [s]")
    initial_increment: Quantity("time", gt=0) = Field("0.05 s", description="[s]")
    min_increment: Quantity("time", gt=0) = Field("1e-5 s", description="[s]")
    max_increment: Quantity("time", gt=0) = Field("0.5 s", description="[s]")
    cetol: Real = Field(2e-3, gt=0, description="allowed viscous strain increment error [-] (CETOL)")
    max_iterations: Integer = Field(25, ge=2, le=1000, description="Newton iterations per attempt")
    tolerance: Real = Field(1e-8, gt=0, lt=1, description="relative force residual [-]")
    line_search: Flag = True

    @model_validator(mode="after")
    def _increments(self):
        if not self.min_increment <= self.initial_increment <= self.max_increment:
            raise ValueError("need min_increment <= initial_increment <= max_increment")
        return self


class Output(Section):
    frames: list[Quantity("time", ge=0)] | None = Field(
        None, description="field output times [s] (the step lands on them); default: the load table's "
        "breakpoints, 1 s after the release, and the end of the step")
    sensors: dict[str, tuple[Length, Length]] = Field(
        default_factory=dict, description="extra named sensor points (x, y) [m]")

    @field_validator("frames")
    @classmethod
    def _sorted(cls, v):
        return None if v is None else sorted(v)


class Recovery(Section):
    t_release: Time | None = Field(None, description="when the load is back to zero [s]; default: read off "
                                   "the load table (the first zero after the peak)")
    fraction: Real = Field(0.1, gt=0, lt=1, description="recovered when |LE22| < fraction x reference")


class FECase(Section):
    """An FE fingertip case file."""

    engine: Literal["fe"] = "fe"
    name: CaseName = "fe_case"
    description: Text = ""
    geometry: Geometry = Field(default_factory=Geometry)
    material: Material = Field(default_factory=Material)
    boundary: list[Boundary] = Field(default_factory=list, description="supports on node sets; none: the "
                                     "geometry's own (fingertip half section: base and bone fixed, symmetry roller_x)")
    plate: Plate = Field(default_factory=Plate)
    procedure: Procedure = Field(default_factory=Procedure)
    output: Output = Field(default_factory=Output)
    recovery: Recovery = Field(default_factory=Recovery)

    def release_time(self) -> float | None:
        """[s] when the load is back to zero: ``recovery.t_release``, else read off the load table
        (None if the load is never released within the step)."""
        if self.recovery.t_release is not None:
            return self.recovery.t_release
        t = self.plate.phases().t_release
        return t if t is not None and t <= self.procedure.duration else None

    def frame_times(self) -> list[float]:
        """[s] the field output times: ``output.frames``, else the load table's breakpoints within
        the step, ``FRAME_AFTER_RELEASE`` after the release, and the end of the step."""
        if self.output.frames is not None:
            return list(self.output.frames)
        T = self.procedure.duration
        times = {t for t in self.plate.time if 0.0 < t <= T} | {T}
        tr = self.release_time()
        if tr is not None and tr + FRAME_AFTER_RELEASE <= T:
            times.add(tr + FRAME_AFTER_RELEASE)
        return sorted(times)

    @model_validator(mode="after")
    def _times_within_the_step(self):
        T = self.procedure.duration
        for i, t in enumerate(self.output.frames or ()):
            if t > T * (1 + 1e-12):
                raise field_error(("output", "frames", i), t, f"outside the step: must be <= procedure.duration "
                                  f"= {T:g} s")
        tr = self.recovery.t_release
        if tr is not None:
            t0 = self.plate.phases().t_unload_start
            if not t0 <= tr <= T * (1 + 1e-12):
                raise field_error(("recovery", "t_release"), tr, f"must be within the step and not before the "
                                  f"unloading starts: {t0:g} s <= t_release <= procedure.duration = {T:g} s")
        return self

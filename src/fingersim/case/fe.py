"""Case schema of the FE fingertip: geometry, material, plate, procedure, output, recovery, indenter.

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

import math
from dataclasses import dataclass
from typing import Annotated, Literal, Sequence, Union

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
    """The parametric fingertip half-section (symmetry at x = 0, base on y = 0), or a mesh file."""

    variant: Literal["uniform_skin", "fixed_outer"] = "uniform_skin"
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


# ---------------------------------------------------------------------------------------------
# the rigid indenter: its shape, its side, its friction, its motion
# ---------------------------------------------------------------------------------------------

INDENTER_SHAPES = ("flat", "cylinder", "wedge", "braille", "grating", "profile")
ODD_PERIODS_RTOL = 1e-9  # [-] a grating extent within this of an odd number of wavelengths is one


class IndenterAxis(Section):
    """One axis of the indenter's rigid motion: ``[indenter.normal]`` (along y, U2) or
    ``[indenter.tangential]`` (along x, U1) of its reference point, driven by a piecewise-linear
    table of the force on it or of its displacement (exactly one of the two)."""

    control: Literal["force", "displacement"] = Field(..., description="what the table drives")
    time: list[Time] = Field(..., description="amplitude breakpoints [s]")
    force: list[Quantity("force")] | None = Field(
        None, description="normal: pressing force towards the finger [N] (>= 0); tangential: force on the "
        "indenter along +x [N] (force control)")
    displacement: list[Length] | None = Field(
        None, description="U2 (normal) or U1 (tangential) of the reference point [m] (displacement control)")

    @model_validator(mode="after")
    def _table(self):
        if len(self.time) < 2:
            raise field_error(("time",), self.time, "the amplitude needs at least two points")
        if self.time[0] != 0.0:
            raise field_error(("time", 0), self.time[0], "the amplitude must start at time 0 s")
        for i, (a, b) in enumerate(zip(self.time, self.time[1:])):
            if not b > a:
                raise field_error(("time", i + 1), b, "amplitude times must increase strictly")
        other = "displacement" if self.control == "force" else "force"
        if getattr(self, other) is not None:
            raise field_error((other,), getattr(self, other), f"control = {self.control!r} takes a {self.control} "
                              f"table only: one axis is driven by a force or by a displacement, not both")
        values = getattr(self, self.control)
        if values is None:
            raise field_error((self.control,), None, f"control = {self.control!r} needs a {self.control} table")
        if len(values) != len(self.time):
            raise field_error((self.control,), values, f"{len(values)} values for {len(self.time)} times")
        return self

    @property
    def amplitude(self) -> list[float]:
        """The controlled table: force [N] or displacement [m], per ``time``."""
        return list(getattr(self, self.control))


PRESS = {"control": "force", "time": PROTOCOL_TIMES, "force": PROTOCOL_FORCE}


class _IndenterShape(Section):
    shape: Text = Field(..., description="flat | cylinder | wedge | braille | grating | profile")


class _Indenter(_IndenterShape):
    """What every indenter has: its side, its place, its friction and its motion."""

    side: Literal["below", "above"] = Field(
        "below", description="below: the object is under its surface (the finger comes from above); "
        "above: mirrored, an object pressed down onto the finger (as the plate)")
    position: tuple[Length, Length] | None = Field(
        None, description="the reference point (x, y) [m] at zero displacement; default: just touching the "
        "skin, at the x of its lowest (side below) or highest (side above) point")
    mu: Real = Field(0.0, ge=0, description="Coulomb friction coefficient [-] (at p0 if n != 1)")
    p0: Quantity("pressure", gt=0) | None = Field(
        None, description="reference pressure [Pa] of the law mu(p) = mu (p/p0)^(n-1)")
    n: Real = Field(1.0, gt=0, le=10, description="exponent of mu(p) = mu (p/p0)^(n-1) [-]; 1: constant mu")
    normal: IndenterAxis = Field(default_factory=lambda: dict(PRESS),
                                 description="motion along y; default: the plate's 10 N press")
    tangential: IndenterAxis | None = Field(None, description="motion along x; default: held at U1 = 0")

    @model_validator(mode="after")
    def _friction_and_motion(self):
        if self.n != 1.0 and self.p0 is None:
            raise field_error(("p0",), None, f"the law mu (p/p0)^(n-1) with n = {self.n:g} needs its reference "
                              "pressure p0, e.g. \"10 kPa\"")
        if self.normal.control == "force":
            if any(f < 0.0 for f in self.normal.force):
                i = next(i for i, f in enumerate(self.normal.force) if f < 0.0)
                raise field_error(("normal", "force", i), self.normal.force[i],
                                  "a pressing force towards the finger: must be >= 0 N")
            if not any(f > 0.0 for f in self.normal.force):
                raise field_error(("normal", "force"), self.normal.force, "zero throughout: the indenter never presses")
        return self


class _Cylinder(_IndenterShape):
    """A circle of radius R, its apex (the point nearest the finger) at the reference point."""

    radius: Quantity("length", gt=0) = Field(..., description="R [m]")


class _Wedge(_IndenterShape):
    """Two flanks of included angle alpha, tangent to a tip circle of radius r (C1), the apex of
    the tip at the reference point, symmetric about the y axis."""

    angle: Quantity("angle", gt=0) = Field(..., description="included angle alpha [rad], below 180 deg")
    tip_radius: Quantity("length", gt=0) = Field(..., description="r [m]")

    @field_validator("angle")
    @classmethod
    def _below_flat(cls, v: float) -> float:
        if not v < math.pi:
            raise ValueError("must be below 180 deg (3.14159 rad): 180 deg is a flat")
        return v


class _Braille(_IndenterShape):
    """A row of dots on the flat y = 0, centred on x = 0: circular caps of height h and base width
    b (the chord where the cap's circle meets the flat), each joined to the flat by a fillet of
    radius r_f (C1). Defaults: US Library of Congress, Specification 800."""

    dot_height: Quantity("length", gt=0) = Field("0.48 mm", description="h [m]")
    base_diameter: Quantity("length", gt=0) = Field("1.44 mm", description="b [m]")
    pitch: Quantity("length", gt=0) = Field("2.34 mm", description="centre-to-centre dot spacing [m]")
    dots: Integer = Field(3, ge=1, le=1000, description="number of dots [-]")
    fillet_radius: Quantity("length", gt=0) = Field("0.1 mm", description="r_f [m], cap-to-flat fillet")

    @model_validator(mode="after")
    def _dots_fit(self):
        h, b, r = self.dot_height, self.base_diameter, self.fillet_radius
        if self.dots > 1 and b > self.pitch:
            raise field_error(("base_diameter",), b, f"wider than the pitch ({self.pitch:g} m): the dots would overlap")
        if h > b / 2:
            raise field_error(("dot_height",), h, f"a cap is at most a half-disc: must be <= base_diameter / 2 "
                              f"= {b / 2:g} m")
        footprint = 2.0 * math.sqrt((b / 2) ** 2 + 2.0 * r * h)  # [m] where the fillets meet the flat
        if self.dots > 1 and footprint > self.pitch:
            raise field_error(("fillet_radius",), r, f"the fillets of neighbouring dots overlap (each dot with its "
                              f"fillets is {footprint:g} m wide, the pitch {self.pitch:g} m)")
        return self


class _Grating(_IndenterShape):
    """The sinusoid y = A cos(2 pi x / lambda) over |x| <= extent / 2 (a crest at the reference
    point), the flat y = -A beyond: the extent is an odd number of wavelengths, so that the
    grating starts and ends at a trough, where it meets the flat with zero slope (C1)."""

    wavelength: Quantity("length", gt=0) = Field(..., description="lambda [m]")
    amplitude: Quantity("length", gt=0) = Field(..., description="A [m] (crest to mean line)")
    extent: Quantity("length", gt=0) = Field(..., description="length of the grating [m], an odd number of "
                                             "wavelengths")

    @model_validator(mode="after")
    def _ends_at_troughs(self):
        m = self.extent / self.wavelength
        k = max(0, round((m - 1.0) / 2.0))
        if abs(m - (2 * k + 1)) > ODD_PERIODS_RTOL * m:
            lo = max(0, math.floor((m - 1.0) / 2.0))
            near = sorted({(2 * j + 1) * self.wavelength for j in (lo, lo + 1)})
            raise field_error(("extent",), self.extent, "must be an odd number of wavelengths, so that the grating "
                              f"ends at troughs: e.g. {' or '.join(f'{v:g} m' for v in near)}")
        return self


class _Profile(_IndenterShape):
    """Tabulated surface points (x_i, y_i) in the indenter's frame, x strictly increasing,
    interpolated by a monotone piecewise-cubic Hermite curve (PCHIP, C1), continued beyond the
    table along its end tangents."""

    x: list[Length] = Field(..., min_length=2, description="x_i [m], strictly increasing")
    y: list[Length] = Field(..., min_length=2, description="y_i [m]")

    @model_validator(mode="after")
    def _function_of_x(self):
        if len(self.y) != len(self.x):
            raise field_error(("y",), self.y, f"{len(self.y)} values for {len(self.x)} x values")
        for i, (a, b) in enumerate(zip(self.x, self.x[1:])):
            if not b > a:
                raise field_error(("x", i + 1), b, f"x must increase strictly (the surface must be a function "
                                  f"of x): x[{i}] = {a:g} m")
        return self


class FlatIndenter(_Indenter):
    """A rigid plane, the line y = 0 through the reference point."""

    shape: Literal["flat"]


class CylinderIndenter(_Indenter, _Cylinder):
    shape: Literal["cylinder"]


class WedgeIndenter(_Indenter, _Wedge):
    shape: Literal["wedge"]


class BrailleIndenter(_Indenter, _Braille):
    shape: Literal["braille"]


class GratingIndenter(_Indenter, _Grating):
    shape: Literal["grating"]


class ProfileIndenter(_Indenter, _Profile):
    shape: Literal["profile"]


Indenter = Annotated[Union[FlatIndenter, CylinderIndenter, WedgeIndenter, BrailleIndenter, GratingIndenter,
                           ProfileIndenter], Field(discriminator="shape")]
"""``[indenter]``: a rigid analytic object pressed onto the skin (one section per shape, chosen by
``shape``); its geometry is built by :func:`fingersim.model.fe.indenters.indenter_from_case`."""


class FECase(Section):
    """An FE fingertip case file."""

    engine: Literal["fe"] = "fe"
    name: CaseName = "fe_case"
    description: Text = ""
    geometry: Geometry = Field(default_factory=Geometry)
    material: Material = Field(default_factory=Material)
    plate: Plate = Field(default_factory=Plate)
    procedure: Procedure = Field(default_factory=Procedure)
    output: Output = Field(default_factory=Output)
    recovery: Recovery = Field(default_factory=Recovery)
    indenter: Indenter | None = Field(
        None, description="a rigid shaped object instead of the plate (not yet driven by the engine)")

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

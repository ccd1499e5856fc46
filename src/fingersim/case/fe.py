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

import re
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


LAYER_TOLERANCE = 1e-9  # [-] relative: layers whose thicknesses sum to the skin's within this fill it
_SET_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_.-]{0,63}")


class Layer(Section):
    """One layer of the skin (or of the block), in a list from the outer surface inwards (one
    ``[[geometry.layers]]`` table): its thickness, its material and the name of its element set."""

    thickness: Quantity("length", gt=0) | None = Field(
        None, description="[m]; may be left out on the last layer, which then fills the rest")
    material: Text | None = Field(None, description="a library material or a material file; default material.name")
    name: Text | None = Field(None, description="its element set; default layer_<i> (i = 0 at the surface)")

    @field_validator("name")
    @classmethod
    def _set_name(cls, v):
        if v is not None and not _SET_NAME.fullmatch(v):
            raise ValueError("a name of letters, digits and _ . - (at most 64, starting with a letter or _)")
        return v


class Geometry(Section):
    """The parametric fingertip section (half: symmetry at x = 0; full: both halves; base on y = 0),
    a rectangular block (``variant = "block"``: [0, block_width] x [0, block_height]), or a mesh
    file. ``layers``: the skin (the block) as a stack of layers from the outer surface (the top)
    inwards, each its own element set and material."""

    variant: Literal["uniform_skin", "fixed_outer", "block"] = "uniform_skin"
    section: Literal["half", "full"] = Field(
        "half", description="half: x >= 0 with the symmetry line x = 0 (node set symmetry); full: both halves")
    skin_thickness: Quantity("length", gt=0) = Field("3 mm", description="skin thickness t [m]")
    bone_half_width: Quantity("length", gt=0) = Field("5 mm", description="uniform_skin: bone half-width [m]")
    bone_height: Quantity("length", gt=0) = Field("4 mm", description="uniform_skin: bone height [m]")
    outer_half_width: Quantity("length", gt=0) = Field("8 mm", description="fixed_outer: outer half-width [m]")
    outer_height: Quantity("length", gt=0) = Field("8 mm", description="fixed_outer: outer height [m]")
    block_width: Quantity("length", gt=0) = Field("10 mm", description="block: width along x [m]")
    block_height: Quantity("length", gt=0) = Field("5 mm", description="block: height along y [m]")
    element_size: Quantity("length", gt=0) = Field("0.5 mm", description="block: element size [m]")
    element: Literal["CPE8", "CPE6"] = "CPE8"
    n_through: Integer | None = Field(None, ge=1, le=200, description="elements through the skin; default from contact_size")
    contact_size: Quantity("length", gt=0) = Field("0.25 mm", description="element size under the plate [m]")
    far_size: Quantity("length", gt=0) = Field("1 mm", description="element size at the base [m]")
    refine_width: Quantity("length", gt=0) = Field("4 mm", description="arc length refined under the plate [m]")
    refinement: Real = Field(1.0, gt=0, le=64, description="divides every element size [-]")
    layers: list[Layer] = Field(default_factory=list, description="the skin (block) as layers from the outer "
                                "surface (top) inwards; none: one material, material.name")
    out_of_plane_thickness: Quantity("length", gt=0) = Field(
        "10 mm", description="plane-strain slice thickness [m]; Abaqus' default is 1 length unit")
    mesh_file: Text | None = Field(None, description="a gmsh .msh (or any meshio) file with named regions")

    @property
    def layered_thickness(self) -> float:
        """[m] what the layers fill: the skin thickness, or the block's height."""
        return self.block_height if self.variant == "block" else self.skin_thickness

    def layer_thicknesses(self) -> tuple[float, ...]:
        """[m] the layers' thicknesses from the outer surface inwards (the last one filling the
        rest if left out); one layer, the whole skin (block), without ``layers``."""
        total = self.layered_thickness
        if not self.layers:
            return (total,)
        given = [x.thickness for x in self.layers]
        if given[-1] is None:
            given[-1] = total - sum(given[:-1])
        return tuple(given)

    def layer_names(self) -> tuple[str, ...]:
        """The element sets of the layers (surface first): their names, else ``layer_<i>``."""
        return tuple(x.name or f"layer_{i}" for i, x in enumerate(self.layers))

    @model_validator(mode="after")
    def _layers_and_variant(self):
        if self.variant == "block" and self.section != "half":
            raise field_error(("section",), self.section, "the block is meshed whole (its sides are the node sets "
                              "left and right): section is for the fingertip; leave it out")
        if not self.layers:
            return self
        if self.mesh_file:
            raise field_error(("layers",), f"{len(self.layers)} layers", "layers are for the parametric geometries; "
                              "a mesh file gives its materials by element region: [material.regions]")
        total = self.layered_thickness
        what = "block_height" if self.variant == "block" else "skin_thickness"
        tol = LAYER_TOLERANCE * total
        cum = 0.0
        for i, layer in enumerate(self.layers):
            if layer.thickness is None:
                if i != len(self.layers) - 1:
                    raise field_error(("layers", i, "thickness"), None, "required on every layer but the last (which "
                                      "may fill the rest)")
                if not cum < total - tol:
                    raise field_error(("layers", i - 1, "thickness"), f"{self.layers[i - 1].thickness:g} m",
                                      f"the layers above the last fill {what} = {total:g} m already ({cum:g} m)")
                continue
            cum += layer.thickness
            if cum > total + tol:
                raise field_error(("layers", i, "thickness"), f"{layer.thickness:g} m",
                                  f"the layers are thicker than {what} = {total:g} m (down to this one: {cum:g} m)")
        if self.layers[-1].thickness is not None and cum < total - tol:
            raise field_error(("layers", len(self.layers) - 1, "thickness"), f"{self.layers[-1].thickness:g} m",
                              f"the layers sum to {cum:g} m, less than {what} = {total:g} m: leave out the last "
                              f"layer's thickness to fill the rest")
        names = self.layer_names()
        for i, name in enumerate(names):
            if name in names[:i] or name in ("skin", "block"):
                raise field_error(("layers", i, "name"), name, "a name of its own (not another layer's, not skin "
                                  "or block: those hold every element)")
        return self


class Material(Section):
    name: Text = Field("gls40_silicone", description="a library material, or a path to a material file")
    formulation: Literal["standard", "fbar"] = Field(
        "standard", description="fbar: locking-free for nu -> 0.5 (F-bar)")
    regions: dict[str, Text] = Field(default_factory=dict, description="mesh file: element region -> material "
                                     "(library name or file), covering every element; none: material.name")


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

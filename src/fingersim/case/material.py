"""Schema of a material file: one TOML file per material, units on every dimensional number.

A material file is validated like a case (:class:`~fingersim.case.section.Section`: unknown keys
are errors, every value with its unit) and read by the one TOML reader; the laws are built from
it by :mod:`fingersim.materials.library`. File format (``src/fingersim/data/materials/<name>.toml``;
any other path loads the same way)::

    name   = "gls40_silicone"              # optional, defaults to the file's stem
    title  = "GLS 40 silicone (Prochima)"
    grade  = "substitute"                  # measured | fitted | literature | substitute
    source = "where the numbers come from" # required
    notes  = "..."                         # optional

    [hyperelastic]
    model = "ogden"                        # ogden | neo_hooke | mooney_rivlin
    mu    = ["0.50 MPa", "0.06 MPa"]       # ogden: mu_i (pressure), alpha_i (numbers)
    alpha = [1.8, 5.0]
    nu    = 0.475                          # either nu, or D = ["1e-7 1/Pa", ...] (compliance)
    # neo_hooke: C10 = "..."; mooney_rivlin: C10, C01; both with nu or D1 = "... 1/Pa"

    [viscoelastic]                         # optional: without it the material is elastic
    moduli = "long_term"                   # instantaneous | long_term (required)
    g      = [0.05, 0.02]
    k      = [0.0, 0.0]                    # optional, default zeros
    tau    = ["0.05 s", "0.5 s"]
"""
from __future__ import annotations

from typing import Annotated, Literal, Union

from pydantic import Field, ValidationInfo, field_validator

from fingersim.case.fields import Quantity, Real, Text
from fingersim.case.section import Section

GRADES = ("measured", "fitted", "literature", "substitute")
MODELS = ("ogden", "neo_hooke", "mooney_rivlin")

Pressure = Quantity("pressure")
Compliance = Quantity("compliance", ge=0)


def _one_of_nu_or(d, info: ValidationInfo, d_key: str):
    """Compressibility is given once: nu or the compliance (validated after nu)."""
    if "nu" in info.data and (info.data["nu"] is None) == (d is None):
        raise ValueError(f"give exactly one of nu or {d_key}")
    return d


class OgdenSpec(Section):
    """``[hyperelastic]`` of an Ogden material (Abaqus' form): N terms mu_i [Pa], alpha_i [-]."""

    model: Literal["ogden"]
    mu: list[Pressure] = Field(..., min_length=1, description="mu_i [Pa]")
    alpha: list[Real] = Field(..., min_length=1, description="alpha_i [-]")
    nu: Real | None = Field(None, description="initial Poisson's ratio [-] (or D)")
    D: list[Compliance] | None = Field(None, min_length=1, description="compliances D_i [1/Pa] (or nu)")

    @field_validator("D")
    @classmethod
    def _compressibility(cls, d, info: ValidationInfo):
        return _one_of_nu_or(d, info, "D")


class _NuOrD1(Section):
    """Compressibility of the one-term forms: nu [-], or the compliance D1 [1/Pa]."""

    nu: Real | None = None
    D1: Compliance | None = None

    @field_validator("D1")
    @classmethod
    def _compressibility(cls, d, info: ValidationInfo):
        return _one_of_nu_or(d, info, "D1")


class NeoHookeSpec(_NuOrD1):
    """``[hyperelastic]`` of a neo-Hookean material: C10 [Pa] (mu = 2 C10)."""

    model: Literal["neo_hooke"]
    C10: Pressure


class MooneyRivlinSpec(_NuOrD1):
    """``[hyperelastic]`` of a Mooney-Rivlin material: C10, C01 [Pa]."""

    model: Literal["mooney_rivlin"]
    C10: Pressure
    C01: Pressure


Hyperelastic = Annotated[Union[OgdenSpec, NeoHookeSpec, MooneyRivlinSpec], Field(discriminator="model")]


class ViscoelasticSpec(Section):
    """``[viscoelastic]``: a Prony series on the hyperelastic law (g_i, k_i [-], tau_i [s])."""

    moduli: Literal["instantaneous", "long_term"]
    g: list[Real] = Field(..., min_length=1)
    k: list[Real] | None = None
    tau: list[Quantity("time")] = Field(..., min_length=1)


class MaterialFile(Section):
    """A material file."""

    name: Text | None = Field(None, description="default: the file's stem")
    title: Text | None = Field(None, description="default: the name")
    grade: Literal[GRADES] = Field(..., description="how good the numbers are")
    source: Text = Field(..., description="where the numbers come from")
    notes: Text = ""
    hyperelastic: Hyperelastic
    viscoelastic: ViscoelasticSpec | None = None

    @field_validator("source")
    @classmethod
    def _said(cls, v: str) -> str:
        if not v.strip():
            raise ValueError("a non-empty text saying where the numbers come from")
        return v.strip()

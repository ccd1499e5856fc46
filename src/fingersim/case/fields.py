"""Field types of the validated files (cases, sweeps, materials): a quantity with a unit, parsed to
SI at validation, and plain values that are what they say.

``Quantity("force", gt=0)`` is an annotated float: the file gives ``"340 gf"``, the model sees
``3.334261`` (newtons). The dimension is kept in the field's metadata so that ``fingersim show``
can print every resolved value with its SI unit and a sweep can check a value's unit.

Plain values are strict, because TOML is typed and a file that says ``mu = true`` or
``rows = "3"`` has a mistake in it: :data:`Real` takes an integer or a float (never a boolean or
a string), :data:`Integer` an integer, :data:`Flag` a boolean, :data:`Text` a string. Every number
must be finite (``mu = inf``, ``mu = nan`` are errors) unless its field says otherwise.

From Python, values are changed through the validation too (:class:`fingersim.case.section.Section`):
there, under the :data:`SI` validation context, a plain number given for a quantity is taken in SI.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import Annotated, Any

from pydantic import AfterValidator, BeforeValidator, ValidationInfo

from fingersim.errors import CaseError
from fingersim.units import DIMENSIONS, parse_quantity

SI = {"si": True}
"""Validation context under which a plain number given for a quantity is already in SI."""


@dataclass(frozen=True)
class Dim:
    """Metadata marker: the physical dimension of a float field and its bounds (in SI)."""

    dimension: str
    gt: float | None = None
    ge: float | None = None
    le: float | None = None

    @property
    def unit(self) -> str:
        return DIMENSIONS[self.dimension][0]

    def check(self, x: float) -> float:
        u = self.unit
        if self.gt is not None and not x > self.gt:
            raise ValueError(f"must be > {self.gt:g} {u}")
        if self.ge is not None and not x >= self.ge:
            raise ValueError(f"must be >= {self.ge:g} {u}")
        if self.le is not None and not x <= self.le:
            raise ValueError(f"must be <= {self.le:g} {u}")
        return x


def _in_si(info: ValidationInfo | None) -> bool:
    return bool(info is not None and info.context and info.context.get("si"))


def _is_number(value: object) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def Quantity(dimension: str, *, gt: float | None = None, ge: float | None = None,
             le: float | None = None) -> Any:
    """An annotated float field that must be given with a unit of ``dimension``."""
    dim = Dim(dimension, gt, ge, le)

    def parse(value: object, info: ValidationInfo) -> float:
        if _in_si(info) and _is_number(value):
            x = float(value)
            if not math.isfinite(x):
                raise ValueError(f"a finite {dimension} [{dim.unit}]")
        else:
            try:
                x = parse_quantity(value, dimension, "")
            except CaseError as err:
                raise ValueError(err.allowed) from None
        return dim.check(x)

    return Annotated[float, BeforeValidator(parse), dim]


def dim_of(field_info) -> Dim | None:
    for m in field_info.metadata:
        if isinstance(m, Dim):
            return m
    return None


def _real(value: object) -> float:
    if not _is_number(value):
        kind = "true/false" if isinstance(value, bool) else type(value).__name__
        raise ValueError(f"a number, not {kind} (write 1.5, not \"1.5\" or true)")
    x = float(value)
    if not math.isfinite(x):
        raise ValueError("a finite number")
    return x


def _integer(value: object) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        kind = "true/false" if isinstance(value, bool) else type(value).__name__
        raise ValueError(f"an integer, not {kind}")
    return value


def _flag(value: object) -> bool:
    if not isinstance(value, bool):
        raise ValueError("true or false")
    return value


def _text(value: object) -> str:
    if not isinstance(value, str):
        raise ValueError(f"a string, not {type(value).__name__}")
    return value


Real = Annotated[float, BeforeValidator(_real)]
"""A dimensionless number: an integer or a float, finite."""
Integer = Annotated[int, BeforeValidator(_integer)]
Flag = Annotated[bool, BeforeValidator(_flag)]
Text = Annotated[str, BeforeValidator(_text)]

_NAME = re.compile(r"\w[\w.+-]{0,119}")


def _case_name(v: str) -> str:
    if not _NAME.fullmatch(v) or v.endswith("."):
        raise ValueError("a name of letters, digits and _ . + - (at most 120, not starting with . or -, "
                         "not ending with .): it names the output directory")
    return v


CaseName = Annotated[str, BeforeValidator(_text), AfterValidator(_case_name)]
"""A case (or sweep) name: it names the output directory, so no slashes, no leading dot."""

Force = Quantity("force")
Length = Quantity("length")
Time = Quantity("time")

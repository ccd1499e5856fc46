"""The validated table of a file (a case, a sweep, a material), and its one-line errors.

A :class:`Section` refuses unknown keys, is immutable, and is only ever changed through the
validation: :meth:`Section.replace` sets fields by dotted path as a file would give them
(``case.replace({"contact.mu": 1.2, "integrator.dt": "0.05 ms"})``), and ``model_copy(update=...)``
validates its update too (there, under the SI context, a plain number for a quantity is in SI).
Either way ``mu = -1`` is refused, as it is in a file.
"""
from __future__ import annotations

from functools import lru_cache
from typing import Annotated, Any, Mapping, get_args, get_origin

from pydantic import BaseModel, ConfigDict, ValidationError
from pydantic_core import InitErrorDetails, PydanticCustomError

from fingersim.case.fields import SI
from fingersim.case.paths import resolve, set_value, to_document
from fingersim.errors import HIDDEN, CaseError


def _loc(loc: tuple, tags: frozenset = frozenset()) -> str:
    parts: list[str] = []
    key = None  # the last key kept
    for k, item in enumerate(loc):
        if isinstance(item, int):
            parts.append(f"[{item}]")
        elif "[" in item or item in ("str", "int", "float", "list", "tuple", "none", "bool") or \
                (k > 0 and (item in tags or (key, item) in tags)):
            continue  # a union member tag, not a key
        else:
            parts.append(("." if parts else "") + item)
            key = item
    return "".join(parts)


def validation_error(err: ValidationError, prefix: str = "", where: str = "<case>",
                     tags: frozenset = frozenset()) -> CaseError:
    """The first (most specific) error of a pydantic ValidationError as a one-line CaseError.

    ``prefix`` goes before the dotted field (``"gls40_silicone.toml: "``); ``where`` names an error
    of the whole document; ``tags`` are the tags of discriminated unions (not keys of the file).
    An unknown key is named, its value never echoed (it may be anything)."""
    errors = err.errors(include_url=False)
    # With unions pydantic reports one error per member: the most specific one is the deepest.
    best = max(errors, key=lambda e: len([x for x in e["loc"] if not (isinstance(x, str) and "[" in x)]))
    field = prefix + (_loc(best["loc"], tags) or where)
    value = best.get("input")
    kind = best["type"]
    if kind in ("union_tag_invalid", "union_tag_not_found"):
        disc = best.get("ctx", {}).get("discriminator", "").strip("'") or "model"
        field = f"{field}.{disc}"
        if kind == "union_tag_not_found":
            return CaseError(field, None, "required key is missing")
        value = best.get("ctx", {}).get("tag", value)
        return CaseError(field, value, f"allowed: {best.get('ctx', {}).get('expected_tags', '')}")
    if kind == "extra_forbidden":
        return CaseError(field, HIDDEN, "unknown key")
    if kind == "missing":
        return CaseError(field, None, "required key is missing")
    msg = best["msg"]
    for head in ("Value error, ", "Assertion failed, "):
        msg = msg.removeprefix(head)
    if kind == "literal_error":
        msg = msg.replace("Input should be", "allowed:")
    for a, b in (("greater than or equal to", ">="), ("less than or equal to", "<="),
                 ("greater than", ">"), ("less than", "<")):
        msg = msg.replace(f"Input should be {a}", f"must be {b}")
    if kind in ("model_type", "dict_type", "model_attributes_type"):
        msg = "a table"
        value = type(value).__name__ if not isinstance(value, (str, int, float, bool)) else value
    return CaseError(field, value, msg)


@lru_cache(maxsize=None)
def union_tags(schema: type[BaseModel]) -> frozenset:
    """(key, tag) of every discriminated union in a schema, ``("indenter", "cylinder")``: in an
    error's location pydantic puts the member's tag after the union's key, and the tag is no key
    of the file (a key of the same name elsewhere, a sensor called "flat", is kept)."""
    return frozenset(_tags_in(schema, None, set()))


def _tags_in(annotation: Any, key: str | None, seen: set) -> set:
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        if annotation in seen:
            return set()
        seen.add(annotation)
        out: set = set()
        for name, info in annotation.model_fields.items():
            out |= _members_tags(name, info.annotation, info.discriminator) | _tags_in(info.annotation, name, seen)
        return out
    out = set()
    if get_origin(annotation) is Annotated:
        base, *meta = get_args(annotation)
        for m in meta:
            out |= _members_tags(key, base, getattr(m, "discriminator", None))
    for arg in get_args(annotation):
        out |= _tags_in(arg, key, seen)
    return out


def _members_tags(key: str | None, union: Any, discriminator: Any) -> set:
    if not isinstance(discriminator, str):
        return set()
    out = set()
    for member in get_args(union):
        info = getattr(member, "model_fields", {}).get(discriminator)
        if info is not None:
            out |= {(key, a) for a in get_args(info.annotation) if isinstance(a, str)}
    return out


def field_error(loc: tuple, value: Any, message: str) -> ValidationError:
    """An error of the field at ``loc`` (e.g. ``("integrator", "dt")``), to raise from a
    validator of the whole file: a cross-field rule blames the field the user should change."""
    template = message.replace("{", "{{").replace("}", "}}")
    return ValidationError.from_exception_data(
        "case", [InitErrorDetails(type=PydanticCustomError("value_error", template, {}), loc=loc, input=value)])


class Section(BaseModel):
    """A table of a validated file: unknown keys are errors; every change is validated."""

    model_config = ConfigDict(extra="forbid", frozen=True, validate_default=True, allow_inf_nan=False)

    def replace(self, changes: Mapping[str, Any] | None = None, /, **fields: Any):
        """A copy with the fields at the given dotted paths changed, validated as a file is.

        Values are given as in a file (``"0.05 ms"``, ``1.2``, ``"s3"``, a list for a list field:
        ``{"plate.time": ["0 s", "1 s"]}``); a plain number for a quantity is taken in SI.
        Raises CaseError naming the path."""
        changes = {**(changes or {}), **fields}
        doc = to_document(self)
        for path, value in changes.items():
            fp = resolve(self, path, path, whole=True)
            given, _ = fp.value(value, path, si_numbers=True)
            set_value(doc, fp.steps, given)
        try:
            return type(self).model_validate(doc)
        except ValidationError as err:
            raise validation_error(err, tags=union_tags(type(self))) from None

    def model_copy(self, *, update: Mapping[str, Any] | None = None, deep: bool = False):
        """pydantic's copy, but an ``update`` is validated (plain numbers for quantities in SI)."""
        if not update:
            return super().model_copy(deep=deep)
        data = {name: getattr(self, name) for name in type(self).model_fields}
        data.update(update)
        try:
            return type(self).model_validate(data, context=SI)
        except ValidationError as err:
            raise validation_error(err, tags=union_tags(type(self))) from None

"""Validated files: case files (TOML with a unit on every dimensional number, validated into SI),
the field-path toolkit and the one TOML reader and writer.

    case -> model -> engine -> results -> post -> API -> studies/CLI

Modules: :mod:`.fields` (field types), :mod:`.paths` (dotted paths, the case as a document,
``show``), :mod:`.section` (the validated table and its one-line errors), :mod:`.toml` (read and
write), :mod:`.lumped`, :mod:`.fe` and :mod:`.material` (the schemas), :mod:`.io` (load a case file).
"""
from fingersim.case.fe import FECase
from fingersim.case.io import (
    case_hash,
    load_case,
    parse_case,
    resolve_case_path,
    shipped_case_names,
    shipped_case_path,
)
from fingersim.case.lumped import LumpedCase
from fingersim.case.paths import resolved_lines, to_document

__all__ = [
    "FECase",
    "LumpedCase",
    "case_hash",
    "load_case",
    "parse_case",
    "resolve_case_path",
    "resolved_lines",
    "shipped_case_names",
    "shipped_case_path",
    "to_document",
]

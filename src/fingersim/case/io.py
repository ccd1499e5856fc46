"""Case files: TOML -> a validated case, with one-line errors; the shipped cases; the case hash."""
from __future__ import annotations

import hashlib
import json
from importlib import resources
from pathlib import Path
from typing import Any

from pydantic import BaseModel, ValidationError

from fingersim.case.fe import FECase
from fingersim.case.lumped import LumpedCase
from fingersim.case.section import union_tags, validation_error
from fingersim.case.toml import read_toml
from fingersim.errors import CaseError

ENGINES: dict[str, type[BaseModel]] = {"lumped": LumpedCase, "fe": FECase}
CASE_KEYS = frozenset().union(*(cls.model_fields for cls in ENGINES.values()))
# what marks a document as a case: the engine, or one of the cases' tables (name and description
# are words any file may hold)
CASE_MARKS = frozenset({"engine"} | {k for k in CASE_KEYS if k not in ("name", "description")})


def parse_case(data: dict[str, Any], source: str = "<dict>") -> BaseModel:
    """Validate a case given as a dict (as read from TOML). Raises CaseError."""
    if not isinstance(data, dict):
        raise CaseError("case", type(data).__name__, "a table of case keys")
    engine = data.get("engine", "lumped")
    if engine not in ENGINES:
        raise CaseError("engine", engine, f"allowed: {', '.join(ENGINES)}")
    try:
        return ENGINES[engine].model_validate(data)
    except ValidationError as err:
        raise validation_error(err, tags=union_tags(ENGINES[engine])) from None


def check_case_document(doc: dict[str, Any], path: str) -> None:
    """A document that is no case at all (empty, or with neither ``engine`` nor any of a case's
    tables) is refused as a whole, naming the file only: its content is never echoed (it may be
    anything, someone's credentials say). In a document that is a case an unknown key is named,
    its value never shown (:func:`fingersim.case.section.validation_error`)."""
    if not doc:
        raise CaseError("case file", path, "is empty (`fingersim show CASE --toml` prints a complete case to "
                        "start from)")
    if not set(doc) & CASE_MARKS:
        raise CaseError("case file", path, f"not a case file: it has neither engine nor any of a case's tables "
                        f"({', '.join(sorted(CASE_MARKS - {'engine'}))})")


def document_kind(doc: dict[str, Any]) -> str:
    """What a fingersim TOML document is, read off its top-level keys: ``"sweep"`` (``base`` or
    ``vary``), ``"material"`` (a ``[hyperelastic]`` table), ``"fit"`` (``[markers]``), else ``"case"``."""
    if "vary" in doc or "base" in doc:
        return "sweep"
    if "hyperelastic" in doc:
        return "material"
    if "markers" in doc:
        return "fit"
    return "case"


def load_case(path: str | Path) -> BaseModel:
    """Read and validate a TOML case file. Raises CaseError (one line) on any bad input."""
    doc = read_toml(path, "case file")
    check_case_document(doc, str(path))
    return parse_case(doc, str(path))


def shipped_case_names() -> list[str]:
    root = resources.files("fingersim") / "data" / "cases"
    return sorted(p.name.removesuffix(".toml") for p in root.iterdir() if p.name.endswith(".toml"))


def shipped_case_path(name: str) -> Path:
    root = resources.files("fingersim") / "data" / "cases"
    p = Path(str(root / f"{name}.toml"))
    if "/" in name or "\\" in name or not p.is_file():
        raise CaseError("case", name, f"no such file, and not a shipped case; shipped: {', '.join(shipped_case_names())}")
    return p


def resolve_case_path(arg: str | Path) -> Path:
    """A path, or the name of a shipped case."""
    p = Path(arg)
    if p.exists() or p.suffix == ".toml" or "/" in str(arg):
        return p
    return shipped_case_path(str(arg))


def case_hash(case: BaseModel) -> str:
    """SHA-256 of the resolved (SI) case: two files that mean the same run hash the same."""
    blob = json.dumps(case.model_dump(mode="json"), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(blob.encode()).hexdigest()


__all__ = ["ENGINES", "case_hash", "check_case_document", "document_kind", "load_case", "parse_case",
           "resolve_case_path", "shipped_case_names", "shipped_case_path"]

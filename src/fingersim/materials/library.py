"""Material parameter sets as data: one TOML file per material, with its source and a grade.

The file format is the schema :class:`fingersim.case.material.MaterialFile` (units on every
dimensional number, unknown keys are errors). This module finds a material by name or path, reads
it with the one TOML reader, validates it, and builds its law: an :class:`Ogden`, or a
:class:`Prony` on one. Every error is a :class:`fingersim.errors.CaseError` whose field names the
file and the key, e.g. ``gls40_silicone.toml: viscoelastic.tau[1]``. A file that is no material
file at all (it has no ``[hyperelastic]`` table) is refused by its path alone: its content is
never echoed.
"""
from __future__ import annotations

import logging
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

from pydantic import ValidationError

from fingersim.case.material import GRADES, MODELS, MaterialFile, MooneyRivlinSpec, NeoHookeSpec
from fingersim.case.section import validation_error
from fingersim.case.toml import read_toml
from fingersim.errors import CaseError
from fingersim.materials.hyperelastic import Ogden
from fingersim.materials.viscoelastic import Prony

log = logging.getLogger(__name__)

__all__ = ["GRADES", "MaterialInfo", "list_materials", "load_material", "load_material_info", "shipped_dir"]


def shipped_dir() -> Path:
    """The folder of the shipped material files."""
    return Path(str(resources.files("fingersim") / "data" / "materials"))


@dataclass(frozen=True)
class MaterialInfo:
    name: str
    title: str
    grade: str
    model: str    # e.g. "Prony(3 terms) on Ogden(N=2)"
    source: str
    path: Path


def list_materials() -> list[MaterialInfo]:
    """The shipped materials, sorted by name (each file is parsed and validated)."""
    out = []
    for path in sorted(shipped_dir().glob("*.toml")):
        meta, law = _load(path)
        out.append(MaterialInfo(meta["name"], meta["title"], meta["grade"], _describe(law),
                                meta["source"], path))
    return out


def load_material(name_or_path: str | Path) -> Prony | Ogden:
    """A shipped material by name (``"gls40_silicone"``) or any material file by path."""
    path = _resolve(name_or_path)
    return _load(path)[1]


def load_material_info(name_or_path: str | Path) -> tuple[MaterialInfo, Prony | Ogden]:
    path = _resolve(name_or_path)
    meta, law = _load(path)
    return MaterialInfo(meta["name"], meta["title"], meta["grade"], _describe(law), meta["source"], path), law


# ----------------------------------------------------------------------------------------------


def _resolve(name_or_path: str | Path) -> Path:
    p = Path(name_or_path)
    if p.suffix == ".toml" or p.exists():
        if not p.is_file():
            raise CaseError("material", str(name_or_path), "an existing material file (.toml)")
        return p
    cand = shipped_dir() / f"{name_or_path}.toml"
    if cand.is_file():
        return cand
    names = ", ".join(sorted(q.stem for q in shipped_dir().glob("*.toml")))
    raise CaseError("material", str(name_or_path), f"a material file or one of: {names}")


def _describe(law) -> str:
    if isinstance(law, Prony):
        return f"Prony({law.n_terms} terms, {law.moduli} moduli) on Ogden(N={law.base.n_terms})"
    return f"Ogden(N={law.n_terms})"


def _label(path: Path) -> str:
    try:
        if path.resolve().parent == shipped_dir().resolve():
            return path.name
    except OSError:
        pass
    return str(path)


def read_material_file(path: Path) -> MaterialFile:
    """The validated material file at ``path`` (CaseError naming the file and the key)."""
    label = _label(path)
    doc = read_toml(path, "material file")
    if not isinstance(doc.get("hyperelastic"), dict):
        raise CaseError("material file", label, "not a material file: it has no [hyperelastic] table "
                        "(see docs/fe.md for the format)")
    try:
        return MaterialFile.model_validate(doc)
    except ValidationError as err:
        raise validation_error(err, prefix=f"{label}: ", where="<file>", tags=frozenset(MODELS)) from None


def _load(path: Path):
    label = _label(path)
    spec = read_material_file(path)
    meta = {"name": spec.name or path.stem, "title": spec.title or spec.name or path.stem,
            "grade": spec.grade, "source": spec.source}

    def err(key: str, value, allowed: str) -> CaseError:
        return CaseError(f"{label}: {key}", value, allowed)

    base = _hyperelastic(spec.hyperelastic, lambda k, v, a: err(f"hyperelastic.{k}", v, a))
    if spec.viscoelastic is None:
        log.debug("material %s: %s, grade %s", meta["name"], _describe(base), spec.grade)
        return meta, base
    v = spec.viscoelastic
    try:
        law = Prony(base=base, g=tuple(v.g), k=None if v.k is None else tuple(v.k), tau=tuple(v.tau),
                    moduli=v.moduli)
    except CaseError as exc:
        raise _rewrap(exc, lambda k, val, a: err(f"viscoelastic.{k}", val, a)) from None
    log.debug("material %s: %s, grade %s", meta["name"], _describe(law), spec.grade)
    return meta, law


def _rewrap(exc: CaseError, err, prefix_map: dict[str, str] | None = None) -> CaseError:
    key = exc.field
    if prefix_map:
        for a, b in prefix_map.items():
            if key == a or key.startswith(a + "["):
                key = b + key[len(a):]
                break
    return err(key, exc.value, exc.allowed)


def _hyperelastic(h, err) -> Ogden:
    """The Ogden law of a validated ``[hyperelastic]`` table (neo-Hooke and Mooney-Rivlin are its
    special cases: mu = 2 C10, alpha = 2; and mu = (2 C10, 2 C01), alpha = (2, -2))."""
    if isinstance(h, NeoHookeSpec):
        mu, alpha, D = (2.0 * h.C10,), (2.0,), h.D1
        key_map = {"D[0]": "D1", "mu": "C10"}
    elif isinstance(h, MooneyRivlinSpec):
        mu, alpha, D = (2.0 * h.C10, 2.0 * h.C01), (2.0, -2.0), h.D1
        key_map = {"D[0]": "D1", "mu": "C10, C01"}
    else:
        mu, alpha, D = tuple(h.mu), tuple(h.alpha), h.D
        key_map = None
    try:
        if h.nu is not None:
            return Ogden.from_poisson(mu, alpha, h.nu)
        return Ogden(mu=mu, alpha=alpha, D=tuple(D) if isinstance(D, list) else (D,))
    except CaseError as exc:
        raise _rewrap(exc, err, key_map) from None

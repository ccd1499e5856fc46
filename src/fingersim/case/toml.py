"""The one TOML reader and the one TOML writer of fingersim's files (cases, sweeps, fits, materials).

Reading (:func:`read_toml`) turns every way a file can be unreadable into a one-line
:class:`~fingersim.errors.CaseError` naming the kind of file and its path: missing, a directory,
larger than :data:`MAX_BYTES`, binary (a NUL byte), not UTF-8, not TOML, or nested deeper than
:data:`MAX_DEPTH` tables/arrays (the standard library's parser recurses, and a 5000-level file
would end in a RecursionError). The messages never quote the file's content.

Writing (:func:`dumps`): the standard library reads TOML but does not write it. Enough TOML for
fingersim's documents: tables, arrays of tables, and arrays, inline tables and scalars (strings,
integers, floats, booleans) as values. Floats are written with ``repr`` so that they read back
exactly; strings as TOML basic strings with every control character escaped (a description with
a tab, a newline or a DEL still gives a valid file); keys that are not bare TOML keys
(``"loads[0].fx"``) are quoted. ``None`` values are left out (TOML has no null; an absent key
takes its default). Header lines become comments, with control characters replaced by spaces.
"""
from __future__ import annotations

import math
import re
import tomllib
from pathlib import Path
from typing import Any

from fingersim.errors import CaseError

MAX_BYTES = 16 * 2**20  # [bytes] no fingersim file is near this; a larger one is not ours
MAX_DEPTH = 32  # [-] nesting of tables and arrays; cases need 4

_BARE = re.compile(r"[A-Za-z0-9_-]+")
_ESCAPES = {"\b": "\\b", "\t": "\\t", "\n": "\\n", "\f": "\\f", "\r": "\\r", '"': '\\"', "\\": "\\\\"}
_NEEDS_ESCAPE = re.compile(r'[\x00-\x1f\x7f"\\]')
_NEEDS_ESCAPE_MULTILINE = re.compile(r'[\x00-\x08\x0b-\x1f\x7f"\\]')
_CONTROL = re.compile(r"[\x00-\x08\x0a-\x1f\x7f]")


# ---------------------------------------------------------------------------------------------
# reading
# ---------------------------------------------------------------------------------------------

def read_toml(path: str | Path, what: str = "case file") -> dict[str, Any]:
    """The TOML document at ``path``. Raises a one-line CaseError naming ``what`` ("case file",
    "sweep file", "fit file", "material file") and the path."""
    path = Path(path)
    try:
        if path.is_dir():
            raise CaseError(what, str(path), "is a directory, not a file")
        with open(path, "rb") as fh:
            data = fh.read(MAX_BYTES + 1)
    except OSError as err:
        raise CaseError(what, str(path), f"cannot be read ({err.strerror or type(err).__name__})") from None
    if len(data) > MAX_BYTES:
        raise CaseError(what, str(path), f"larger than {MAX_BYTES // 2**20} MiB: not a {what}")
    return parse_toml(data, what, str(path))


def parse_toml(data: bytes | str, what: str = "case file", label: str = "<text>") -> dict[str, Any]:
    """A TOML document from bytes or text, with the errors of :func:`read_toml`."""
    if isinstance(data, bytes):
        if b"\x00" in data:
            raise CaseError(what, label, f"a binary file, not a {what} (TOML text)")
        try:
            text = data.decode("utf-8")
        except UnicodeDecodeError as err:
            raise CaseError(what, label, f"not UTF-8 text (byte {err.start}): a {what} is TOML in UTF-8") from None
    else:
        text = data
    if text.startswith("\ufeff"):
        text = text[1:]  # a byte-order mark, as some editors write
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise CaseError(what, label, f"not valid TOML ({err})") from None
    except RecursionError:
        raise CaseError(what, label, f"nested deeper than {MAX_DEPTH} levels: not a {what}") from None
    if _depth(doc) > MAX_DEPTH:
        raise CaseError(what, label, f"nested deeper than {MAX_DEPTH} levels: not a {what}")
    return doc


def _depth(value: Any) -> int:
    """Nesting depth of tables and arrays, without recursion."""
    deepest = 0
    stack = [(value, 0)]
    while stack:
        v, d = stack.pop()
        if isinstance(v, dict):
            items = v.values()
        elif isinstance(v, list):
            items = v
        else:
            continue
        d += 1
        deepest = max(deepest, d)
        if d > MAX_DEPTH:
            return d
        stack.extend((x, d) for x in items)
    return deepest


# ---------------------------------------------------------------------------------------------
# writing
# ---------------------------------------------------------------------------------------------

def _esc(m: re.Match) -> str:
    c = m.group(0)
    return _ESCAPES.get(c) or f"\\u{ord(c):04x}"


def _string(s: str, multiline: bool = False) -> str:
    """A TOML basic string; with ``multiline`` and a newline in ``s``, a multi-line basic string
    (newlines and tabs kept as they are, every other control character and every quote escaped)."""
    if multiline and "\n" in s:
        return '"""\n' + _NEEDS_ESCAPE_MULTILINE.sub(_esc, s) + '"""'
    return '"' + _NEEDS_ESCAPE.sub(_esc, s) + '"'


def _key(k: str) -> str:
    return k if _BARE.fullmatch(k) else _string(k)


def _scalar(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return _string(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_scalar(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{_key(k)} = {_scalar(x)}" for k, x in v.items() if x is not None) + "}"
    raise TypeError(f"cannot write {type(v).__name__} {v!r} as TOML")


def _is_table_array(v: Any) -> bool:
    return isinstance(v, list) and len(v) > 0 and all(isinstance(x, dict) for x in v)


def dumps(data: dict, header: str = "") -> str:
    """``data`` as TOML text, with ``header`` as leading comment lines."""
    lines = []
    for h in header.splitlines() if header else ():
        h = _CONTROL.sub(" ", h).rstrip()
        lines.append(f"# {h}" if h else "#")
    _emit(data, [], lines)
    return "\n".join(lines).strip("\n") + "\n"


def _emit(table: dict, prefix: list[str], lines: list[str]) -> None:
    table = {k: v for k, v in table.items() if v is not None}
    for k, v in table.items():
        if isinstance(v, str):
            lines.append(f"{_key(k)} = {_string(v, multiline=True)}")
        elif not (isinstance(v, dict) or _is_table_array(v)):
            lines.append(f"{_key(k)} = {_scalar(v)}")
    for k, v in table.items():
        path = prefix + [_key(k)]
        if isinstance(v, dict):
            lines.append("")
            lines.append(f"[{'.'.join(path)}]")
            _emit(v, path, lines)
        elif _is_table_array(v):
            for item in v:
                lines.append("")
                lines.append(f"[[{'.'.join(path)}]]")
                _emit(item, path, lines)

"""The two failures a user can meet: a bad case (their input) and a numerical failure (ours)."""
from __future__ import annotations

MAX_SHOWN = 80  # [characters] of a value quoted in an error message


def shown(value: object, limit: int = MAX_SHOWN) -> str:
    """``repr(value)`` on one line, cut to ``limit`` characters (a 50 MB value is not echoed whole)."""
    text = repr(value)
    if len(text) > limit:
        text = f"{text[:limit - 20]}... ({len(text)} characters)"
    return text


class _Hidden:
    def __repr__(self) -> str:
        return "<not shown>"


HIDDEN = _Hidden()
"""The value of a CaseError that must not be echoed (an unknown key's value: it may be anything)."""


class CaseError(ValueError):
    """Invalid input: names the field, its value and what is allowed (one line)."""

    def __init__(self, field: str, value: object, allowed: str):
        self.field = field
        self.value = value
        self.allowed = allowed
        one_line = " ".join(str(allowed).split())
        name = " ".join(str(field).split())
        if len(name) > 2 * MAX_SHOWN:
            name = f"{name[:2 * MAX_SHOWN - 20]}... ({len(name)} characters)"
        if value is HIDDEN:
            super().__init__(f"{name}: {one_line}")
        else:
            super().__init__(f"{name} = {shown(value)}: {one_line}")


class SimulationError(RuntimeError):
    """A numerical failure, or a run stopped by a guard. ``partial`` is the engine's output up to
    the last good step (see :mod:`fingersim.engine.output`), so the caller can write it."""

    def __init__(self, message: str, *, time: float | None = None, partial=None):
        self.time = time
        self.partial = partial
        super().__init__(message)

"""``fingersim compensate``: undo the skin's delay on a sensor's strain in an FE history.csv.

A thin wrapper over :mod:`fingersim.sensing.compensate` (imported inside the command, so that
``fingersim --help`` stays fast). The filter runs at a uniform step: an FE history's increments
are not uniform (CETOL), so a history with non-uniform steps is resampled to its smallest step by
linear interpolation, and the summary line says so. The filter is exact for a strain linear over
each step, which is what the linear interpolation between the FE's increments is: the resampling
adds no error of its own beyond that reading of the history. Exit codes: 0 done, 2 bad input (one
line naming the field, its value and what is allowed; nothing written).
"""
from __future__ import annotations

import csv
import io
import math
from pathlib import Path
from typing import Optional

import typer

from fingersim.cli.common import fail_input as _fail_input, say
from fingersim.errors import CaseError
from fingersim.units import parse_quantity

TIME = "time [s]"
MAX_SAMPLES = 10_000_000  # a resampled history longer than this is refused (80 MB per column)
UNIFORM = 1e-6  # steps within this fraction of their mean are uniform (repr-written times are exact)


def _base(name: str) -> tuple[str, str]:
    """``("LE22_surface", "-")`` of ``"LE22_surface [-]"``; no unit: ``(name, "")``."""
    if name.endswith("]") and " [" in name:
        base, unit = name[:-1].split(" [", 1)
        return base, unit
    return name, ""


def read_columns(path: Path, column: str):
    """(time, values, the column's full name) of ``column`` (full name or name without unit)."""
    label = path.name
    if not path.is_file():
        raise CaseError("HISTORY", str(path), "an existing history.csv file (of an FE run)")
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError):
        raise CaseError("HISTORY", str(path), "a readable CSV text file (an FE run's history.csv)") from None
    rows = csv.reader(io.StringIO(text))
    header = next(rows, None)
    if not header or TIME not in header:
        raise CaseError("HISTORY", str(path), f"a CSV file whose header has a '{TIME}' column (an FE run's "
                        "history.csv)")
    names = {n: n for n in header}
    names.update({_base(n)[0]: n for n in header if _base(n)[0] not in names})
    if column not in names or names[column] == TIME:
        avail = ", ".join(_base(n)[0] for n in header if n != TIME)
        if len(avail) > 300:
            avail = avail[:297] + "..."
        raise CaseError("--column", column, f"a column of {label}: {avail}")
    full = names[column]
    it, ic = header.index(TIME), header.index(full)
    t, v = [], []
    for k, row in enumerate(rows, start=2):
        if not row:
            continue
        try:
            a, b = float(row[it]), float(row[ic])
        except (IndexError, ValueError):
            bad = row[it] if len(row) <= ic else row[ic]
            raise CaseError(f"{label}: line {k}", bad[:40], f"a number in '{TIME}' and '{full}'") from None
        if not (math.isfinite(a) and math.isfinite(b)):
            raise CaseError(f"{label}: line {k}", f"{a!r}, {b!r}", f"finite numbers in '{TIME}' and '{full}'")
        t.append(a)
        v.append(b)
    if len(t) < 2:
        raise CaseError("HISTORY", str(path), "at least two rows of data")
    return t, v, full


def compensate(
        history: Path = typer.Argument(..., help="an FE run's history.csv"),
        material: str = typer.Option(..., "--material", "-m", help="the skin: a library material with a Prony "
                                     "series (see `fingersim materials`) or a material file"),
        column: str = typer.Option(..., "--column", "-c", help="the sensor's column, e.g. LE22_surface (with or "
                                   "without its unit)"),
        gain: float = typer.Option(1.0, "--gain", help="static gain (1: the long-term elastic strain; a calibrated "
                                   "gain maps it to the surface load, see docs/sensing.md)"),
        tau_r: str = typer.Option("0 s", "--tau-r", help="time constant of the output's low-pass, with its unit, "
                                  "e.g. \"5 ms\" (0: none)"),
        unit: Optional[str] = typer.Option(None, "--unit", help="unit of the compensated column [default: the "
                                           "input column's; with a calibrated --gain the load's, e.g. N]"),
        out: Path = typer.Option(..., "--out", "-o", help="the output CSV file (written atomically)")) -> None:
    """Compensate the skin's delay on a sensor's column: write the time, the column and its undelayed estimate."""
    # lazy: numpy, numba and the materials (`import fingersim.sensing` adds 0.15-0.3 s to the
    # CLI's 0.5 s start, measured on the 2-core machine); `fingersim --help` needs none of it
    import numpy as np
    from fingersim.results.io import write_text
    from fingersim.sensing.compensate import Compensator

    try:
        if not (math.isfinite(gain) and gain != 0.0):
            raise CaseError("--gain", gain, "a finite, non-zero number")
        tr = parse_quantity(tau_r, "time", "--tau-r")
        if tr < 0.0:
            raise CaseError("--tau-r", tau_r, "a time constant >= 0, e.g. \"5 ms\" (0: no low-pass)")
        if unit is not None and (not unit.strip() or any(ch in unit for ch in "[],\n\r\"")):
            raise CaseError("--unit", unit, "a unit name without brackets, commas or quotes, e.g. N")
        if out.is_dir():
            raise CaseError("--out", str(out), "a file path (OUT.csv), not a directory")
        if out.exists() and history.exists() and out.resolve() == history.resolve():
            raise CaseError("--out", str(out), "a file other than the history it reads")
        t_list, v_list, full = read_columns(history, column)
        t, v = np.array(t_list), np.array(v_list)
        dts = np.diff(t)
        if not (dts > 0.0).all():
            k = int(np.argmin(dts > 0.0))
            raise CaseError(f"{history.name}: {TIME}", f"{t[k + 1]!r} after {t[k]!r}", "strictly increasing times")
        span = t[-1] - t[0]
        note = ""
        if dts.max() - dts.min() <= UNIFORM * dts.mean():
            dt = span / (len(t) - 1)
        else:
            m = math.ceil(span / dts.min() * (1.0 - 1e-12)) + 1
            if m > MAX_SAMPLES:
                raise CaseError(f"{history.name}: {TIME}", f"steps {dts.min():.3g} s to {dts.max():.3g} s",
                                f"steps whose smallest resamples the {span:.3g} s history to at most "
                                f"{MAX_SAMPLES:.0e} samples")
            tn = t[0] + span * np.arange(m) / (m - 1)
            tn[-1] = t[-1]
            note = f", resampled from {len(t)} non-uniform samples ({dts.min():.3g} s to {dts.max():.3g} s steps)"
            v = np.interp(tn, t, v)
            t = tn
            dt = span / (m - 1)
        comp = Compensator(material, dt, gain=gain, tau_r=tr)
    except CaseError as err:
        _fail_input(err)
    y = comp.run(v)
    base, in_unit = _base(full)
    name = f"{base}_compensated [{unit if unit is not None else in_unit}]"
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow([TIME, full, name])
    for a, b, c in zip(t.tolist(), v.tolist(), y.tolist()):
        w.writerow([repr(a), repr(b), repr(c)])
    write_text(out, buf.getvalue())
    say(f"compensated {full} with {material} ({len(t)} samples at dt = {dt:.6g} s{note}; gain {gain:g}, "
        f"tau_r {tr:g} s; noise gain {comp.noise_gain:.4g}, high-frequency gain {comp.high_frequency_gain:.4g}): "
        f"wrote {out}")

"""The results table of a sweep: ``results.parquet`` and ``results.csv``, one row per finished run.

Columns, in this order:

==============================  ===============================================================
``run [-]``                     the point's index in the design (0-based)
``<path> [<unit>]``             each varied input, in SI (``loads[0].fx [N]``); names as given
``status``                      ``ok`` or ``failed``
``error``                       why it failed (empty when ok)
``case``                        the run case's name
``<metric> [<unit>]``           the run's ``summary.json``, flattened (``final_velocity [m/s]``,
                                ``sensors.surface.max_abs_LE22 [-]``); empty for failed runs
``engine_time [s]``             the engine's run: from the validated case to the summary
``write_time [s]``              writing the run's directory
``wall_time [s]``               the whole task on the worker
``worker``                      the Dask worker (``tcp://host:port``; ``local:<pid>`` in-process)
``case_hash``, ``run_dir``      the run's directory, relative to the sweep's output directory
``reused``                      true if the run was complete from an earlier sweep and not rerun
==============================  ===============================================================

Only finished runs are rows (a run that is still queued or running is not), in design order.
Both files are replaced atomically (written to a temporary name, then renamed), so a reader, or a
sweep stopped at any moment, sees a whole table. The Parquet file's metadata (key
``fingersim.sweep``) names the input columns and the unit of every column.
"""
from __future__ import annotations

import json
import re
from pathlib import Path
from typing import TYPE_CHECKING, Mapping

# Everything a table write needs is imported here, not on the first write: Ctrl-C during a
# sweep must not land inside an import that the final table write would then meet half done.
import pandas as pd
import pandas.io.formats.csvs  # noqa: F401 - DataFrame.to_csv imports it on first use
import pyarrow as pa
import pyarrow.pandas_compat  # noqa: F401 - Table.from_pandas imports it on first use
import pyarrow.parquet as pq
import pyarrow.vendored.version  # noqa: F401 - pyarrow's pandas check imports it on first use

from fingersim.results.io import atomic_path, write_text

if TYPE_CHECKING:  # pragma: no cover
    from fingersim.sweep.spec import SweepPlan

PARQUET = "results.parquet"
CSV = "results.csv"
META_KEY = b"fingersim.sweep"
TAIL = ("engine_time [s]", "write_time [s]", "wall_time [s]", "worker", "case_hash", "run_dir", "reused")
_UNIT = re.compile(r"^(.*) \[([^\]]*)\]$")


def unit_of(column: str) -> str:
    """``"final_velocity [m/s]"`` -> ``"m/s"``; ``""`` for a column without a unit."""
    m = _UNIT.match(column)
    return m.group(2) if m else ""


def rows(plan: "SweepPlan", records: Mapping[int, dict]) -> list[dict]:
    """One row per finished point (``records``: point index -> the run's record), design order."""
    out = []
    for i in sorted(records):
        rec = records[i]
        p = plan.points[i]
        row: dict = {"run [-]": i}
        for f in plan.fields:
            row[f.column] = p.inputs[f.text]
        row["status"] = rec["status"]
        row["error"] = rec.get("error", "")
        row["case"] = p.case.name
        for k, v in rec.get("metrics", {}).items():
            if k != "case":
                row[k] = v
        row["engine_time [s]"] = rec.get("engine_time")
        row["write_time [s]"] = rec.get("write_time")
        row["wall_time [s]"] = rec.get("wall_time")
        row["worker"] = rec.get("worker", "")
        row["case_hash"] = p.case_hash
        row["run_dir"] = rec.get("run_dir", "")
        row["reused"] = bool(rec.get("reused", False))
        out.append(row)
    return out


def frame(plan: "SweepPlan", records: Mapping[int, dict]) -> pd.DataFrame:
    """The table as a DataFrame, columns in the documented order."""
    rs = rows(plan, records)
    head = ["run [-]"] + [f.column for f in plan.fields] + ["status", "error", "case"]
    metrics: dict[str, None] = {}
    for r in rs:
        for k in r:
            if k not in head and k not in TAIL:
                metrics.setdefault(k, None)
    columns = head + list(metrics) + list(TAIL)
    df = pd.DataFrame(rs, columns=columns)
    return _coerce(df)


def _coerce(df: pd.DataFrame) -> pd.DataFrame:
    """Columns Parquet can store: a column mixing text and numbers becomes text."""
    for c in df.columns:
        if df[c].dtype == object:
            kinds = {type(v) for v in df[c] if v is not None and v == v}
            if str in kinds and len(kinds) > 1:
                df[c] = [None if v is None else str(v) for v in df[c]]
    return df


def write_table(plan: "SweepPlan", records: Mapping[int, dict], out: Path) -> pd.DataFrame:
    """Write ``results.parquet`` and ``results.csv`` in ``out`` (atomically); return the table."""
    df = frame(plan, records)
    meta = {"name": plan.name, "inputs": [f.column for f in plan.fields], "points": len(plan.points),
            "units": {c: unit_of(c) for c in df.columns if unit_of(c)}}
    table = pa.Table.from_pandas(df, preserve_index=False)
    table = table.replace_schema_metadata({**(table.schema.metadata or {}), META_KEY: json.dumps(meta).encode()})
    out = Path(out)
    with atomic_path(out / PARQUET) as tmp:
        pq.write_table(table, tmp)
    write_text(out / CSV, df.to_csv(index=False, lineterminator="\n"))
    return df


def read_table(out: Path) -> pd.DataFrame:
    """``results.parquet`` of a sweep directory."""
    return pd.read_parquet(Path(out) / PARQUET)


def read_meta(out: Path) -> dict:
    """The table's metadata: the sweep's name, its input columns, the unit of each column."""
    md = pq.read_schema(Path(out) / PARQUET).metadata or {}
    return json.loads(md.get(META_KEY, b"{}"))

"""Write the fingersim fit-format copies of the measured tables (``fit/*.csv``) from the originals.

The originals (copied verbatim from their sources; provenance in ``data_provenance.csv``) name
their units inside the column names (``P_nominal_MPa_exp``). ``fingersim fit material`` reads
CSV files whose header gives every column's unit in brackets (docs/fit.md), so this script
writes, for each table, one file with a ``test`` column::

    test [-],stretch [-],nominal_stress [MPa]

Only the measured values are copied (Treloar: ``P_nominal_MPa_exp``; Meunier: the digitised
rows and the zero-stress anchors the source inserts at stretch 1). Run it from anywhere:
``python data/measured/to_fingersim.py``; ``tests/unit/fit/test_measured_data.py`` checks that
the committed copies are what it writes.
"""
from __future__ import annotations

import csv
import io
from pathlib import Path

HERE = Path(__file__).resolve().parent
MODES = {"UT": "uniaxial", "ET": "equibiaxial", "PS": "planar"}
TABLES = {  # output -> (original, stress column, header comment)
    "treloar1944.csv": ("treloar1944_homogeneous.csv", "P_nominal_MPa_exp",
                        "Treloar (1944) vulcanised rubber, from treloar1944_homogeneous.csv (P_nominal_MPa_exp)"),
    "meunier2008_silicone.csv": ("meunier2008_silicone_homogeneous.csv", "P_nominal_MPa",
                                 "Meunier et al. (2008) unfilled silicone, from meunier2008_silicone_homogeneous.csv"),
}


def convert(original: Path, stress_column: str, comment: str) -> str:
    buf = io.StringIO()
    buf.write(f"# {comment}\n")
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["test [-]", "stretch [-]", "nominal_stress [MPa]"])
    with open(original, newline="", encoding="utf-8") as fh:
        for row in csv.DictReader(fh):
            w.writerow([MODES[row["mode"]], row["stretch"], row[stress_column]])
    return buf.getvalue()


def main() -> None:
    out = HERE / "fit"
    out.mkdir(exist_ok=True)
    for name, (orig, col, comment) in TABLES.items():
        (out / name).write_text(convert(HERE / orig, col, comment), encoding="utf-8")
        print(f"wrote {out / name}")


if __name__ == "__main__":
    main()

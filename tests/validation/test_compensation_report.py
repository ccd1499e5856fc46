"""The delay-compensation report against sensor depth, quick meshes (refinement halved), on the
17 s creep protocol: the table is complete and finite, and on the polyurethane (the slower skin)
the compensation shortens the recovery and the release delay inside the skin.

Measured, not asserted (the 1D filter against the 2D FE sensor, docs/sensing.md): on the bone
(5 mm) the compensated signal over-corrects the release (its recovery time grows from 0 to about
1 s), and 1 mm below the surface the compensated signal leads the load on the ramp by more than
the raw strain lags it; |t90 lag| falls at 2-4 mm only."""
import math

import pytest

from fingersim.studies.compensation import COLUMNS, compensation_report, write_report

pytestmark = pytest.mark.validate

MATERIALS = ("gls40_silicone", "poly74_45_polyurethane")
DEPTHS = (1, 2, 3, 4, 5)
INSIDE = (1, 2, 3, 4)  # [mm] sensors inside the skin, above the bone


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    out = tmp_path_factory.mktemp("compensation")
    rows = compensation_report(MATERIALS, "5 mm", DEPTHS, quick=True)
    return rows, write_report(rows, out)


def _by(rows, material):
    return {round(1e3 * r["depth"]): r for r in rows if r["material"] == material}


def test_one_row_per_material_and_depth_finite_and_written(report):
    rows, paths = report
    assert len(rows) == len(MATERIALS) * len(DEPTHS)
    assert sorted((r["material"], round(1e3 * r["depth"])) for r in rows) == sorted(
        (m, d) for m in MATERIALS for d in DEPTHS)
    for r in rows:
        # the sensor is where it was asked for: depth below the apex at y = 4 mm + 5 mm
        assert r["sensor_y"] == pytest.approx(9e-3 - r["depth"], abs=1e-9)
        for _, k in COLUMNS:
            if k in ("material", "calibration") or k.startswith("recovery_time_release"):
                continue  # the release reading may be None: not recovered within the run
            assert r[k] is not None and math.isfinite(r[k]), (r["material"], r["depth"], k, r[k])
    csv_path, png = paths
    assert len(csv_path.read_text().splitlines()) == 1 + len(rows)
    assert png.read_bytes()[:4] == b"\x89PNG"


def test_polyurethane_compensation_shortens_recovery_and_release_delay_inside_the_skin(report):
    rows, _ = report
    by = _by(rows, "poly74_45_polyurethane")
    for d in INSIDE:
        r = by[d]
        assert r["recovery_time_unload_start_raw"] > 0.5  # the raw strain recovers slowly (about 1 s)
        assert r["recovery_time_unload_start_compensated"] < r["recovery_time_unload_start_raw"], d
        assert abs(r["t10_lag_compensated"]) < abs(r["t10_lag_raw"]), d
        assert abs(r["t10_lag_compensated"]) < 0.1 < abs(r["t10_lag_raw"]), d


def test_polyurethane_compensation_shortens_the_loading_delay_at_mid_depth(report):
    rows, _ = report
    by = _by(rows, "poly74_45_polyurethane")
    for d in (2, 3, 4):
        assert abs(by[d]["t90_lag_compensated"]) < abs(by[d]["t90_lag_raw"]), d

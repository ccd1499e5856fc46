"""An FE case is checked before it runs: material and geometry (fingersim.model.fe.build.check_case),
through the API, ``fingersim validate`` and a sweep's validation, each error naming the field written."""
from __future__ import annotations

import pytest
from typer.testing import CliRunner

from fingersim.case import parse_case
from fingersim.cli import app
from fingersim.errors import CaseError
from fingersim.model.fe.build import build_mesh, check_case
from fingersim.sweep import load_sweep

runner = CliRunner()


@pytest.mark.parametrize("geometry, field", [
    ({"contact_size": "1e-12 m"}, "geometry.contact_size"),
    ({"bone_height": "1e308 m"}, "geometry.bone_height"),
    ({"refinement": 1e-9}, "geometry.refinement"),
])
def test_check_case_and_the_mesh_build_blame_the_geometry_field(geometry, field):
    case = parse_case({"engine": "fe", "geometry": geometry})
    for check in (check_case, build_mesh):
        with pytest.raises(CaseError) as exc:
            check(case)
        assert exc.value.field == field


def test_check_case_passes_a_good_case_and_leaves_a_mesh_file_to_its_reader():
    check_case(parse_case({"engine": "fe"}))
    # the parametric fields are not used with a mesh file: not checked here
    check_case(parse_case({"engine": "fe", "geometry": {"mesh_file": "x.msh", "contact_size": "1e-12 m"}}))


def test_validate_refuses_an_unmeshable_geometry(tmp_path):
    case = tmp_path / "tiny.toml"
    case.write_text('engine = "fe"\nname = "tiny"\n[geometry]\ncontact_size = "1e-12 m"\n')
    r = runner.invoke(app, ["validate", str(case)], env={"COLUMNS": "200"})
    assert r.exit_code == 2
    assert "geometry.contact_size" in r.output and "elements" in r.output


def test_a_sweep_point_with_an_unmeshable_geometry_is_refused_before_any_run(tmp_path):
    sweep = tmp_path / "sweep.toml"
    sweep.write_text('base = "skin_recovery_gls40_silicone_3mm"\n[vary]\n"geometry.refinement" = [1.0, 1e-9]\n')
    with pytest.raises(CaseError) as exc:
        load_sweep(sweep)
    assert exc.value.field == "geometry.refinement"
    assert "sweep point 1" in str(exc.value)

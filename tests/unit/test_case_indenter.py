"""The ``[indenter]`` section of an FE case: every shape validates into SI, every bad input is a
one-line error naming the field, the section round-trips through a case file, ``show`` prints it,
and the geometry built from it is the one the file describes."""
from __future__ import annotations

import copy
import math
import tomllib

import numpy as np
import pytest
from typer.testing import CliRunner

import fingersim as fs
from fingersim.case import case_hash, parse_case, to_document
from fingersim.case.paths import resolve
from fingersim.case.toml import dumps
from fingersim.cli import app
from fingersim.errors import CaseError
from fingersim.model.fe.indenters import (
    Braille,
    Cylinder,
    Flat,
    Grating,
    Profile,
    Wedge,
    indenter_from_case,
    touching_position,
)

runner = CliRunner()

SLIDE = {"normal": {"control": "force", "time": ["0 s", "1 s", "3 s"], "force": ["0 N", "2 N", "2 N"]},
         "tangential": {"control": "displacement", "time": ["0 s", "1 s", "3 s"],
                        "displacement": ["0 mm", "0 mm", "1.5 mm"]}}
SHAPES = {
    "flat": {"shape": "flat", "side": "above", "mu": 0.5},
    "cylinder": {"shape": "cylinder", "radius": "5 mm", "position": ["0 mm", "9.5 mm"], **SLIDE},
    "wedge": {"shape": "wedge", "angle": "60 deg", "tip_radius": "0.4 mm", "mu": 0.3},
    "braille": {"shape": "braille", "dots": 2, "mu": 0.8, "p0": "10 kPa", "n": 0.8, **SLIDE},
    "grating": {"shape": "grating", "wavelength": "1 mm", "amplitude": "0.1 mm", "extent": "5 mm"},
    "profile": {"shape": "profile", "x": ["-2 mm", "0 mm", "2 mm"], "y": ["0 mm", "0.3 mm", "0 mm"],
                "side": "above", "position": ["1 mm", "0 mm"], **SLIDE},
}


def fe_case(indenter: dict):
    return parse_case({"engine": "fe", "indenter": copy.deepcopy(indenter)})


def refused(indenter: dict, field: str, words: str = "") -> CaseError:
    with pytest.raises(CaseError) as ei:
        fe_case(indenter)
    err = ei.value
    assert err.field == field, str(err)
    assert words in str(err), str(err)
    assert "\n" not in str(err)
    return err


def test_every_shape_validates_into_si():
    c = {k: fe_case(v).indenter for k, v in SHAPES.items()}
    assert c["cylinder"].radius == pytest.approx(5e-3) and c["cylinder"].position == pytest.approx((0.0, 9.5e-3))
    assert c["wedge"].angle == pytest.approx(math.pi / 3) and c["wedge"].tip_radius == pytest.approx(4e-4)
    b = c["braille"]
    assert (b.dot_height, b.base_diameter, b.pitch, b.fillet_radius) == pytest.approx((0.48e-3, 1.44e-3, 2.34e-3, 0.1e-3))
    assert (b.dots, b.mu, b.p0, b.n) == (2, 0.8, pytest.approx(1e4), 0.8)
    assert b.tangential.amplitude == pytest.approx([0.0, 0.0, 1.5e-3]) and b.tangential.control == "displacement"
    g = c["grating"]
    assert (g.wavelength, g.amplitude, g.extent) == pytest.approx((1e-3, 1e-4, 5e-3))
    assert c["profile"].x == pytest.approx([-2e-3, 0.0, 2e-3]) and c["profile"].side == "above"


def test_defaults_leave_the_plate_cases_alone_and_press_like_the_plate():
    assert parse_case({"engine": "fe"}).indenter is None
    for name in fs.shipped_cases():  # the plate cases have no indenter; the indenter cases are named so
        case = fs.shipped_case(name)
        assert (getattr(case, "indenter", None) is None) == (not name.startswith("fingertip_")), name
    ind = fe_case({"shape": "flat"}).indenter
    assert (ind.side, ind.position, ind.mu, ind.p0, ind.n, ind.tangential) == ("above", None, 0.0, None, 1.0, None)
    plate = parse_case({"engine": "fe"}).plate
    assert ind.normal.control == "force"
    assert ind.normal.time == plate.time and ind.normal.force == plate.force


@pytest.mark.parametrize("indenter, field, words", [
    ({"shape": "flat", "mu": -0.1}, "indenter.mu", ">= 0"),
    ({"shape": "flat", "mu": "0.5"}, "indenter.mu", "a number"),
    ({"shape": "cylinder", "radius": "0 mm"}, "indenter.radius", "> 0"),
    ({"shape": "cylinder", "radius": "-5 mm"}, "indenter.radius", "> 0"),
    ({"shape": "cylinder", "radius": "5 N"}, "indenter.radius", "wrong dimension"),
    ({"shape": "cylinder"}, "indenter.radius", "required"),
    ({"shape": "braille", "base_diameter": "2.5 mm"}, "indenter.base_diameter", "wider than the pitch"),
    ({"shape": "braille", "dot_height": "0.8 mm"}, "indenter.dot_height", "half-disc"),
    ({"shape": "braille", "fillet_radius": "1 mm"}, "indenter.fillet_radius", "overlap"),
    ({"shape": "braille", "dots": 0}, "indenter.dots", ">= 1"),
    ({"shape": "grating", "wavelength": "1 mm", "amplitude": "0 mm", "extent": "5 mm"}, "indenter.amplitude", "> 0"),
    ({"shape": "grating", "wavelength": "1 mm", "amplitude": "-0.1 mm", "extent": "5 mm"}, "indenter.amplitude",
     "> 0"),
    ({"shape": "grating", "wavelength": "1 mm", "amplitude": "0.1 mm", "extent": "4 mm"}, "indenter.extent",
     "e.g. 0.003 m or 0.005 m"),
    ({"shape": "profile", "x": ["0 mm", "2 mm", "1 mm"], "y": ["0 mm", "1 mm", "0 mm"]}, "indenter.x[2]",
     "function of x"),
    ({"shape": "profile", "x": ["0 mm", "1 mm", "1 mm"], "y": ["0 mm", "1 mm", "0 mm"]}, "indenter.x[2]",
     "increase strictly"),
    ({"shape": "profile", "x": ["0 mm", "1 mm"], "y": ["0 mm"]}, "indenter.y", "at least 2"),
    ({"shape": "profile", "x": ["0 mm", "1 mm"], "y": ["0 mm", "1 mm", "2 mm"]}, "indenter.y", "3 values for 2"),
    ({"shape": "wedge", "angle": "180 deg", "tip_radius": "1 mm"}, "indenter.angle", "below 180 deg"),
    ({"shape": "wedge", "angle": "60", "tip_radius": "1 mm"}, "indenter.angle", "needs its unit"),
    ({"shape": "flat", "normal": {"control": "force", "time": ["0 s", "1 s"], "force": ["0 N", "1 N"],
                                  "displacement": ["0 mm", "-1 mm"]}}, "indenter.normal.displacement", "not both"),
    ({"shape": "flat", "tangential": {"control": "displacement", "time": ["0 s", "1 s"], "force": ["0 N", "1 N"],
                                      "displacement": ["0 mm", "1 mm"]}}, "indenter.tangential.force", "not both"),
    ({"shape": "flat", "tangential": {"control": "displacement", "time": ["0 s", "1 s"]}},
     "indenter.tangential.displacement", "needs a displacement table"),
    ({"shape": "flat", "tangential": {"time": ["0 s", "1 s"], "force": ["0 N", "1 N"]}},
     "indenter.tangential.control", "required"),
    ({"shape": "flat", "normal": {"control": "force", "time": ["0 s", "1 s"], "force": ["0 N", "-1 N"]}},
     "indenter.normal.force[1]", ">= 0 N"),
    ({"shape": "flat", "normal": {"control": "force", "time": ["0 s", "1 s"], "force": ["0 N", "0 N"]}},
     "indenter.normal.force", "never presses"),
    ({"shape": "flat", "normal": {"control": "displacement", "time": ["1 s", "2 s"],
                                  "displacement": ["0 mm", "1 mm"]}}, "indenter.normal.time[0]", "time 0 s"),
    ({"shape": "flat", "normal": {"control": "displacement", "time": ["0 s", "2 s", "2 s"],
                                  "displacement": ["0 mm", "1 mm", "1 mm"]}}, "indenter.normal.time[2]", "strictly"),
    ({"shape": "flat", "normal": {"control": "displacement", "time": ["0 s", "1 s"],
                                  "displacement": ["0 mm", "1 mm", "2 mm"]}}, "indenter.normal.displacement",
     "3 values for 2 times"),
    ({"shape": "flat", "n": 0.8}, "indenter.p0", "needs its reference pressure"),
    ({"shape": "flat", "n": 0.8, "p0": "0 Pa"}, "indenter.p0", "> 0"),
    ({"shape": "flat", "n": 0}, "indenter.n", "> 0"),
    ({"shape": "flat", "side": "left"}, "indenter.side", "allowed"),
    ({"shape": "flat", "position": ["1 mm"]}, "indenter.position[1]", "required"),
    ({"shape": "flat", "radius": "1 mm"}, "indenter.radius", "unknown key"),
    ({"shape": "sphere"}, "indenter.shape", "allowed: 'flat', 'cylinder', 'wedge', 'braille', 'grating', 'profile'"),
    ({"radius": "1 mm"}, "indenter.shape", "required"),
])
def test_a_bad_indenter_is_a_one_line_error_naming_the_field(indenter, field, words):
    refused(indenter, field, words)


def test_the_cli_refuses_a_bad_indenter_with_exit_2(tmp_path):
    for body, field in (('shape = "flat"\nmu = -1\n', "indenter.mu"),
                        ('shape = "cylinder"\nradius = "5 mm"\n[indenter.normal]\ncontrol = "displacement"\n'
                         'time = ["0 s", "1 s"]\ndisplacement = ["0 mm", "-1 mm"]\nforce = ["0 N", "1 N"]\n',
                         "indenter.normal.force")):
        path = tmp_path / "bad.toml"
        path.write_text(f'engine = "fe"\nname = "bad"\n[indenter]\n{body}')
        r = runner.invoke(app, ["validate", str(path)], env={"COLUMNS": "200"})
        assert r.exit_code == 2, r.output
        assert field in r.output and len(r.output.strip().splitlines()) == 1, r.output


@pytest.mark.parametrize("name", SHAPES)
def test_an_indenter_round_trips_through_a_case_file(name):
    case = fe_case(SHAPES[name])
    raw = to_document(case)
    assert case_hash(parse_case(copy.deepcopy(raw))) == case_hash(case)
    back = parse_case(tomllib.loads(dumps(raw, header="an indenter")))
    assert back == case and case_hash(back) == case_hash(case)


def test_replace_and_paths_reach_the_indenter_fields():
    case = fe_case(SHAPES["cylinder"])
    assert case.replace({"indenter.radius": "6 mm"}).indenter.radius == pytest.approx(6e-3)
    assert case.replace({"indenter.tangential.displacement[2]": "2 mm"}).indenter.tangential.displacement[2] == \
        pytest.approx(2e-3)
    with pytest.raises(CaseError) as ei:
        case.replace({"indenter.radius": "-1 mm"})
    assert ei.value.field == "indenter.radius"  # the union's tag is not a key
    with pytest.raises(CaseError) as ei:
        case.replace({"indenter.mu": -0.2})
    assert ei.value.field == "indenter.mu"
    fp = resolve(case, "indenter.radius", "vary")
    assert (fp.dimension, fp.column, fp.lower, fp.lower_strict) == ("length", "indenter.radius [m]", 0.0, True)
    assert resolve(case, "indenter.mu", "vary").lower == 0.0


def test_show_and_show_toml_print_the_indenter(tmp_path):
    path = tmp_path / "braille.toml"
    path.write_text('engine = "fe"\nname = "braille_press"\n[indenter]\nshape = "braille"\ndots = 2\nmu = 0.8\n'
                    '[indenter.tangential]\ncontrol = "force"\ntime = ["0 s", "2 s"]\nforce = ["0 N", "0.5 N"]\n')
    r = runner.invoke(app, ["show", str(path)], env={"COLUMNS": "200"})
    assert r.exit_code == 0, r.output
    for text in ("indenter.shape", "'braille'", "indenter.dot_height", "0.00048 m", "indenter.pitch", "0.00234 m",
                 "indenter.normal.force", "indenter.tangential.force", "[0, 0.5] N", "indenter.mu"):
        assert text in r.output, text
    r = runner.invoke(app, ["show", str(path), "--toml"], env={"COLUMNS": "200"})
    assert r.exit_code == 0, r.output
    doc = tomllib.loads(r.output)
    assert doc["indenter"]["shape"] == "braille" and doc["indenter"]["dot_height"] == "0.00048 m"
    assert "[indenter.normal]" in r.output and "[indenter.tangential]" in r.output
    assert case_hash(parse_case(doc)) == case_hash(fs.load_case(path))


def test_indenter_from_case_builds_the_shape_the_file_gives():
    surface = np.column_stack((np.linspace(-6e-3, 6e-3, 121), 8e-3 + 0.05 * np.linspace(-6e-3, 6e-3, 121) ** 2 / 1e-3))
    built = {k: indenter_from_case(fe_case(v).indenter, surface) for k, v in SHAPES.items()}
    assert type(built["flat"]) is Flat and built["flat"].side == "above"
    cyl = built["cylinder"]
    assert type(cyl) is Cylinder and cyl.radius == pytest.approx(5e-3)
    np.testing.assert_allclose(cyl.position, [0.0, 9.5e-3])
    w = built["wedge"]
    assert type(w) is Wedge and (w.angle, w.tip_radius) == pytest.approx((math.pi / 3, 4e-4))
    b = built["braille"]
    assert type(b) is Braille and b.dots == 2 and b.dot_height == pytest.approx(0.48e-3)
    g = built["grating"]
    assert type(g) is Grating and (g.wavelength, g.amplitude, g.extent) == pytest.approx((1e-3, 1e-4, 5e-3))
    p = built["profile"]
    assert type(p) is Profile and p.side == "above"
    np.testing.assert_allclose(p.position, [1e-3, 0.0])
    np.testing.assert_allclose(p.height(p.x), [0.0, 3e-4, 0.0], atol=1e-18)
    # without a position: just touching the skin (its lowest point here, side below)
    np.testing.assert_allclose(w.position, touching_position(w, surface))
    assert w.closest(surface).g.min() == pytest.approx(0.0, abs=1e-15)
    with pytest.raises(ValueError, match="position"):
        indenter_from_case(fe_case(SHAPES["wedge"]).indenter)


def test_a_key_named_like_a_shape_is_still_named_in_errors():
    """The union's tag is left out of an error's field only right after ``indenter``: a sensor
    called "cylinder" keeps its name."""
    with pytest.raises(CaseError) as ei:
        parse_case({"engine": "fe", "output": {"sensors": {"cylinder": ["1 mm", "2 N"]}}})
    assert ei.value.field == "output.sensors.cylinder[1]"

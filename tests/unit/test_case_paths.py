"""Field paths, the case written back as a case file, and the TOML writer."""
import copy
import tomllib

import pytest

import fingersim as fs
from fingersim.case import case_hash, parse_case
from fingersim.errors import CaseError
from fingersim.case.paths import parse_path, resolve, set_value, to_document
from fingersim.case.toml import dumps


@pytest.fixture(scope="module")
def lumped():
    return fs.shipped_case("slide_340gf")


@pytest.fixture(scope="module")
def fe():
    return fs.shipped_case("skin_recovery_gls40_silicone_3mm")


def test_parse_path():
    assert parse_path("loads[0].fx", "vary") == ("loads", 0, "fx")
    assert parse_path("model.lattice.k_T", "vary") == ("model", "lattice", "k_T")
    assert parse_path("plate.force[1]", "vary") == ("plate", "force", 1)
    for bad in ("", "loads[x].fx", "a..b", "loads[0]fx", 3):
        with pytest.raises(CaseError) as e:
            parse_path(bad, "vary")
        assert e.value.field == "vary"


def test_resolve_finds_dimension_and_unit(lumped, fe):
    fx = resolve(lumped, "loads[0].fx", "vary")
    assert (fx.dimension, fx.unit, fx.column, fx.continuous) == ("force", "N", "loads[0].fx [N]", True)
    assert fx.base_value == pytest.approx(6.9)
    k = resolve(lumped, "model.lattice.k_T", "vary")
    assert (k.dimension, k.column) == ("stiffness", "model.lattice.k_T [N/m]")
    mu = resolve(lumped, "contact.mu", "vary")
    assert (mu.dimension, mu.column, mu.continuous) == (None, "contact.mu [-]", True)
    rows = resolve(lumped, "model.lattice.rows", "vary")
    assert rows.column == "model.lattice.rows [-]" and not rows.continuous
    scheme = resolve(lumped, "integrator.scheme", "vary")
    assert scheme.column == "integrator.scheme" and not scheme.continuous
    f1 = resolve(fe, "plate.force[1]", "vary")
    assert (f1.dimension, f1.base_value) == ("force", 10.0)
    assert resolve(fe, "material.name", "vary").column == "material.name"
    assert resolve(fe, "geometry.skin_thickness", "vary").unit == "m"


@pytest.mark.parametrize("path, says", [
    ("contact.muu", "contact has no field 'muu'; allowed: nodes, mu"),
    ("loads[3].fx", "loads has 1 entries: index 0..0"),
    ("contact", "is a table, not a value"),
    ("loads", "is a list; name one entry"),
    ("contact.mu.x", "is a single value"),
    ("contact[0]", "not a list"),
    ("nosuch", "the case has no field 'nosuch'"),
])
def test_resolve_errors_name_what_exists(lumped, path, says):
    with pytest.raises(CaseError) as e:
        resolve(lumped, path, "vary")
    assert e.value.field == "vary" and e.value.value == path
    assert says in str(e.value)


def test_values_are_checked_for_their_dimension(lumped):
    fx = resolve(lumped, "loads[0].fx", "vary")
    assert fx.value("340 gf", "w") == ("340 gf", pytest.approx(3.334261))
    assert fx.value(0, "w") == (0, 0.0)
    for bad, says in (("3 mm", "wrong dimension"), (3.0, "missing unit"), ([1], "a single value")):
        with pytest.raises(CaseError) as e:
            fx.value(bad, "vary.loads[0].fx[2]")
        assert e.value.field == "vary.loads[0].fx[2]" and says in str(e.value)
    mu = resolve(lumped, "contact.mu", "vary")
    with pytest.raises(CaseError, match="plain number"):
        mu.value("0.5 N", "w")
    assert fx.sampled(2.5) == ("2.5 N", 2.5)


@pytest.mark.parametrize("name", fs.shipped_cases())
def test_every_shipped_case_round_trips_through_a_case_file(name):
    case = fs.shipped_case(name)
    raw = to_document(case)
    again = parse_case(copy.deepcopy(raw))
    assert case_hash(again) == case_hash(case)
    text = dumps(raw, header="a header\nover two lines")
    assert text.startswith("# a header\n# over two lines\n")
    assert case_hash(parse_case(tomllib.loads(text))) == case_hash(case)


def test_a_case_with_an_indenter_round_trips_through_a_case_file(fe):
    raw = to_document(fe)
    raw["indenter"] = {"shape": "braille", "dots": 2, "side": "above", "position": ["0 mm", "12 mm"], "mu": 0.6,
                       "p0": "20 kPa", "n": 0.85,
                       "normal": {"control": "displacement", "time": ["0 s", "1 s"], "displacement": ["0 mm", "-1 mm"]},
                       "tangential": {"control": "force", "time": ["0 s", "1 s"], "force": ["0 N", "-0.3 N"]}}
    case = parse_case(raw)
    again = parse_case(copy.deepcopy(to_document(case)))
    assert again == case and case_hash(again) == case_hash(case) != case_hash(fe)
    assert case_hash(parse_case(tomllib.loads(dumps(to_document(case))))) == case_hash(case)


def test_set_value_changes_one_field_only(lumped):
    raw = to_document(lumped)
    set_value(raw, ("loads", 0, "fx"), "2 N")
    c = parse_case(raw)
    assert c.loads[0].fx == pytest.approx(2.0)
    assert c.model_copy(update={"loads": lumped.loads}) == lumped


def test_toml_writer_quotes_keys_and_writes_tables():
    data = {"a": 1, "b": [1.5, 2.0], "c": {"d": "x \"q\"", "loads[0].fx": True}, "t": [{"n": 1}, {"n": 2}],
            "f": float("inf")}
    assert tomllib.loads(dumps(data)) == data

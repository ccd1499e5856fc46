"""Every bad input is refused at the case layer with a one-line error naming the field: quantities
that are expressions or not finite, plain values of the wrong type, names that would escape the
output directory, runs that cannot be run, files that are no files of ours."""
from __future__ import annotations

import time
import tomllib

import pytest

from fingersim.case import load_case, parse_case, to_document
from fingersim.api import MAX_HISTORY_BYTES, check
from fingersim.case.lumped import LumpedCase
from fingersim.engine.lumped.simulate import history_bytes
from fingersim.model.lumped import build_lumped_model
from fingersim.case.toml import dumps, read_toml
from fingersim.errors import CaseError
from fingersim.materials import load_material
from fingersim.model.fe.build import build_material
from fingersim.units import parse_quantity

LOAD = {"node": "s3", "fx": "1 N", "fy": "-3 N"}


def lumped(**sections):
    return {"loads": [dict(LOAD)], **sections}


def refused(data, field, words=""):
    with pytest.raises(CaseError) as ei:
        parse_case(data)
    err = ei.value
    assert err.field == field, str(err)
    assert words in str(err), str(err)
    assert "\n" not in str(err)
    return err


# ---- quantities --------------------------------------------------------------------------------

@pytest.mark.parametrize("text, words", [
    ("10**400 N", "not a number with a unit"),
    ("10**10**8 N", "not a number with a unit"),
    ("2*3 N", "not a number with a unit"),
    ("inf N", "not a number with a unit"),
    ("nan N", "not a number with a unit"),
    ("-inf N", "not a number with a unit"),
    ("1e309 N", "out of range"),
    ("1e308 kN", "out of range"),
    ("3 blorps", "unknown unit"),
    ("1 N" + " " * 100, "longer than"),
    ("3 m", "wrong dimension"),
    ("3", "missing unit"),
])
def test_a_quantity_is_a_finite_number_and_a_unit(text, words):
    t0 = time.perf_counter()
    with pytest.raises(CaseError) as ei:
        parse_quantity(text, "force", "loads[0].fx")
    assert time.perf_counter() - t0 < 1.0  # refused before anything is evaluated
    assert words in str(ei.value) and ei.value.field == "loads[0].fx"


@pytest.mark.parametrize("text, si", [("340 gf", 340 * 9.80665e-3), ("+2.5e3 mN", 2.5), ("3N", 3.0), (".5 N", 0.5),
                                      ("0", 0.0), ("1 kg m/s^2", 1.0), ("1 kg*m/s**2", 1.0)])
def test_quantities_users_write(text, si):
    assert parse_quantity(text, "force", "f") == pytest.approx(si)


@pytest.mark.parametrize("value", [float("inf"), float("nan"), True])
def test_bare_numbers_for_quantities(value):
    with pytest.raises(CaseError):
        parse_quantity(value, "length", "x")


def test_unbounded_fields_refuse_non_finite_values():
    refused(lumped(contact={"plane_height": "nan m"}), "contact.plane_height")
    refused({"loads": [{**LOAD, "fx": "inf N"}]}, "loads[0].fx")
    refused({"loads": [{**LOAD, "kind": "ramp", "start": "nan s"}]}, "loads[0].start")
    refused({"loads": [{**LOAD, "kind": "table", "time": ["0 s", "inf s"], "fx": ["0 N", "1 N"]}]},
            "loads[0].time[1]")
    refused({"loads": [{**LOAD, "kind": "spring", "direction": [float("inf"), 0.0]}]}, "loads[0].direction[0]")
    refused(lumped(contact={"mu": float("inf")}), "contact.mu", "finite")
    refused(lumped(contact={"mu": float("nan")}), "contact.mu", "finite")
    refused(lumped(model={"lattice": {"k_T": "inf N/m"}}), "model.lattice.k_T")


# ---- plain values ------------------------------------------------------------------------------

@pytest.mark.parametrize("data, field", [
    (lumped(contact={"mu": True}), "contact.mu"),
    (lumped(contact={"mu": "1.5"}), "contact.mu"),
    (lumped(model={"lattice": {"rows": 3.0}}), "model.lattice.rows"),
    (lumped(model={"lattice": {"rows": "3"}}), "model.lattice.rows"),
    (lumped(model={"lattice": {"rows": True}}), "model.lattice.rows"),
    (lumped(output={"every": 1.5}), "output.every"),
    (lumped(description=5), "description"),
    ({"engine": "fe", "procedure": {"line_search": "yes"}}, "procedure.line_search"),
    ({"engine": "fe", "geometry": {"refinement": float("nan")}}, "geometry.refinement"),
])
def test_plain_values_are_what_they_say(data, field):
    refused(data, field)


def test_integers_and_floats_are_numbers():
    c = parse_case(lumped(contact={"mu": 1}))
    assert c.contact.mu == 1.0 and isinstance(c.contact.mu, float)


@pytest.mark.parametrize("name", ["..", ".", ".hidden", "a/b", "a\\b", "a b", "x\n", "-x", "x" * 121, "", "end."])
def test_names_cannot_escape_the_output_directory(name):
    refused(lumped(name=name), "name")


# ---- runs that cannot be run -------------------------------------------------------------------

def test_a_step_longer_than_the_run():
    refused(lumped(integrator={"dt": "2 s", "duration": "1 s"}), "integrator.dt", "at least one step")


def test_a_run_of_too_many_steps():
    refused(lumped(integrator={"duration": "1e308 s"}), "integrator.duration", "steps")


def test_recording_more_than_the_run():
    refused(lumped(integrator={"dt": "1 ms", "duration": "10 ms"}, output={"every": 11}), "output.every", "10 steps")
    parse_case(lumped(integrator={"dt": "1 ms", "duration": "10 ms"}, output={"every": 10}))


def test_a_window_longer_than_the_run():
    refused(lumped(integrator={"duration": "0.1 s"}, classify={"window": "0.2 s"}), "classify.window")


def test_a_history_too_large_to_hold_is_refused_before_it_runs():
    case = parse_case(lumped(integrator={"duration": "1e4 s"}))
    with pytest.raises(CaseError) as ei:
        check(case)
    assert ei.value.field == "output.every" and "GiB" in str(ei.value)
    every = int(str(ei.value).rsplit(">= ", 1)[1].split()[0])
    ok = case.replace({"output.every": every})
    check(ok)
    assert history_bytes(build_lumped_model(ok), ok.integrator, ok.output) <= MAX_HISTORY_BYTES
    with pytest.raises(CaseError, match="GiB"):
        check(ok.replace({"output.every": every - 1}))


def test_fe_frames_and_release_within_the_step():
    refused({"engine": "fe", "output": {"frames": ["1 s", "20 s"]}}, "output.frames[1]", "outside the step")
    refused({"engine": "fe", "recovery": {"t_release": "nan s"}}, "recovery.t_release")
    refused({"engine": "fe", "recovery": {"t_release": "30 s"}}, "recovery.t_release", "within the step")
    refused({"engine": "fe", "plate": {"force": ["0 N"] * 5}}, "plate", "never presses")


def test_fe_frames_and_release_follow_the_load_table():
    c = parse_case({"engine": "fe", "plate": {"time": ["0 s", "0.5 s", "3.5 s", "4 s"],
                                              "force": ["0 N", "5 N", "5 N", "0 N"]},
                    "procedure": {"duration": "9 s"}})
    assert c.release_time() == 4.0
    assert c.frame_times() == [0.5, 3.5, 4.0, 5.0, 9.0]
    seed = parse_case({"engine": "fe"})
    assert seed.frame_times() == [1.0, 6.0, 7.0, 8.0, 17.0] and seed.release_time() == 7.0
    held = parse_case({"engine": "fe", "plate": {"time": ["0 s", "1 s", "3 s"], "force": ["0 N", "5 N", "5 N"]},
                       "procedure": {"duration": "3 s"}})
    assert held.release_time() is None and held.frame_times() == [1.0, 3.0]


# ---- changing a value from Python --------------------------------------------------------------

def test_replace_validates_like_a_file():
    c = parse_case(lumped())
    d = c.replace({"contact.mu": 1.2, "integrator.dt": "0.05 ms", "loads[0].fx": 2.0})
    assert (d.contact.mu, d.integrator.dt, d.loads[0].fx) == (1.2, 5e-5, 2.0)
    assert c.contact.mu == 1.5  # immutable
    for changes, field in (({"contact.mu": -1}, "contact.mu"), ({"integrator.dt": "1 N"}, "integrator.dt"),
                           ({"contact.mu": True}, "contact.mu"), ({"contact.nu": 1}, "contact.nu")):
        with pytest.raises(CaseError) as ei:
            c.replace(changes)
        assert ei.value.field == field, str(ei.value)


def test_model_copy_validates_its_update():
    c = parse_case(lumped())
    with pytest.raises(CaseError) as ei:
        c.contact.model_copy(update={"mu": -1})
    assert ei.value.field == "mu"
    with pytest.raises(CaseError):
        c.model_copy(update={"integrator": c.integrator.model_copy(update={"dt": 2.0})})
    assert c.contact.model_copy(update={"mu": 0.5}).mu == 0.5
    assert c.integrator.model_copy(update={"dt": 2e-4}).dt == 2e-4  # a plain number is SI here


# ---- files -------------------------------------------------------------------------------------

def test_error_messages_do_not_echo_huge_values():
    err = refused(lumped(description=None, name="x" * 50_000_000), "name")
    assert len(str(err)) < 400


@pytest.mark.parametrize("content, words", [
    (b"\xff\xfe\x00n\x00a", "binary"),
    (b"name = \"caf\xe9\"\n", "not UTF-8"),
    (("a = " + "[" * 5000 + "]" * 5000).encode(), "nested deeper"),
    (("[" + ".".join(["a"] * 5000) + "]\nx = 1").encode(), "nested deeper"),
    (b"name = [", "not valid TOML"),
])
def test_unreadable_files_are_one_line_errors(tmp_path, content, words):
    p = tmp_path / "bad.toml"
    p.write_bytes(content)
    with pytest.raises(CaseError) as ei:
        read_toml(p, "case file")
    assert ei.value.field == "case file" and words in str(ei.value) and "\n" not in str(ei.value)


def test_an_empty_case_file_is_refused(tmp_path):
    p = tmp_path / "empty.toml"
    p.write_text("\n# nothing\n")
    with pytest.raises(CaseError, match="empty"):
        load_case(p)


def test_a_file_that_is_not_a_case_is_never_echoed(tmp_path):
    secret = "hunter2-7f3a9c"
    p = tmp_path / "credentials.env"
    p.write_text(f'password = "{secret}"\n[aws]\nkey = "{secret}"\n')
    with pytest.raises(CaseError) as ei:
        load_case(p)
    assert secret not in str(ei.value) and "not a case file" in str(ei.value)
    q = tmp_path / "typo.toml"
    q.write_text(f'name = "x"\npasword = "{secret}"\n[[loads]]\nnode = "s3"\nfx = "1 N"\n')
    with pytest.raises(CaseError) as ei:
        load_case(q)
    assert secret not in str(ei.value) and ei.value.field == "pasword" and "unknown key" in str(ei.value)
    q.write_text(f'name = "prod"\npassword = "{secret}"\n')  # a name is no case: not even the key is named
    with pytest.raises(CaseError) as ei:
        load_case(q)
    assert secret not in str(ei.value) and "password" not in str(ei.value) and "not a case file" in str(ei.value)
    with pytest.raises(CaseError) as ei:
        load_material(p)
    assert secret not in str(ei.value) and "not a material file" in str(ei.value)
    fe = parse_case({"engine": "fe", "material": {"name": str(p)}})
    with pytest.raises(CaseError) as ei:
        build_material(fe)
    assert secret not in str(ei.value)


def test_control_characters_in_text_still_give_a_valid_file():
    desc = "tab\there, newline\nthere, bell\x07, del\x7f, nul\x00, quote \" and \\ backslash"
    c = parse_case(lumped(description=desc))
    text = dumps(to_document(c), header="a header with a \x1b escape\nand a second line")
    back = parse_case(tomllib.loads(text))
    assert back == c and back.description == desc


def test_every_section_round_trips():
    c = LumpedCase.model_validate(lumped())
    assert parse_case(to_document(c)) == c

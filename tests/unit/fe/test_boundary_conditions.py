"""Supports on named node sets (``[[boundary]]``, fingersim.model.fe.build): the default reproduces
the fingertip's supports, each kind holds exactly its DOFs, and bad supports are one-line errors
naming the field."""
from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from fingersim.case import parse_case
from fingersim.case.paths import to_document
from fingersim.errors import CaseError
from fingersim.model.fe.build import build_fe_model, build_mesh, check_case

COARSE = {"contact_size": "0.75 mm", "n_through": 2}


def case(boundary=None, **geometry):
    doc = {"engine": "fe", "geometry": {**COARSE, **geometry}}
    if boundary is not None:
        doc["boundary"] = boundary
    return parse_case(doc)


@pytest.fixture(scope="module")
def mesh():
    return build_mesh(case())


def test_the_default_is_the_fingertips_supports(mesh):
    ns = mesh.node_sets
    held = np.union1d(ns["base"], ns["bone"])
    expected = np.unique(np.concatenate([2 * held, 2 * held + 1, 2 * ns["symmetry"]]))
    model = build_fe_model(case(), mesh=mesh)
    assert np.array_equal(model.fixed, expected)
    assert np.array_equal(model.surface, np.setdiff1d(ns["surface"], held))
    # written out, the same supports give the same model
    written = case([{"set": "base", "kind": "fixed"}, {"set": "bone", "kind": "fixed"},
                    {"set": "symmetry", "kind": "roller_x"}])
    again = build_fe_model(written, mesh=mesh)
    assert np.array_equal(again.fixed, model.fixed) and np.array_equal(again.surface, model.surface)


def test_each_kind_holds_its_dofs(mesh):
    ns = mesh.node_sets
    model = build_fe_model(case([{"set": "base", "kind": "roller_y"}, {"set": "symmetry", "kind": "roller_x"}]),
                           mesh=mesh)
    assert np.array_equal(model.fixed, np.union1d(2 * ns["base"] + 1, 2 * ns["symmetry"]))
    # the bone is free now, the surface node on the base is held in y: not a contact candidate
    assert np.array_equal(model.surface, np.setdiff1d(ns["surface"], ns["base"]))
    assert np.intersect1d(ns["surface"], ns["base"]).size == 1
    model = build_fe_model(case([{"set": "bone", "kind": "fixed"}]), mesh=mesh)
    bone = ns["bone"]
    assert np.array_equal(model.fixed, np.sort(np.concatenate([2 * bone, 2 * bone + 1])))


def test_a_set_the_mesh_does_not_have_is_named(mesh):
    c = case([{"set": "base", "kind": "fixed"}, {"set": "bottom", "kind": "roller_y"}])
    for check in (check_case, lambda c: build_fe_model(c, mesh=mesh)):
        with pytest.raises(CaseError) as err:
            check(c)
        assert err.value.field == "boundary[1].set" and err.value.value == "bottom"
        assert "base, bone, surface, symmetry" in str(err.value) and "\n" not in str(err.value)


def test_the_full_section_has_no_symmetry_set():
    c = case([{"set": "symmetry", "kind": "roller_x"}], section="full")
    with pytest.raises(CaseError) as err:
        check_case(c)
    assert err.value.field == "boundary[0].set" and "symmetry" not in str(err.value).split(":", 1)[1]


@pytest.mark.parametrize("boundary, free", [
    ([{"set": "base", "kind": "roller_y"}], "u_x translation"),
    ([{"set": "symmetry", "kind": "roller_x"}], "u_y translation"),
])
def test_supports_that_leave_a_rigid_motion_are_refused(mesh, boundary, free):
    with pytest.raises(CaseError) as err:
        build_fe_model(case(boundary), mesh=mesh)
    assert err.value.field == "boundary" and free in str(err.value)


def test_a_rotation_left_free_is_refused(mesh):
    # one node held: the body may turn about it
    ns = mesh.node_sets
    apex = int(ns["symmetry"][np.argmax(mesh.nodes[ns["symmetry"], 1])])
    m = replace(mesh, node_sets={**ns, "apex": np.array([apex])})
    with pytest.raises(CaseError) as err:
        build_fe_model(case([{"set": "apex", "kind": "fixed"}]), mesh=m)
    assert err.value.field == "boundary" and "rotation" in str(err.value)


@pytest.mark.parametrize("entry, field", [
    ({"set": "base", "kind": "pinned"}, "boundary[0].kind"),
    ({"kind": "fixed"}, "boundary[0].set"),
    ({"set": "base", "kind": "fixed", "u": 0}, "boundary[0].u"),
])
def test_bad_entries_name_the_field(entry, field):
    with pytest.raises(CaseError) as err:
        case([entry])
    assert err.value.field == field


def test_the_boundary_list_round_trips_and_takes_dotted_paths():
    c = case([{"set": "base", "kind": "fixed"}, {"set": "symmetry", "kind": "roller_x"}])
    assert parse_case(to_document(c)) == c
    d = c.replace({"boundary[0].kind": "roller_y"})
    assert [b.kind for b in d.boundary] == ["roller_y", "roller_x"]

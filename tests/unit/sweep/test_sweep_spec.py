"""Sweep files: designs, units, and every bad input refused before any run (one line, the field)."""
import numpy as np
import pytest

import fingersim as fs
from fingersim.case import case_hash
from fingersim.errors import CaseError
from fingersim.studies.skin_recovery import STUDIES
from fingersim.sweep import load_sweep, parse_sweep, shipped_sweep_names
from fingersim.sweep.designs import Distribution, unit_samples


def test_grid_is_every_combination_first_field_slowest(sweep_file):
    plan = load_sweep(sweep_file("""
        [vary]
        "loads[0].fx" = ["1 N", "2 N", "3 N"]
        "loads[0].fy" = { min = "-100 gf", max = "-300 gf", num = 2 }
    """))
    assert plan.design == "grid" and len(plan.points) == 6 and plan.name == "sweep"
    fx = [p.inputs["loads[0].fx"] for p in plan.points]
    fy = [p.inputs["loads[0].fy"] for p in plan.points]
    assert fx == [1, 1, 2, 2, 3, 3]
    assert fy == pytest.approx([-0.980665, -2.941995] * 3)
    for p in plan.points:  # the case is the base with these loads, and [set] applied
        assert p.case.loads[0].fx == p.inputs["loads[0].fx"] and p.case.loads[0].fy == p.inputs["loads[0].fy"]
        assert p.case.integrator.duration == pytest.approx(5e-3) and p.case.guards.stability == "off"
        assert p.case.name == "slide_reading_4p6N_340gf" and p.case_hash == case_hash(p.case)
    assert len({p.case_hash for p in plan.points}) == 6
    assert [f.column for f in plan.fields] == ["loads[0].fx [N]", "loads[0].fy [N]"]
    assert plan.points[0].given == {"loads[0].fx": "1 N", "loads[0].fy": "-0.980665 N"}


def test_zip_pairs_values_and_may_repeat_one_field(sweep_file):
    plan = load_sweep(sweep_file("""
        [design]
        kind = "zip"
        [vary]
        "contact.mu" = [0.5, 0.5, 1.0]
        "loads[0].fx" = ["1 N", "2 N", "2 N"]
    """))
    assert [(p.inputs["contact.mu"], p.inputs["loads[0].fx"]) for p in plan.points] == [(0.5, 1), (0.5, 2), (1.0, 2)]


def test_log_range(sweep_file):
    plan = load_sweep(sweep_file("""
        [vary]
        "model.lattice.k_T" = { min = "1e3 N/m", max = "1e5 N/m", num = 3, scale = "log" }
    """))
    assert [p.inputs["model.lattice.k_T"] for p in plan.points] == pytest.approx([1e3, 1e4, 1e5])


@pytest.mark.parametrize("kind", ["random", "lhs"])
def test_sampled_designs_are_seeded_and_inside_their_ranges(sweep_file, kind):
    body = f"""
        [design]
        kind = "{kind}"
        samples = 40
        seed = SEED
        [vary]
        "contact.mu" = {{ min = 1.0, max = 2.0 }}
        "model.lattice.k_T" = {{ min = "1e3 N/m", max = "1e5 N/m", scale = "log" }}
        "model.lattice.k_N" = {{ mean = "26600 N/m", std = "100 N/m" }}
    """
    a = load_sweep(sweep_file(body.replace("SEED", "7")))
    b = load_sweep(sweep_file(body.replace("SEED", "7"), name="b.toml"))
    c = load_sweep(sweep_file(body.replace("SEED", "8"), name="c.toml"))
    assert a.seed == 7 and len(a.points) == 40
    key = lambda plan: [tuple(p.inputs.values()) for p in plan.points]  # noqa: E731
    assert key(a) == key(b) and key(a) != key(c)
    mu = np.array([p.inputs["contact.mu"] for p in a.points])
    k = np.array([p.inputs["model.lattice.k_T"] for p in a.points])
    kn = np.array([p.inputs["model.lattice.k_N"] for p in a.points])
    assert ((1.0 <= mu) & (mu <= 2.0)).all() and ((1e3 <= k) & (k <= 1e5)).all()
    assert abs(kn.mean() - 26600) < 60 and 50 < kn.std() < 150
    # the sampled values go into the case files in SI with their unit
    assert a.points[0].given["model.lattice.k_T"].endswith(" N/m")
    assert a.points[0].case.model.lattice.k_T == pytest.approx(k[0])


def test_latin_hypercube_puts_one_sample_in_every_stratum():
    n, d = 17, 3
    u = unit_samples("lhs", n, d, seed=3)
    for j in range(d):
        assert sorted(np.floor(u[:, j] * n).astype(int)) == list(range(n))
    # plain random samples do not in general (this seed leaves strata empty)
    r = unit_samples("random", n, d, seed=3)
    assert any(len(set(np.floor(r[:, j] * n).astype(int))) < n for j in range(d))


def test_distributions():
    u = np.array([0.5])
    assert Distribution("uniform", 1.0, 3.0).ppf(u)[0] == 2.0
    assert Distribution("loguniform", 1.0, 100.0).ppf(u)[0] == pytest.approx(10.0)
    assert Distribution("normal", 5.0, 2.0).ppf(np.array([0.8413447460685429]))[0] == pytest.approx(7.0)


def test_run_name_template_names_each_case(sweep_file):
    plan = load_sweep(sweep_file(top='run_name = "f{loads[0].fx}_mu{contact.mu}"', body="""
        [vary]
        "loads[0].fx" = ["1 N", "2.5 N"]
        "contact.mu" = [1.5]
    """))
    assert [p.case.name for p in plan.points] == ["f1N_mu1.5", "f2.5N_mu1.5"]


def test_the_study_sweep_gives_the_six_shipped_cases():
    plan = load_sweep("skin_recovery")
    assert [p.case.name for p in plan.points] == STUDIES["skin_recovery"]
    for p in plan.points:
        shipped = fs.shipped_case(p.case.name).model_dump()
        mine = p.case.model_dump()
        assert {k: v for k, v in mine.items() if k != "description"} == \
               {k: v for k, v in shipped.items() if k != "description"}


@pytest.mark.parametrize("name", shipped_sweep_names())
def test_shipped_sweeps_validate(name):
    plan = load_sweep(name)
    assert len(plan.points) >= 6 and plan.fields


def test_base_path_is_relative_to_the_sweep_file(tmp_path):
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "mine.toml").write_text('name = "mine"\n[[loads]]\nnode = "s3"\nfx = "1 N"\nfy = "-2 N"\n')
    (tmp_path / "sub" / "s.toml").write_text('base = "mine.toml"\n[vary]\n"contact.mu" = [1.0, 2.0]\n')
    plan = load_sweep(tmp_path / "sub" / "s.toml")
    assert plan.base_name == "mine" and len(plan.points) == 2


def test_a_case_object_as_base_from_python():
    base = fs.shipped_case("slide_340gf")
    plan = parse_sweep({"base": base, "vary": {"contact.mu": [1.0, 2.0]}})
    assert [p.case.contact.mu for p in plan.points] == [1.0, 2.0]


BAD = [
    # (sweep file body after `base = ...`, field named in the error, words of the message)
    ('[vary]\n"contact.muu" = [1, 2]\n', "vary", "no field 'muu'"),
    ('[vary]\n"loads[0].fx" = ["1 N", "3 mm"]\n', "vary.loads[0].fx[1]", "wrong dimension"),
    ('[vary]\n"loads[0].fx" = [1, 2]\n', "vary.loads[0].fx[0]", "missing unit"),
    ('[vary]\n"loads[0].fx" = []\n', "vary.loads[0].fx", "empty design"),
    ('[vary]\n', "vary", "empty design"),
    ('', "vary", "empty design"),
    ('[vary]\n"loads[0].fx" = { min = "1 N", max = "2 N", num = 0 }\n', "vary.loads[0].fx.num", "0 would be an empty"),
    ('[design]\nkind = "lhs"\nsamples = 0\n[vary]\n"contact.mu" = { min = 1, max = 2 }\n', "design.samples", ">= 1"),
    ('[design]\nkind = "lhs"\n[vary]\n"contact.mu" = { min = 1, max = 2 }\n', "design", "needs design.samples"),
    ('[design]\nkind = "grid"\nseed = 3\n[vary]\n"contact.mu" = [1]\n', "design", "for random and lhs"),
    ('[design]\nkind = "sobol"\n[vary]\n"contact.mu" = [1]\n', "design.kind", "allowed"),
    ('[design]\nkind = "zip"\n[vary]\n"contact.mu" = [1, 2]\n"loads[0].fx" = ["1 N"]\n', "vary", "equal length"),
    ('[design]\nkind = "random"\nsamples = 4\n[vary]\n"contact.mu" = [1, 2]\n', "vary.contact.mu", "samples a distribution"),
    ('[design]\nkind = "lhs"\nsamples = 4\n[vary]\n"model.lattice.rows" = { min = 2, max = 4 }\n',
     "vary.model.lattice.rows", "not a continuous field"),
    ('[design]\nkind = "lhs"\nsamples = 4\n[vary]\n"contact.mu" = { min = 2, max = 1 }\n', "vary.contact.mu", "min < max"),
    ('[vary]\n"contact.mu" = [1.0, 1.0]\n', "vary.contact.mu", "the same"),
    ('[vary]\n"loads[0].fx" = ["1 N", "1000 mN"]\n', "vary.loads[0].fx", "the same"),
    ('[design]\nkind = "zip"\n[vary]\n"contact.mu" = [1, 1]\n"loads[0].fx" = ["1 N", "1000 mN"]\n', "vary",
     "points 0 and 1 are the same case"),
    ('[vary]\n"contact.mu" = [1, -1]\n', "contact.mu", "sweep point 1: contact.mu = -1"),
    ('[vary]\n"model.lattice.k_T" = ["1 N/m", "-5 N/m"]\n', "model.lattice.k_T", "sweep point 1"),
    ('[vary]\n"loads[0].node" = ["s3", "s99"]\n', "loads[0].node", "sweep point 1"),
    ('[set]\n"integrator.dt" = "1 kg"\n[vary]\n"contact.mu" = [1]\n', "set.integrator.dt", "wrong dimension"),
    ('[vary]\n"contact.mu" = [1]\n[oops]\nx = 1\n', "oops", "unknown key"),
    ('run_name = "x{contact.nu}"\n[vary]\n"contact.mu" = [1]\n', "run_name", "not a varied field"),
]


@pytest.mark.parametrize("body, field, says", BAD)
def test_bad_sweep_files_are_one_line_errors_naming_the_field(tmp_path, body, field, says):
    p = tmp_path / "bad.toml"
    p.write_text('base = "slide_reading_4p6N_340gf"\n' + body)
    with pytest.raises(CaseError) as e:
        load_sweep(p)
    msg = str(e.value)
    assert "\n" not in msg
    assert e.value.field == field, msg
    assert says in msg, msg


def test_bad_base(tmp_path):
    p = tmp_path / "bad.toml"
    p.write_text('base = "no_such_case"\n[vary]\n"contact.mu" = [1]\n')
    with pytest.raises(CaseError) as e:
        load_sweep(p)
    assert e.value.field == "base" and "not a shipped case" in str(e.value)
    with pytest.raises(CaseError) as e:
        load_sweep(tmp_path / "missing.toml")
    assert e.value.field == "sweep file"

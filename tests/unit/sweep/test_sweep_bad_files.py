"""Hostile or broken input to `fingersim sweep`: one line naming the field (or option), its value
and what is allowed, exit 2, nothing written; a base file that is not a case is refused by its
path and its content never shown."""
import os
import subprocess
import sys

import pytest
from typer.testing import CliRunner

import fingersim.sweep.runner as runner_mod
from fingersim.cli import app
from fingersim.errors import CaseError
from fingersim.sweep import load_sweep, run_sweep

runner = CliRunner()
GOOD = '[set]\n"integrator.duration" = "5 ms"\n[vary]\n"contact.mu" = [1.0, 1.5]\n'
SECRETS = ("AKIAEXAMPLEKEY", "wJalrXUtnFEMI", "hunter2", "s3cr3t", "alice@example.com")
DEEP = ".".join(["a"] * 5000)


def refused(args, tmp_path, *needles):
    """Run the CLI; assert exit 2, one line on stderr holding ``needles``, nothing written."""
    out = tmp_path / "out"
    r = runner.invoke(app, ["sweep", *map(str, args), "--workers", "0", "--out", str(out)], env={"COLUMNS": "400"})
    assert r.exit_code == 2, (r.output, r.exception)
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: "), r.stderr
    for n in needles:
        assert n in lines[0], lines[0]
    assert not out.exists()
    return lines[0] + r.stdout


@pytest.mark.parametrize("key", ["base", "name", "description", "run_name", "history", "set", "vary", "design",
                                 "plot", "unknown"])
def test_a_table_nested_5000_levels_deep_is_one_line(tmp_path, key):
    body = ("" if key == "base" else 'base = "slide_340gf"\n') + f"[{key}.{DEEP}]\nb = 1\n"
    p = tmp_path / "deep.toml"
    p.write_text(body)
    refused([p], tmp_path, f"error: sweep file = '{p}': nested deeper than", "not a sweep file")


def test_a_value_nested_deep_inside_a_range_is_one_line(tmp_path):
    p = tmp_path / "deep.toml"
    p.write_text(f'base = "slide_340gf"\n[vary."contact.mu".{DEEP}]\nb = 1\n')
    refused([p], tmp_path, "error: sweep file = ", "nested deeper than")


def test_nesting_a_sweep_file_may_have_is_fine(sweep_file):
    plan = load_sweep(sweep_file('[design]\nkind = "lhs"\nsamples = 2\n[vary]\n"contact.mu" = {min = 1.0, max = 2.0}\n'))
    assert len(plan.points) == 2


CREDENTIALS = {
    "aws": '[default]\naws_access_key_id = "AKIAEXAMPLEKEY"\naws_secret_access_key = "wJalrXUtnFEMI/K7MDENG"\n',
    "flat": 'password = "hunter2"\ntoken = "s3cr3t"\n',
    "with a case key": 'name = "prod"\npassword = "hunter2"\n',
    "unknown key": 'token = ["s3cr3t", "hunter2"]\n',
}


@pytest.mark.parametrize("kind", list(CREDENTIALS))
def test_a_base_that_is_not_a_case_file_is_named_and_never_shown(tmp_path, kind):
    creds = tmp_path / "credentials.toml"
    creds.write_text(CREDENTIALS[kind])
    p = tmp_path / "sweep.toml"
    p.write_text(f'base = "credentials.toml"\n{GOOD}')
    text = refused([p], tmp_path, "error: base")
    assert not any(s in text for s in SECRETS) and "password" not in text and "aws" not in text


def test_a_key_a_case_does_not_have_is_named_without_its_value(tmp_path):
    case = tmp_path / "case.toml"
    case.write_text('name = "mine"\n[contact]\nmu = 1.5\nemail = "alice@example.com"\n')
    p = tmp_path / "sweep.toml"
    p.write_text(f'base = "case.toml"\n{GOOD}')
    text = refused([p], tmp_path, f"base case {case}: contact.email: unknown key")
    assert "alice" not in text


def test_a_case_field_with_a_bad_value_still_says_which_value(tmp_path):
    case = tmp_path / "case.toml"
    case.write_text('[contact]\nmu = -1\n')
    p = tmp_path / "sweep.toml"
    p.write_text(f'base = "case.toml"\n[vary]\n"loads[0].fx" = ["1 N"]\n')
    refused([p], tmp_path, f"base case {case}: contact.mu = -1", ">= 0")


def test_out_that_is_a_file_or_below_one_is_refused_before_any_run(sweep_file, tmp_path):
    f = tmp_path / "a_file"
    f.write_text("mine\n")
    for out, why in ((f, "a directory (this is a file)"), (f / "sub", "cannot be created (Not a directory)")):
        r = runner.invoke(app, ["sweep", str(sweep_file(GOOD, fast=False)), "--workers", "0", "--out", str(out)],
                          env={"COLUMNS": "400"})
        assert r.exit_code == 2, r.output
        assert r.stderr.strip() == f"error: --out = '{out}': {why}"
    assert f.read_text() == "mine\n"


def test_out_that_cannot_be_written_is_refused_before_any_run(sweep_file, tmp_path, monkeypatch):
    """The lock file is the first thing written: a directory that refuses it refuses the sweep."""
    out = tmp_path / "out"
    out.mkdir()
    real = os.open

    def no_write(path, flags, *a, **k):
        if str(path).startswith(str(out)) and flags & (os.O_WRONLY | os.O_RDWR | os.O_CREAT):
            raise PermissionError(13, "Permission denied")
        return real(path, flags, *a, **k)

    monkeypatch.setattr(runner_mod.os, "open", no_write)
    with pytest.raises(CaseError) as e:
        run_sweep(load_sweep(sweep_file(GOOD, fast=False)), out, workers=0)
    assert str(e.value) == f"--out = '{out}': cannot be written (Permission denied)"
    assert list(out.iterdir()) == []


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into a read-only directory")
def test_out_in_a_read_only_directory_is_refused(sweep_file, tmp_path):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    try:
        r = runner.invoke(app, ["sweep", str(sweep_file(GOOD, fast=False)), "--workers", "0", "--out", str(ro)])
        assert r.exit_code == 2 and "cannot be written (Permission denied)" in r.stderr
        r = runner.invoke(app, ["sweep", str(sweep_file(GOOD, fast=False)), "--workers", "0", "--out", str(ro / "sub")])
        assert r.exit_code == 2 and "cannot be created (Permission denied)" in r.stderr
    finally:
        ro.chmod(0o755)


@pytest.mark.parametrize("content", [b"\x89PNG\r\n\x1a\n\x00\x00\xff\xfe", 'name = "caf\xe9"\n'.encode("latin-1"),
                                     ('base = "slide_340gf"\nx = ' + "[" * 5000 + "1" + "]" * 5000).encode(),
                                     ('base = "slide_340gf"\nx = ' + "{a = " * 5000 + "1" + "}" * 5000).encode()],
                         ids=["binary", "latin-1", "deep array", "deep inline table"])
def test_a_sweep_file_tomllib_cannot_take_is_one_line(tmp_path, content):
    p = tmp_path / "sweep.toml"
    p.write_bytes(content)
    r = subprocess.run([sys.executable, "-m", "fingersim.cli", "sweep", str(p), "--out", str(tmp_path / "out")],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1 and "sweep file" in r.stderr, r.stderr


def test_a_binary_base_file_is_one_line(tmp_path):
    (tmp_path / "base.toml").write_bytes(b"\x89PNG\r\n\x1a\n\x00\x00\xff\xfe")
    p = tmp_path / "sweep.toml"
    p.write_text(f'base = "base.toml"\n{GOOD}')
    refused([p], tmp_path, "error: base = ")

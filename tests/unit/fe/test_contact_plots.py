"""Contact figures (fingersim.post.contact_plots): written as non-empty PNGs from synthetic
histories (with and without contact, without friction), and by `fingersim run` on a short
indenter case, whose summary.json carries the contact block with its units."""
from __future__ import annotations

import json

import numpy as np
import pytest
from typer.testing import CliRunner

from fingersim.cli import app
from fingersim.engine.fe.output import ContactHistory, FEHistory
from fingersim.post import contact_plots
from fingersim.post.contact_metrics import OPEN, SLIP, STICK
from fingersim.results.fe import read_history

PNG = b"\x89PNG\r\n\x1a\n"
MU = 0.5
M = 15

SHORT_CASE = """\
engine = "fe"
name = "short_cylinder"
[geometry]
variant = "block"
block_width = "8 mm"
block_height = "4 mm"
element_size = "1 mm"
[material]
name = "gls40_silicone"
[indenter]
shape = "cylinder"
radius = "10 mm"
mu = 0.5
[indenter.normal]
control = "force"
time = ["0 s", "0.4 s", "1 s"]
force = ["0 N", "1 N", "1 N"]
[indenter.tangential]
control = "displacement"
time = ["0 s", "0.4 s", "1 s"]
displacement = ["0 mm", "0 mm", "0.3 mm"]
[procedure]
duration = "1 s"
initial_increment = "0.1 s"
max_increment = "0.1 s"
"""


def synthetic(contact: bool = True) -> FEHistory:
    """A press (0-1 s) then a tangential load to gross slip at 1.8 s, slip growing in from the
    edges as c/a = sqrt(1 - Q/(mu P))."""
    t = np.concatenate([np.linspace(0.0, 1.0, 6), np.linspace(1.1, 2.4, 14)])
    n = len(t)
    x = np.linspace(4e-3, 0.0, M)  # surface order runs against x, as on the block
    P = np.minimum(t, 1.0) if contact else np.zeros(n)
    q = np.clip((t - 1.0) / 0.8, 0.0, 1.0)
    sr = np.where(P > 0, np.sqrt(1.0 - q), 0.0)
    a = np.where(P > 0, 1.2e-3, 0.0)
    r = np.abs(x - 2e-3)
    status = np.full((n, M), OPEN, dtype=np.int8)
    for k in range(n):
        status[k, r <= a[k]] = SLIP
        status[k, r < sr[k] * a[k]] = STICK
    p = np.where(status != OPEN, 5e4 * np.sqrt(np.clip(1 - (r / 1.2e-3) ** 2, 0, None)), 0.0)
    shear = -MU * p * np.where(status == SLIP, 1.0, 0.6)
    scalars = {"U1": np.zeros(n), "U2": np.zeros(n), "RF1": MU * P * q, "RF2": -P, "normal_force": P,
               "tangential_force": MU * P * q, "contact_width": 2 * a, "stuck_width": 2 * a * sr, "stick_ratio": sr,
               "friction_dissipation": np.zeros(n), "external_work": np.zeros(n)}
    fields = {"CSTATUS": status, "CPRESS": p, "CSHEAR": shear, "CSLIP": np.zeros((n, M)), "COPEN": np.zeros((n, M))}
    c = ContactHistory(nodes=np.arange(M), x=x, y=np.zeros(M), S=4e-3 - x, scalars=scalars, fields=fields)
    return FEHistory(t=t, plate_U2=np.zeros(n), plate_RF2=P, plate_control=np.zeros(n, int), contact_force=P,
                     contact_half_width=a, sensors={}, newton_iterations=np.zeros(n, int), cutbacks=np.zeros(n, int),
                     contact=c)


def assert_png(path, min_bytes=10_000):
    data = path.read_bytes()
    assert data.startswith(PNG) and len(data) > min_bytes, (path, len(data))


@pytest.mark.parametrize("contact, mu", [(True, MU), (True, 0.0), (False, MU)])
def test_figures_of_synthetic_histories_are_written(tmp_path, contact, mu):
    paths = contact_plots.figures(synthetic(contact), tmp_path, mu=mu, title="synthetic")
    assert [p.name for p in paths] == list(contact_plots.FIGURES)
    for p in paths:
        assert_png(p)
    assert not list(tmp_path.glob(".*.part"))  # atomic writes leave nothing behind


def test_surface_coordinate_and_default_profile_rows(tmp_path):
    h = synthetic()
    coord, label = contact_plots.surface_coordinate(h.contact)
    assert label == "x [mm]" and np.array_equal(coord, h.contact.x)  # monotonic x (decreasing)
    coord, label = contact_plots.surface_coordinate(h.contact, "S")
    assert "arc length" in label and np.array_equal(coord, h.contact.S)
    with pytest.raises(ValueError):
        contact_plots.surface_coordinate(h.contact, "y")
    # the end of the press (1 s), the rows nearest to Q/(mu P) = 0.25, 0.5, 0.75 (1.2, 1.4, 1.6 s), the end
    rows = contact_plots.profile_rows(h, MU)
    assert list(h.t[rows]) == pytest.approx([1.0, 1.2, 1.4, 1.6, 2.4])
    assert contact_plots.profile_rows(h, 0.0) == [5, h.n - 1]  # no branch: the peak press and the end
    p = contact_plots.plot_contact_profiles(h, tmp_path / "p.png", mu=MU, times=[0.5, 2.0], coordinate="S")
    assert_png(p)


def test_cattaneo_mindlin_reference():
    q = np.array([0.0, 0.25, 0.75, 1.0, 1.2])
    assert contact_plots.cattaneo_mindlin(q) == pytest.approx([1.0, np.sqrt(0.75), 0.5, 0.0, 0.0])


@pytest.fixture(scope="module")
def short_run(tmp_path_factory):
    """`fingersim run` on a short indenter case: a 8 mm x 4 mm block (1 mm elements), a 10 mm
    cylinder pressed to 1 N in 0.4 s, then slid 0.3 mm: gross slip in ~10 increments."""
    d = tmp_path_factory.mktemp("short_indenter")
    case = d / "case.toml"
    case.write_text(SHORT_CASE)
    out = d / "run"
    r = CliRunner().invoke(app, ["run", str(case), "--out", str(out)], env={"COLUMNS": "200"})
    assert r.exit_code == 0, r.output
    return out


def test_fingersim_run_writes_the_contact_figures(short_run):
    for name in contact_plots.FIGURES:
        assert_png(short_run / name)
    for name in ("plate.png", "LE22_contours.png"):  # and the others still
        assert (short_run / name).exists()


def test_summary_json_has_the_contact_block_with_units(short_run):
    s = json.loads((short_run / "summary.json").read_text())
    c = s["contact"]
    assert c["mu"] == MU
    assert c["gross_slip"] is not None and 0.4 < c["gross_slip"]["t_onset"] <= 1.0
    assert c["apparent_mu"] == pytest.approx(MU, rel=0.05)  # Coulomb: Q = mu P while sliding
    assert c["max_normal_force"] == pytest.approx(1.0, rel=1e-6)
    assert c["friction_dissipation"] > 0.0 and c["external_work"] > 0.0
    for peak in ("max_shear_stress", "max_mises_stress"):
        p = c[peak]
        assert p["stress"] > 0 and p["x"] is not None and 0.0 <= p["x"] <= 8e-3 and 0.0 <= p["y"] <= 4e-3
    units = s["units"]
    for k, u in {"t_onset": "s", "apparent_mu": "-", "stress": "Pa", "x": "m", "friction_dissipation": "J",
                 "external_work": "J", "stick_ratio": "-", "Q_over_muP": "-"}.items():
        assert units[k] == u


def test_figures_from_the_history_read_back(short_run, tmp_path):
    h, _ = read_history(short_run / "history.h5")
    assert h.contact is not None
    for p in contact_plots.figures(h, tmp_path, mu=MU):
        assert_png(p)

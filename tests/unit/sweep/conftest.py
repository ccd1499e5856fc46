"""Shared by the sweep unit tests: short lumped sweeps (a few ms of simulated time per run)."""
import textwrap

import pytest

BASE = "slide_reading_4p6N_340gf"
# 5 ms of simulated time (50 steps), no stability estimate: a run costs a few milliseconds
FAST = """
[set]
"integrator.duration" = "5 ms"
"guards.stability" = "off"
"""


@pytest.fixture
def sweep_file(tmp_path):
    """Write a sweep file: ``sweep_file(body, fast=True, top="")`` -> its path (``top``: top-level
    keys, before the [set] table of the fast runs)."""
    def make(body: str, fast: bool = True, name: str = "sweep.toml", base: str = BASE, top: str = ""):
        text = f'base = "{base}"\n{top}\n' + (FAST if fast else "") + textwrap.dedent(body)
        p = tmp_path / name
        p.write_text(text)
        return p
    return make

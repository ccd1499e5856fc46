"""The fits' TOML writer: what it writes, tomllib reads back equal."""
from __future__ import annotations

import math
import tomllib

import pytest

from fingersim.case.toml import dumps


def test_round_trip():
    doc = {
        "name": 'quote " and \\ backslash',
        "n": 3, "x": 0.1 + 0.2, "tiny": 5e-324, "flag": True, "inf": math.inf,
        "list": [1.5, "2 N", False], "skip": None,
        "model": {"kind": "lattice", "lattice": {"k_T": "31900.0 N/m"}, "damping": {}},
        "loads": [{"node": "s3", "fx": "4.6 N"}, {"node": 2, "direction": [1.0, 0.0]}],
        "odd key": {"a-b": 1},
    }
    back = tomllib.loads(dumps(doc, header="line one\nline two"))
    expect = {k: v for k, v in doc.items() if v is not None}
    assert back == expect
    assert back["x"] == 0.1 + 0.2  # repr: bit for bit
    assert dumps(doc, header="h").startswith("# h\n")


def test_refuses_unknown_types():
    with pytest.raises(TypeError):
        dumps({"a": object()})

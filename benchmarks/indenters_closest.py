r"""Cost of one ``closest()`` call of each rigid indenter (fingersim.model.fe.indenters).

Run with the project's interpreter::

    .venv/bin/python benchmarks/indenters_closest.py [--points 300] [--repeat 7] [--number 200]

The points lie on a fingertip-like arc of radius 8 mm pressed 0.5 mm into each indenter (its
apex region in contact, the rest within a few millimetres), as a skin surface of 50-500 nodes
is in one Newton iteration. Figures: the fastest of ``--repeat`` timings of ``--number`` calls,
per call [us]. The last line is ONE JSON object: ``points`` and ``us_per_call`` by shape.
"""
from __future__ import annotations

import argparse
import json
import math
import timeit

import numpy as np

from fingersim.model.fe.indenters import Braille, Cylinder, Flat, Grating, Profile, Wedge

SHAPES = {
    "flat": lambda: Flat(),
    "cylinder": lambda: Cylinder(5e-3),
    "wedge": lambda: Wedge(math.radians(60.0), 0.4e-3),
    "braille": lambda: Braille(),
    "grating": lambda: Grating(1e-3, 0.1e-3, 5e-3),
    "profile": lambda: Profile(np.linspace(-4e-3, 4e-3, 41), 0.4e-3 * np.exp(-(np.linspace(-4e-3, 4e-3, 41) / 1.5e-3) ** 2)),
}


def skin(n: int, indenter) -> np.ndarray:
    """(n, 2) [m] an arc of radius 8 mm over +-60 deg, its lowest point 0.5 mm inside the object."""
    th = np.linspace(-math.pi / 3, math.pi / 3, n)
    X = np.column_stack((8e-3 * np.sin(th), 8e-3 * (1.0 - np.cos(th))))
    return X + [0.0, float(indenter.height(np.zeros(1))[0]) - 0.5e-3]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--points", type=int, default=300)
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--number", type=int, default=200)
    a = ap.parse_args()
    out = {}
    for name, make in SHAPES.items():
        ind = make()
        X = skin(a.points, ind)
        ind.closest(X)  # warm (a grating's and a profile's scipy imports happen at construction)
        best = min(timeit.repeat(lambda: ind.closest(X), number=a.number, repeat=a.repeat)) / a.number
        out[name] = round(best * 1e6, 1)
        print(f"{name:9s} {out[name]:8.1f} us per call on {a.points} points")
    print(json.dumps({"points": a.points, "us_per_call": out}))


if __name__ == "__main__":
    main()

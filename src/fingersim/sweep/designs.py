r"""Designs: which combinations of the varied fields a sweep runs.

With d varied fields:

* ``grid``: the full factorial, every combination of the fields' value lists, in the order of
  nested loops (the first field varies slowest); n = n_1 n_2 ... n_d points.
* ``zip``: the i-th values of every field together; all lists have the same length n.
* ``random``: n independent samples, u ~ U(0, 1)^d from NumPy's PCG64 generator seeded with
  ``seed``.
* ``lhs``: a Latin hypercube of n samples (``scipy.stats.qmc.LatinHypercube``, seeded): each
  field's range is cut into n equal-probability strata and every stratum holds exactly one
  sample (McKay, Beckman, Conover 1979).

For random and Latin-hypercube designs each field has a distribution, and a sample u in (0, 1)
becomes a value by its inverse CDF:

    uniform(min, max):      x = min + u (max - min)
    log-uniform(min, max):  x = min (max/min)^u                     (min > 0)
    normal(mean, std):      x = mean + std Phi^-1(u)

Value lists for grids and zips are given as lists, or as ranges ``min, max, num`` (linear,
``numpy.linspace``; or ``scale = "log"``, geometric, ``numpy.geomspace``). All values here are
SI floats; the units are dealt with where the sweep file is read.
"""
from __future__ import annotations

import itertools
from dataclasses import dataclass
from typing import Literal, Sequence

import numpy as np

KINDS = ("grid", "zip", "random", "lhs")


@dataclass(frozen=True)
class Distribution:
    """A field's distribution in a sampled design, in SI."""

    kind: Literal["uniform", "loguniform", "normal"]
    a: float  # min (uniform, loguniform) or mean (normal) [SI]
    b: float  # max (uniform, loguniform) or std (normal) [SI]

    def ppf(self, u: np.ndarray) -> np.ndarray:
        """The inverse CDF at u in (0, 1)."""
        if self.kind == "uniform":
            return self.a + u * (self.b - self.a)
        if self.kind == "loguniform":
            return self.a * (self.b / self.a) ** u
        from scipy.stats import norm  # lazy: scipy.stats takes 1.3 s to import; only normal draws need it

        return self.a + self.b * norm.ppf(u)


def grid(values: Sequence[Sequence]) -> list[tuple]:
    """Every combination of the value lists (first list slowest)."""
    return list(itertools.product(*values))


def zipped(values: Sequence[Sequence]) -> list[tuple]:
    """The i-th values together. The lists must have equal lengths (checked by the caller)."""
    return list(zip(*values))


def unit_samples(kind: Literal["random", "lhs"], n: int, d: int, seed: int) -> np.ndarray:
    """(n, d) points in the open unit cube, reproducible from ``seed``."""
    if kind == "random":
        u = np.random.default_rng(seed).random((n, d))
    else:
        from scipy.stats import qmc  # lazy: scipy.stats takes 1.3 s to import; only lhs designs need it

        try:
            sampler = qmc.LatinHypercube(d=d, rng=np.random.default_rng(seed))
        except TypeError:  # SciPy < 1.15 names it `seed`
            sampler = qmc.LatinHypercube(d=d, seed=np.random.default_rng(seed))
        u = sampler.random(n)
    # the generators give [0, 1): keep the inverse CDFs finite (a normal's ppf(0) is -inf)
    tiny = np.finfo(float).eps
    return np.clip(u, tiny, 1.0 - tiny)


def sampled(kind: Literal["random", "lhs"], distributions: Sequence[Distribution], n: int,
            seed: int) -> list[tuple[float, ...]]:
    """n samples of the fields (SI), one tuple per point."""
    u = unit_samples(kind, n, len(distributions), seed)
    cols = [dist.ppf(u[:, j]) for j, dist in enumerate(distributions)]
    return [tuple(float(c[i]) for c in cols) for i in range(n)]


def value_range(lo: float, hi: float, num: int, scale: str) -> list[float]:
    """``num`` values from ``lo`` to ``hi`` (both included), linear or geometric."""
    if scale == "log":
        return [float(x) for x in np.geomspace(lo, hi, num)]
    return [float(x) for x in np.linspace(lo, hi, num)]

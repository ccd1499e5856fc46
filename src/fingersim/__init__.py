"""fingersim: fingertip contact simulation.

The pipeline reads as the package layout:
case file (:mod:`fingersim.case`) -> model (:mod:`fingersim.model`) -> engine
(:mod:`fingersim.engine`) -> results (:mod:`fingersim.results`) -> post-processing
(:mod:`fingersim.post`) -> CLI (:mod:`fingersim.cli`).

The Python API mirrors the CLI::

    import fingersim as fs
    case = fs.load_case("slide_340gf.toml")   # or fs.shipped_case("slide_340gf")
    result = fs.run(case)                       # model + engine + metrics
    result.summary["regime"]
    result.write("out/")                        # history.h5, history.csv, summary.json, figures
"""
import logging as _logging

from fingersim._version import __version__
from fingersim.errors import CaseError, SimulationError

# A library logs; the application (our CLI, or the user's) decides where it goes.
_logging.getLogger(__name__).addHandler(_logging.NullHandler())

_API = ("load_case", "shipped_case", "shipped_cases", "check", "run", "write")


def __getattr__(name: str):
    if name in _API:
        # lazy: the API pulls in numba, scipy and the engines (`import fingersim.api` 1.6-1.8 s,
        # measured on the 2-core machine); `import fingersim` and the CLI's --help stay quick
        from fingersim import api

        return getattr(api, name)
    raise AttributeError(name)

__all__ = [
    "__version__",
    "CaseError",
    "SimulationError",
    "load_case",
    "shipped_case",
    "shipped_cases",
    "check",
    "run",
    "write",
]

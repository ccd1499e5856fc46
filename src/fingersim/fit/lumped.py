r"""Lumped-finger identification: case parameters from measured marker trajectories.

Each marker follows a node of the case (the fit file's ``[markers]``). With model time
``t = t_data - offset``, data before ``t = 0`` are left out (``before = "drop"``, the default)
or compared with the initial state, at rest in the reference configuration (``before =
"rest"``: a recording that starts before the load is applied); data outside ``window`` are left
out. The residuals are every measured coordinate minus the simulated one, in metres::

    r = x_node(t_k; theta) - x_marker(t_k)             (reference = "absolute")
    r = x_node(t_k; theta) - x_marker(t_k) - c_j       (reference = "offset", the default)

"absolute": the markers are measured in the case's frame. "offset": the measuring frame is
shifted by an unknown constant ``c_j`` per coordinate (a camera frame), which is eliminated
exactly: ``c_j = mean_k(x_node - x_marker)`` is the least-squares offset for any theta, so the
residual is the de-meaned difference (variable projection; the offsets cost one degree of
freedom each in the intervals). (Subtracting each marker's first sample instead would put that
sample's noise into every residual of the column and bias the fit.) The simulated positions come
from the lumped engine (:func:`fingersim.engine.lumped.simulate.simulate`, every step recorded),
run to the last kept sample, linearly interpolated at the data times. The varied parameters are any numeric field of
the case, by dotted path (``model.lattice.k_T``, ``contact.mu``, ``loads[0].fx``) or short name
(``k_T``, ``k_N``, ``k_diag``, ``mass``, ``mu``, ``alpha``, ``beta``, ``restitution``). Positive
fields are fitted as ``ln(theta/theta_start)``, others as ``(theta - theta_start)/|theta_start|``.

``scipy.optimize.least_squares`` (trust-region reflective, bounds) with a forward-difference
Jacobian (step ``diff_step`` = 1e-3 in the scaled variables, i.e. 0.1 % of a positive
parameter: far above round-off, since the simulation is non-smooth). The objective is only
piecewise smooth: a small change of a parameter can add or remove a stick-slip episode, a jump of
the order of the sliding speed times the time step, and the objective has spurious local
minima along its valley (e.g. for the shipped finger, near k_T = 33.5 kN/m, mu = 1.4995 when the
truth is 31.9 kN/m, 1.5). The fit therefore screens the case's values and ``candidates``
scrambled-Halton points (fixed ``seed``) in the box of a factor ``spread`` around them (clipped to
the bounds), refines the ``starts`` with the lowest cost, and keeps the best. The confidence
intervals follow from the Jacobian at the result (:mod:`fingersim.fit.stats`); they assume
independent measurement errors of equal variance on every coordinate.

Fit file (TOML)::

    ignore = ["m4"]                  # optional (top level, before the tables): markers left out
    [time]
    offset = "12 ms"                 # model time = data time - offset (default 0 s)
    before = "rest"                  # data before model time 0: "drop" (default) or "rest"
    window = ["0 s", "0.3 s"]        # optional: model-time range that is fitted
    [markers]                        # marker (column x_<marker>, y_<marker>) -> node of the case
    m1 = "e1"
    bone = "s3"
    [positions]
    reference = "offset"             # or "absolute" (default "offset")
    [bounds]                         # optional, per varied parameter, with units
    k_T = ["5000 N/m", "200000 N/m"]
    mu = [0.2, 3.0]
"""
from __future__ import annotations

import copy
import csv
import io
import logging
import math
import time as _time
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Literal, Sequence

import numpy as np
from pydantic import BaseModel, Field, ValidationError, field_validator
from scipy.optimize import least_squares
from scipy.stats import qmc

from fingersim._version import __version__
from fingersim.api import load_case
from fingersim.case.io import parse_case, resolve_case_path
from fingersim.case.fields import Text, Time
from fingersim.case.lumped import LumpedCase, NodeRef
from fingersim.case.paths import FieldPath, resolve, set_value, to_document, value_at
from fingersim.case.section import Section, validation_error
from fingersim.case.toml import dumps, read_toml
from fingersim.engine.lumped.simulate import simulate
from fingersim.errors import CaseError, SimulationError
from fingersim.fit.data import MarkerData, file_sha256, read_markers
from fingersim.fit.plots import plot_lumped_fit
from fingersim.fit.stats import Intervals, intervals
from fingersim.model.lumped import build_lumped_model
from fingersim.results.io import write_json, write_text
from fingersim.units import parse_quantity

log = logging.getLogger(__name__)

ALIASES = {
    "k_T": "model.lattice.k_T",
    "k_N": "model.lattice.k_N",
    "k_diag": "model.lattice.k_diag",
    "mass": "model.lattice.mass",
    "mu": "contact.mu",
    "restitution": "contact.restitution",
    "alpha": "model.damping.alpha",
    "beta": "model.damping.beta",
}
REFERENCES = ("offset", "absolute")
ProgressFn = Callable[[int, int, str], None]


# ----------------------------------------------------------------------------------------------
# the fit file
# ----------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class FitFile:
    """Time alignment, marker -> node map, reference and bounds (SI)."""

    markers: dict  # marker -> node (name or index)
    offset: float = 0.0  # [s]
    before: str = "drop"  # data before model time 0: "drop" or "rest"
    window: tuple[float, float] | None = None  # [s] model time
    reference: str = "offset"
    bounds: dict = field(default_factory=dict)  # name -> (raw min, raw max), parsed per parameter
    ignore: tuple[str, ...] = ()
    source: str = ""
    sha256: str = ""


BEFORE = ("drop", "rest")


class _FitTime(Section):
    offset: Time = Field("0 s", description="model time = data time - offset [s]")
    before: Literal[BEFORE] = Field("drop", description="data before model time 0: dropped, or compared with rest")
    window: tuple[Time, Time] | None = Field(None, description="[START, END] model time that is fitted [s]")

    @field_validator("window")
    @classmethod
    def _ordered(cls, w):
        if w is not None and not w[0] < w[1]:
            raise ValueError("START < END")
        return w


class _FitPositions(Section):
    reference: Literal[REFERENCES] = "offset"


class FitFileSpec(Section):
    """The schema of a fit file (module docstring)."""

    ignore: list[Text] = Field(default_factory=list, description="markers left out")
    time: _FitTime = Field(default_factory=_FitTime)
    markers: dict[str, NodeRef] = Field(..., min_length=1, description="marker -> node of the case")
    positions: _FitPositions = Field(default_factory=_FitPositions)
    bounds: dict[str, tuple[Any, Any]] = Field(
        default_factory=dict, description="parameter -> [MIN, MAX], with units for dimensional parameters")


def parse_fit_file(doc: dict, label: str = "<fit file>", sha256: str = "") -> FitFile:
    """A fit file's document, validated. Raises CaseError naming ``label`` and the key."""
    try:
        spec = FitFileSpec.model_validate(doc)
    except ValidationError as err:
        raise validation_error(err, prefix=f"{label}: ", where="<file>") from None
    return FitFile(markers=dict(spec.markers), offset=spec.time.offset, before=spec.time.before,
                   window=spec.time.window, reference=spec.positions.reference,
                   bounds={k: list(v) for k, v in spec.bounds.items()}, ignore=tuple(spec.ignore),
                   source=label, sha256=sha256)


def read_fit_file(path: str | Path) -> FitFile:
    return parse_fit_file(read_toml(path, "fit file"), str(path), file_sha256(path))


# ----------------------------------------------------------------------------------------------
# parameters of a case by dotted path (the case layer's field paths)
# ----------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Parameter:
    """One varied case field: the name the user gave and the resolved field path."""

    name: str  # as the user gave it
    field: FieldPath

    @property
    def path(self) -> str:
        return self.field.text

    @property
    def dimension(self) -> str | None:
        return self.field.dimension

    @property
    def unit(self) -> str:
        return self.field.unit or "-"

    @property
    def lower(self) -> float:  # [unit] the field's bound in the schema
        return self.field.lower

    @property
    def upper(self) -> float:
        return self.field.upper

    @property
    def lower_strict(self) -> bool:
        return self.field.lower_strict

    @property
    def start(self) -> float:  # [unit] the value in the starting case
        return float(self.field.base_value)

    @property
    def positive(self) -> bool:
        return self.lower >= 0.0 and self.start > 0.0


FITTABLE = ("model", "contact", "loads")  # the physics; integrator, solver, guards, ... are numerics


def resolve_parameter(case, name: str) -> Parameter:
    """The case field ``name`` (a short name or a dotted path under model, contact or loads)."""
    path = ALIASES.get(name, name)
    if path.startswith("model.lattice.") and case.model.kind != "lattice":
        raise CaseError("--vary", name, "a lattice parameter, but the case's model is custom; give the dotted path "
                        "of a custom field, e.g. model.springs[0].stiffness")
    fp = resolve(case, path, "--vary")
    if fp.steps[0] not in FITTABLE:
        raise CaseError("--vary", name, f"a field of the model, the contact or the loads ({', '.join(FITTABLE)}); "
                        "numerical settings are not fitted")
    if not (fp.numeric and fp.continuous):
        raise CaseError("--vary", name, f"a real-valued field ({path} is {type(fp.base_value).__name__})")
    return Parameter(name, fp)


def set_parameters(case: BaseModel, params: Sequence[Parameter], values: Sequence[float]) -> BaseModel:
    """A copy of ``case`` with the parameters set to ``values`` (SI), validated as a case file."""
    return case.replace({p.path: float(v) for p, v in zip(params, values)})


# ----------------------------------------------------------------------------------------------
# the fit
# ----------------------------------------------------------------------------------------------


@dataclass
class LumpedFit:
    """The result of :func:`fit_lumped`."""

    case: BaseModel  # the fitted case (LumpedCase)
    start_case: BaseModel
    parameters: list[Parameter]
    theta: np.ndarray  # (p,) SI
    ci: Intervals
    at_bound: np.ndarray
    markers: dict  # marker -> node name
    time: np.ndarray  # (n,) [s] model time of the kept samples
    measured: dict  # marker -> (n, 2) [m] in the case frame (+ the fitted offsets); nan: not measured
    simulated: dict  # marker -> (n, 2) [m]
    reference: str
    offsets: dict  # "x_<marker>" -> fitted frame offset [m] (reference "offset"; 0 for "absolute")
    rms: float  # [m] over all coordinates
    rms_per_marker: dict  # marker -> [m]
    n_residuals: int
    cost: float  # 0.5 sum r^2 [m^2]
    n_sim: int  # simulations run
    wall_time: float  # [s]
    status: str
    source_doc: dict | None  # the case file's own TOML (kept, with the values replaced)
    case_source: str
    data: MarkerData
    fit_file: FitFile
    warnings: list[str] = field(default_factory=list)

    def parameter_rows(self) -> list[dict]:
        rows = []
        for i, p in enumerate(self.parameters):
            rows.append({"name": p.name, "path": p.path, "value": float(self.theta[i]), "unit": p.unit,
                         "start": p.start, "stderr": float(self.ci.stderr[i]),
                         "ci95": [float(self.ci.low[i]), float(self.ci.high[i])], "at_bound": bool(self.at_bound[i])})
        return rows

    def case_toml(self) -> str:
        """The fitted case file: the original file's keys (or the resolved case) with the fitted values."""
        if self.source_doc is not None:
            doc = copy.deepcopy(self.source_doc)
            for p, v in zip(self.parameters, self.theta):
                set_value(doc, p.field.steps, p.field.sampled(v)[0])
        else:
            doc = to_document(self.case)
        doc["name"] = self.case.name
        names = ", ".join(f"{p.name} = {float(v):.6g} {p.unit}" for p, v in zip(self.parameters, self.theta))
        doc["description"] = f"fitted by fingersim fit lumped ({names}); start: {self.start_case.name}"
        header = (f"Fitted by `fingersim fit lumped` from {self.case_source} to {self.data.source or '<arrays>'}"
                  + (f" (sha256 {self.data.sha256})" if self.data.sha256 else "")
                  + f".\nVaried: {names}. RMS {self.rms * 1e6:.4g} um over {self.n_residuals} coordinates; "
                  "see fit.json for the intervals.")
        return dumps(doc, header=header)

    def write(self, out: str | Path, figures: bool = True) -> list[Path]:
        """Write ``<case>.toml`` (the fitted case), ``fit.json``, ``fit_paths.csv`` and
        (figures) ``fit_paths.png`` into ``out``."""
        out = Path(out)
        text = self.case_toml()
        back = parse_case(tomllib.loads(text))  # the file must read back as the fitted case
        for p, v in zip(self.parameters, self.theta):
            got = value_at(back, p.field.steps)
            if not math.isclose(got, float(v), rel_tol=1e-12, abs_tol=1e-300):
                raise RuntimeError(f"{p.path}: the fitted case reads back {got!r}, not {float(v)!r}")
        case_path = out / f"{self.case.name}.toml"
        write_text(case_path, text)
        paths = [case_path]
        write_json(out / "fit.json", self.record(case_path))
        paths.append(out / "fit.json")
        write_text(out / "fit_paths.csv", self.paths_csv())
        paths.append(out / "fit_paths.csv")
        if figures:
            paths.append(plot_lumped_fit(self, out / "fit_paths.png", title=f"{self.case.name}: measured vs simulated"))
        return paths

    def record(self, case_path: Path | None = None) -> dict:

        return {
            "case": self.case.name,
            "start_case": self.case_source,
            "fitted_case": None if case_path is None else str(case_path),
            "fingersim_version": __version__,
            "parameters": self.parameter_rows(),
            "rms": self.rms,
            "rms_per_marker": self.rms_per_marker,
            "n_residuals": self.n_residuals,
            "cost": self.cost,
            "dof": self.ci.dof,
            "residual_variance": self.ci.s2,
            "jacobian_condition": self.ci.condition,
            "markers": self.markers,
            "reference": self.reference,
            "offsets": self.offsets,
            "time_offset": self.fit_file.offset,
            "window": None if self.fit_file.window is None else list(self.fit_file.window),
            "data": {"source": self.data.source, "sha256": self.data.sha256},
            "fit_file": {"source": self.fit_file.source, "sha256": self.fit_file.sha256},
            "simulations": self.n_sim,
            "wall_time": self.wall_time,
            "status": self.status,
            "warnings": self.warnings,
            "units": {"rms": "m", "rms_per_marker": "m", "offsets": "m", "cost": "m^2", "time_offset": "s", "window": "s",
                      "wall_time": "s", "parameters": "per row"},
        }

    def paths_csv(self) -> str:
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        cols, data = ["time [s]"], [self.time]
        for mk in self.markers:
            for ax in (0, 1):
                if np.isfinite(self.measured[mk][:, ax]).any():
                    cols += [f"{'xy'[ax]}_{mk} measured [m]", f"{'xy'[ax]}_{mk} simulated [m]"]
                    data += [self.measured[mk][:, ax], self.simulated[mk][:, ax]]
        w.writerow(cols)
        for row in np.column_stack(data):
            w.writerow([repr(float(x)) for x in row])
        return buf.getvalue()


class _Simulator:
    """theta -> the simulated coordinates at the kept data times (counts the runs)."""

    def __init__(self, case, params, node_idx, axes, times):
        self.case, self.params = case, params
        self.node_idx = node_idx  # (n_cols,) node index per residual column
        self.axes = axes  # (n_cols,) 0/1
        self.times = times  # (n,) model times
        i = case.integrator
        n_steps = int(math.ceil(max(times[-1], 0.0) / i.dt - 1e-9))
        # run to the last kept sample, every step recorded (validated: plain numbers are SI here)
        self.integrator = i.model_copy(update={"duration": max(n_steps, 1) * i.dt})
        self.output = case.output.model_copy(update={"every": 1})
        self.n_sim = 0
        self.failures = 0  # trial runs that raised SimulationError

    def __call__(self, theta) -> np.ndarray:
        """(n, n_cols) [m] simulated coordinates at the data times."""
        case = set_parameters(self.case, self.params, theta)
        model = build_lumped_model(case)
        self.n_sim += 1
        traj = simulate(model, self.integrator, case.solver, self.output, case.guards)
        X = model.X0[self.node_idx, self.axes][None, :] + traj.q[:, 2 * self.node_idx + self.axes]
        out = np.empty((len(self.times), len(self.node_idx)))
        for j in range(len(self.node_idx)):
            out[:, j] = np.interp(self.times, traj.t, X[:, j])  # t < 0: the initial state, at rest
        return out


def _bounds_for(p: Parameter, given, label: str) -> tuple[float, float]:
    """(min, max) [SI] of a parameter: the fit file's ``(key, [MIN, MAX])`` or a factor 100
    around a positive start; always within the field's own bounds."""
    key, raw = given if given is not None else (p.name, None)
    if raw is None:
        if p.positive:
            lo, hi = p.start / 100.0, p.start * 100.0
        else:
            lo, hi = -math.inf, math.inf
    else:
        vals = []
        for i, v in enumerate(raw):
            f = f"{label}: bounds.{key}[{i}]"
            if p.dimension is None:
                if isinstance(v, bool) or not isinstance(v, (int, float)):
                    raise CaseError(f, v, "a number (dimensionless parameter)")
                vals.append(float(v))
            else:
                vals.append(parse_quantity(v, p.dimension, f))
        lo, hi = vals
        if not lo < hi:
            raise CaseError(f"{label}: bounds.{key}", raw, "MIN < MAX")
        if not lo <= p.start <= hi:
            raise CaseError(f"{label}: bounds.{key}", raw, f"must contain the case's value {p.start:g} {p.unit}")
    lo = max(lo, p.lower)
    hi = min(hi, p.upper)
    if p.lower_strict and lo <= p.lower:
        lo = p.lower + (1e-9 * abs(p.start) if p.start else 1e-12)
    if p.positive and lo <= 0:
        lo = p.start * 1e-6
    return lo, hi


class _Problem:
    """The residual function of a lumped fit in the scaled variables ``x`` (see the module docstring)."""

    def __init__(self, case, params, node_idx, axes, times, meas, n_off, bounds):
        self.params = params
        self.sim = _Simulator(case, params, node_idx, axes, times)
        self.meas = meas  # (n, n_cols) [m]
        self.n_off = n_off
        self.start = np.array([pp.start for pp in params])
        self.scale = np.array([abs(v) if v != 0 else 1.0 for v in self.start])
        self.positive = np.array([pp.positive for pp in params])
        self.lo = np.array([self._x_of(b[0], j) for j, b in enumerate(bounds)])
        self.hi = np.array([self._x_of(b[1], j) for j, b in enumerate(bounds)])
        self.big = None  # residual value of a failed trial run

    @property
    def p(self) -> int:
        return len(self.params)

    def _x_of(self, v: float, j: int) -> float:
        if not math.isfinite(v):
            return v
        return math.log(v / self.start[j]) if self.positive[j] else (v - self.start[j]) / self.scale[j]

    def theta(self, x) -> np.ndarray:
        """Parameters [SI] at x."""
        x = np.asarray(x, dtype=float)
        return np.where(self.positive, self.start * np.exp(np.where(self.positive, x, 0.0)), self.start + self.scale * x)

    def dtheta_dx(self, x) -> np.ndarray:
        return np.where(self.positive, self.theta(x), self.scale)

    def differences(self, theta) -> np.ndarray:
        """(n, n_cols) [m] simulated minus measured (offset-projected). Raises SimulationError."""
        d = self.sim(theta) - self.meas
        if self.n_off:
            d = d - d.mean(axis=0)[None, :]
        return d

    def __call__(self, x) -> np.ndarray:
        """The residual vector [m]; a failed trial simulation gives a large constant one."""
        try:
            return self.differences(self.theta(x)).ravel()
        except SimulationError:
            self.sim.failures += 1
            if self.big is None:
                raise
            return self.big


def fit_lumped(case, data: str | Path | MarkerData, vary: Sequence[str], fit_file: str | Path | FitFile | dict,
               *, starts: int = 4, candidates: int = 64, spread: float = 1.5, seed: int = 0, diff_step: float = 1e-3,
               max_nfev: int = 60, progress: ProgressFn | None = None) -> LumpedFit:
    """Fit case parameters ``vary`` to marker trajectories.

    ``case``: a case file, a shipped case name or a LumpedCase; ``data``: a marker CSV
    (:func:`fingersim.fit.data.read_markers`) or MarkerData; ``fit_file``: the alignment and the
    marker -> node map (path, dict or FitFile); ``candidates`` points within a factor ``spread``
    of the case's values are screened and the ``starts`` best refined. Raises CaseError on bad
    input, SimulationError if the simulation fails at the case's values.
    """
    t_start = _time.perf_counter()
    if not 1 <= int(starts) <= 100:
        raise CaseError("--starts", starts, "1 <= starts <= 100")
    if not 0 <= int(candidates) <= 100000:
        raise CaseError("--candidates", candidates, "0 <= candidates <= 100000")
    if not spread > 1.0:
        raise CaseError("--spread", spread, "a factor > 1")
    if not 0.0 < diff_step < 0.1:
        raise CaseError("--diff-step", diff_step, "0 < diff_step < 0.1")
    source_doc = None
    if isinstance(case, LumpedCase):
        case_source = f"<LumpedCase {case.name}>"
    else:
        path = resolve_case_path(case)
        case_source = str(path)
        c = load_case(path)
        if not isinstance(c, LumpedCase):
            raise CaseError("CASE", str(case), "a lumped case (engine = \"lumped\")")
        source_doc = tomllib.loads(Path(path).read_text(encoding="utf-8"))  # load_case has read it already
        case = c
    ff = fit_file if isinstance(fit_file, FitFile) else (
        parse_fit_file(fit_file) if isinstance(fit_file, dict) else read_fit_file(fit_file))
    md = data if isinstance(data, MarkerData) else read_markers(data)
    if not vary:
        raise CaseError("--vary", "", f"at least one parameter, e.g. k_T,mu; short names: {', '.join(ALIASES)}")
    if len(set(vary)) != len(vary):
        raise CaseError("--vary", ",".join(vary), "each parameter once")
    params = [resolve_parameter(case, v) for v in vary]
    paths = [pp.path for pp in params]
    if len(set(paths)) != len(paths):
        raise CaseError("--vary", ",".join(vary), "each case field once (a short name and its path are the same field)")
    bounds_by_path = {}
    for b in ff.bounds:  # by short name or dotted path, as --vary
        path = ALIASES.get(b, b)
        if path not in paths:
            raise CaseError(f"{ff.source}: bounds.{b}", ff.bounds[b], f"bounds only for varied parameters ({', '.join(vary)})")
        bounds_by_path[path] = (b, ff.bounds[b])
    names = list(build_lumped_model(case).node_names)
    data_markers = md.markers
    for mk in data_markers:
        if mk not in ff.markers and mk not in ff.ignore:
            raise CaseError(f"{md.source}: marker", mk, f"not in the fit file's [markers] ({', '.join(ff.markers)}); "
                            "map it to a node or list it in ignore = [...]")
    node_of = {}
    for mk, ref in ff.markers.items():
        if mk not in data_markers:
            raise CaseError(f"{ff.source}: markers.{mk}", ref, f"a marker of the data ({', '.join(data_markers)})")
        if isinstance(ref, int):
            if not 0 <= ref < len(names):
                raise CaseError(f"{ff.source}: markers.{mk}", ref, f"a node index 0..{len(names) - 1}")
            node_of[mk] = ref
        else:
            if ref not in names:
                raise CaseError(f"{ff.source}: markers.{mk}", ref, f"a node of the case: {', '.join(names)}")
            node_of[mk] = names.index(ref)
    tm = md.time - ff.offset
    keep = (tm >= 0.0) | (ff.before == "rest")
    if ff.window is not None:
        keep &= (tm >= ff.window[0]) & (tm <= ff.window[1])
    if keep.sum() < 2:
        raise CaseError(f"{ff.source}: time", f"offset {ff.offset:g} s",
                        f"at least two samples{' at model times >= 0' if ff.before == 'drop' else ''}"
                        f"{' inside the window' if ff.window else ''} "
                        f"(data from {md.time[0]:g} to {md.time[-1]:g} s)")
    times = tm[keep]
    cols = [(mk, ax) for (mk, ax) in md.columns if mk in node_of]
    meas = np.column_stack([md.columns[c][keep] for c in cols])
    n_off = len(cols) if ff.reference == "offset" else 0
    if meas.size <= len(params) + n_off:
        raise CaseError(f"{md.source}", f"{meas.size} measured coordinates",
                        f"more than the {len(params)} varied parameters" + (f" + {n_off} frame offsets" if n_off else ""))
    bounds = [_bounds_for(pp, bounds_by_path.get(pp.path), ff.source) for pp in params]
    problem = _Problem(case, params, np.array([node_of[mk] for mk, _ in cols]), np.array([ax for _, ax in cols]),
                       times, meas, n_off, bounds)
    engine_log = logging.getLogger("fingersim.engine.lumped.simulate")
    quiet = _QuietEngine()
    engine_log.addFilter(quiet)  # failed trial runs are expected while exploring; counted below
    try:
        res, ci, rough = _solve(problem, starts, candidates, spread, seed, diff_step, max_nfev, progress)
    finally:
        engine_log.removeFilter(quiet)
    theta = problem.theta(res.x)
    r = res.fun
    simx = problem.sim(theta)
    off = (simx - meas).mean(axis=0) if n_off else np.zeros(len(cols))
    meas_case = meas + off[None, :]
    measured, simulated, rms_m = {}, {}, {}
    for mk in ff.markers:
        m_arr = np.full((len(times), 2), np.nan)
        s_arr = np.full((len(times), 2), np.nan)
        for j, (cm, ax) in enumerate(cols):
            if cm == mk:
                m_arr[:, ax] = meas_case[:, j]
                s_arr[:, ax] = simx[:, j]
        measured[mk], simulated[mk] = m_arr, s_arr
        d = (s_arr - m_arr)[np.isfinite(m_arr)]
        rms_m[mk] = float(np.sqrt(np.mean(d ** 2)))
    at_bound = (np.abs(res.x - problem.lo) < 1e-8) | (np.abs(res.x - problem.hi) < 1e-8)
    warnings = []
    if rough:
        warnings.append(f"the objective is not smooth at the result in {', '.join(rough)} (one-sided differences "
                        "give standard errors more than 1.5x apart): the widest intervals are kept")
    if np.any(at_bound):
        warnings.append(f"on a bound: {', '.join(pp.name for pp, b in zip(params, at_bound) if b)}")
    if res.status == 0:
        warnings.append(f"stopped after max_nfev = {max_nfev} evaluations before converging")
    if problem.sim.failures:
        log.info("%d trial simulations failed (e.g. the lattice overturned) and were rejected", problem.sim.failures)
    for w in warnings:
        log.info(w)  # returned in .warnings: the caller reports them
    fitted = set_parameters(case, params, theta).model_copy(update={"name": f"{case.name}_fitted"})
    return LumpedFit(case=fitted, start_case=case, parameters=params, theta=theta, ci=ci, at_bound=at_bound,
                     markers={mk: names[i] for mk, i in node_of.items()}, time=times, measured=measured,
                     simulated=simulated, reference=ff.reference,
                     offsets={f"{'xy'[ax]}_{mk}": float(o) for (mk, ax), o in zip(cols, off)},
                     rms=float(np.sqrt(np.mean(r ** 2))), rms_per_marker=rms_m, n_residuals=len(r),
                     cost=0.5 * float(r @ r), n_sim=problem.sim.n_sim, wall_time=_time.perf_counter() - t_start,
                     status=res.message, source_doc=source_doc, case_source=case_source, data=md, fit_file=ff,
                     warnings=warnings)


def _solve(problem: _Problem, starts, candidates, spread, seed, diff_step, max_nfev, progress):
    """Multi-start trf; then the intervals (see below). Returns (result, Intervals, rough names)."""
    p, lo, hi = problem.p, problem.lo, problem.hi
    try:
        r0 = problem(np.zeros(p))
    except SimulationError as e:
        raise SimulationError(f"the simulation fails at the case's values: {e}") from None
    problem.big = np.full(len(r0), 10.0 * max(1e-3, float(np.abs(r0).max())))
    # screening: the case's values and `candidates` scrambled-Halton points in the box of a factor
    # `spread` around them; the `starts` best (lowest cost) are refined
    x_starts = [np.clip(np.zeros(p), lo, hi)]
    if candidates > 0:
        u = qmc.Halton(d=p, scramble=True, seed=seed).random(candidates)
        amp = np.array([math.log(spread) if pp.positive else spread - 1.0 for pp in problem.params])
        pool = [(float(r0 @ r0), x_starts[0])]
        for row in u:
            x = np.clip((2.0 * row - 1.0) * amp, lo + 1e-9, hi - 1e-9)
            r = problem(x)
            pool.append((float(r @ r), x))
        pool.sort(key=lambda c: c[0])
        x_starts = [x for _, x in pool[:starts]]
    best = None
    for i, x0 in enumerate(x_starts):
        if progress is not None:
            progress(i, len(x_starts), f"start {i + 1}/{len(x_starts)}")
        res_i = least_squares(problem, x0, jac="2-point", diff_step=diff_step, bounds=(lo, hi), method="trf",
                              x_scale=1.0, max_nfev=max_nfev)
        log.info("start %d: cost %.6g m^2 at %s", i + 1, res_i.cost, problem.theta(res_i.x))
        if best is None or res_i.cost < best.cost:
            best = res_i
    if progress is not None:
        progress(len(x_starts), len(x_starts), "done")
    res = best
    theta = problem.theta(res.x)
    r = res.fun
    # The intervals from forward and backward differences, each at steps diff_step and
    # diff_step/4, at the result. The widest set is kept: at a kink of the piecewise-smooth
    # objective (a contact that switches at a step boundary) the slopes on either side can be
    # several times the smooth one, and so the intervals several times too narrow.
    dtheta_dx = problem.dtheta_dx(res.x)
    cis = []
    for step in (diff_step, diff_step / 4.0):
        for sgn in (1.0, -1.0):
            J_x = np.empty((len(r), p))
            for j in range(p):
                h = step * max(1.0, abs(res.x[j]))
                s_j = sgn if lo[j] <= res.x[j] + sgn * h <= hi[j] else -sgn
                xj = res.x.copy()
                xj[j] += s_j * h
                J_x[:, j] = s_j * (problem(xj) - r) / h
            cis.append(intervals(theta, r, J_x / dtheta_dx[None, :], nuisance=problem.n_off))
    with np.errstate(divide="ignore"):
        widths = [float(np.sum(np.log(c.stderr))) for c in cis]
    ci = cis[int(np.argmax(widths))]
    se = np.array([c.stderr for c in cis])
    ratio = se.max(0) / np.maximum(se.min(0), 1e-300)
    log.debug("standard errors (steps h, h/4; forward, backward): %s", se)
    return res, ci, [pp.name for pp, q in zip(problem.params, ratio) if q > 1.5]


class _QuietEngine(logging.Filter):
    """Drops the engine's error records while a fit explores parameters (a failed trial run is
    an expected event there; the fit counts and reports them)."""

    def __init__(self):
        super().__init__()
        self.dropped = 0

    def filter(self, record: logging.LogRecord) -> bool:
        self.dropped += 1
        return False

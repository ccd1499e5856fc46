r"""The fingertip section: geometry, a structured quadratic mesh (gmsh) and element geometry helpers.

Geometry
--------
Half of a transverse fingertip section (plane strain), symmetry line ``x = 0``, base on ``y = 0``.
A reference semi-ellipse with semi-axes ``A`` (along x) and ``B`` (along y)::

    E(theta) = (A cos theta, B sin theta),      theta in [0, pi/2]   (pi/2: symmetry line, 0: base)
    n(theta) = (B cos theta, A sin theta) / g,   g = |E'(theta)| = sqrt(A^2 sin^2 + B^2 cos^2)
    kappa(theta) = A B / g^3                     (curvature; radius of curvature 1/kappa)

and its exact offset at distance ``t`` (the skin thickness) along the normal, ``E +- t n``:

* ``"uniform_skin"``: the bone is the ellipse ``A = bone_half_width``, ``B = bone_height``; the
  outer surface is ``E + t n`` (always valid: the ellipse is convex);
* ``"fixed_outer"``: the outer surface is the ellipse ``A = outer_half_width``,
  ``B = outer_height``; the bone is ``E - t n``, valid (no cusps) for ``t < min(B^2/A, A^2/B)``,
  the smallest radius of curvature.

The normal of an offset curve is the normal of its ellipse, so the lines ``theta = const`` are
straight segments of length ``t`` normal to both the bone and the surface: the skin is the strip
``{E(theta) + d n(theta), d in [0, t] (or [-t, 0])}``. Its area follows from the Jacobian
``(1 + d kappa) ds dd`` of that map (Steiner's formula for parallel curves)::

    area = t L + (t^2 / 2) * (pi / 2)      (outward offset, L = quarter perimeter of the bone)
    area = t L - (t^2 / 2) * (pi / 2)      (inward offset, L = quarter perimeter of the surface)

since the normal turns by ``pi/2`` along a quarter ellipse; ``L = A E(1 - B^2/A^2)`` with ``E(m)``
the complete elliptic integral of the second kind (parameter ``m``).

The exact ellipse is a gmsh ellipse arc; the offset curve is a gmsh (Catmull-Rom) spline through
exact offset points ``E + t n``, with enough points that its distance to the exact offset is below
``OFFSET_TOLERANCE * t`` (measured on the built curves, stored in ``Mesh.info["offset_error"]``).

Mesh
----
The parameters are the case's geometry section (:class:`fingersim.case.fe.Geometry`, which
holds their defaults). A structured (transfinite) mapped mesh of the strip: ``n_through``
elements through the thickness (``None``: ``round(t / contact_size)``, square elements under
the plate), and along the arc a uniform size ``contact_size`` over the first ``refine_width`` of
the outer surface (arc length from ``x = 0``, under the plate), then sizes growing in geometric
progression up to about ``far_size`` at the base. ``refinement`` divides the three sizes and
multiplies ``n_through`` (``refine_width`` is geometry and is kept); :func:`geometry_for_dof`
picks it for a target number of degrees of freedom, :func:`mesh_dof` counts them without gmsh.
:func:`check_geometry` refuses sections that cannot be meshed sensibly, naming the field. Sizes
are measured on the outer surface. The strip is cut into blocks by normal lines (each block
turning by at most ``MAX_BLOCK_TURN``), so that the mapped node lines stay close to the normals
although the bone and the surface have different lengths. Quadrilaterals (``CPE8``,
recombined, second-order incomplete = serendipity) or triangles (``CPE6``) of the same strip.
Nodes are renumbered compactly by reverse Cuthill-McKee; every element is counter-clockwise
(Abaqus ordering, see :mod:`fingersim.model.fe.mesh`).

Full section, layers, block
---------------------------
``section = "full"``: the half mesh and its exact mirror image ``(x, y) -> (-x, y)``, joined on
the symmetry line (:func:`mirrored`). ``layers`` (from the surface inwards, thicknesses ``t_k``):
the strip is cut by the interface curves ``E + d_k n`` (exact offsets of the ellipse, as the
surface; splines within ``OFFSET_TOLERANCE * t`` like it), each layer meshed with about
``t_k n_through / t`` elements through it (at least one), the same arc layout on every curve, so
the mesh conforms to the interfaces; each layer is an element set. ``variant = "block"``
(:func:`block_mesh`): a structured mesh of the rectangle with uniform rows per layer.

Element geometry
----------------
The isoparametric map ``x(xi) = sum_a N_a(xi) x_a``; ``det J = det(dx/dxi)`` at the Gauss points
(3 x 3 Gauss-Legendre for ``CPE8``, the 6-point degree-4 rule of Dunavant (1985) for ``CPE6``),
area ``= sum_q w_q det J_q`` (exact for both: ``det J`` is a polynomial the rules integrate).

References
----------
* Abaqus Analysis User's Guide, "Two-dimensional solid element library" (CPE8, CPE6 node and face
  numbering).
* gmsh reference manual, "Node ordering" (elements 9 = 6-node triangle, 16 = 8-node quadrangle:
  corners, then mid-edge nodes 1-2, 2-3, 3-4 (3-1)) -- the same as Abaqus.
* D. A. Dunavant (1985), High degree efficient symmetrical Gaussian quadrature rules for the
  triangle, IJNME 21, 1129-1148.
* T. J. Willmore (1959), An Introduction to Differential Geometry, parallel curves (Steiner).
"""
from __future__ import annotations

import logging
import math
import threading
import time
from contextlib import contextmanager
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from fingersim.case.fe import Geometry
from fingersim.errors import CaseError, SimulationError
from fingersim.model.fe.mesh import Mesh

log = logging.getLogger(__name__)

ELEMENTS = ("CPE8", "CPE6")

OFFSET_TOLERANCE = 1e-3  # max distance of the offset spline from the exact offset, relative to t
MAX_BLOCK_TURN = math.radians(7.5)  # max turn of the normal across one mapped block [rad]
MAX_GROWTH = 1.3  # max ratio of consecutive element sizes along the arc
# What check_geometry accepts (a fingertip section, meshed by a 2D direct solver's budget):
DIMENSION_RANGE = (1e-4, 0.1)  # [m] every dimension of the section: 0.1 mm to 10 cm (one decimetre)
MAX_ELEMENTS = 500_000  # at most this many elements (~1.5 M nodes as CPE8): beyond, a unit slip
SECTION_DIMENSIONS = ("skin_thickness", "bone_half_width", "bone_height", "outer_half_width", "outer_height")
SIZE_FIELDS = ("contact_size", "far_size", "n_through")  # with refinement, what sets the element count

# gmsh element types (gmsh reference manual, "MSH file format")
GMSH_QUAD8 = 16
GMSH_TRI6 = 9

# Abaqus faces: local (corner, corner, mid-side) nodes of face k (S1, S2, ...), counter-clockwise
FACES = {
    "CPE8": np.array([[0, 1, 4], [1, 2, 5], [2, 3, 6], [3, 0, 7]]),
    "CPE6": np.array([[0, 1, 3], [1, 2, 4], [2, 0, 5]]),
}
# the same element traversed the other way round (a clockwise element made counter-clockwise)
_REVERSED = {
    "CPE8": np.array([0, 3, 2, 1, 7, 6, 5, 4]),
    "CPE6": np.array([0, 2, 1, 5, 4, 3]),
}

_GMSH_LOCK = threading.Lock()  # gmsh is one global state per process


# ---------------------------------------------------------------------------------------------
# the section's derived geometry and its checks
# ---------------------------------------------------------------------------------------------

def ellipse_axes(g: Geometry) -> tuple[float, float]:
    """Semi-axes (A, B) [m] of the exact ellipse: the bone (uniform_skin) or the surface."""
    if g.variant == "uniform_skin":
        return g.bone_half_width, g.bone_height
    return g.outer_half_width, g.outer_height


def skin_side(g: Geometry) -> float:
    """+1: the skin is outside the exact ellipse (uniform_skin), -1: inside (fixed_outer)."""
    return 1.0 if g.variant == "uniform_skin" else -1.0


def bone_top(g: Geometry) -> float:
    """y [m] of the bone on the symmetry line."""
    _, b = ellipse_axes(g)
    return b if g.variant == "uniform_skin" else b - g.skin_thickness


def surface_top(g: Geometry) -> float:
    """y [m] of the outer surface on the symmetry line (directly below the plate)."""
    return bone_top(g) + g.skin_thickness


def bone_length(g: Geometry) -> float:
    """Arc length [m] of the skin-bone interface (quarter, from x = 0 to the base)."""
    a, b = ellipse_axes(g)
    return quarter_perimeter(a, b) - g.skin_thickness * math.pi / 2 * (skin_side(g) < 0)


def surface_length(g: Geometry) -> float:
    """Arc length [m] of the outer surface (from x = 0 to the base)."""
    a, b = ellipse_axes(g)
    return quarter_perimeter(a, b) + g.skin_thickness * math.pi / 2 * (skin_side(g) > 0)


def skin_area(g: Geometry) -> float:
    """Exact skin area [m^2] of the section: ``t L +- pi t^2 / 4`` for the half (module
    docstring), twice that for the full section."""
    a, b = ellipse_axes(g)
    t = g.skin_thickness
    return (t * quarter_perimeter(a, b) + skin_side(g) * math.pi * t * t / 4.0) * _halves(g)


BLOCK_NODE_SETS = ("bottom", "top", "left", "right", "surface")


def node_set_names(g: Geometry) -> tuple[str, ...]:
    """The node sets of the parametric mesh of ``g`` (known without meshing it)."""
    if g.variant == "block":
        return BLOCK_NODE_SETS
    names = ("base", "bone", "surface")
    return names + ("symmetry",) if g.section == "half" else names


def check_geometry(g: Geometry) -> None:
    """Refuse a fingertip section that cannot be meshed sensibly, with a CaseError naming the
    field the user wrote (``geometry.contact_size``), its value and what is allowed.

    In this order:

    * every dimension of the section (:data:`SECTION_DIMENSIONS`, both variants' ones) is
      within :data:`DIMENSION_RANGE` (0.1 mm to 10 cm: a fingertip, not a unit slip);
    * ``fixed_outer``: the skin is thinner than the smallest radius of curvature of the outer
      ellipse (a thicker inward offset has cusps);
    * the element sizes ``h0 = contact_size / refinement`` (under the plate) and
      ``h1 = far_size / refinement`` (at the base) are finite and positive, grow away from
      the contact (``far_size >= contact_size``), and are no larger than what they mesh: h0 at
      most the skin thickness and the refined width (at least one element through the skin
      and across ``refine_width``), h1 at most the outer surface's arc length, which also
      bounds ``refine_width``;
    * the mesh has at most :data:`MAX_ELEMENTS` elements (estimated from the sizes, then
      counted from the layout).

    A size rule broken by ``h0`` or ``h1`` blames the size field, or ``refinement`` if that is
    what differs from its default while the size field does not. Too many elements blames the
    field among ``contact_size``, ``far_size``, ``n_through`` and ``refinement`` (those that
    differ from their defaults) whose default alone would shrink the mesh the most.
    """
    if not isinstance(g, Geometry):
        raise CaseError("geometry", type(g).__name__, "a fingersim.case.fe.Geometry section")
    if g.variant == "block":
        return _check_block(g)
    lo, hi = DIMENSION_RANGE
    for name in SECTION_DIMENSIONS:
        v = getattr(g, name)
        if not (math.isfinite(v) and lo <= v <= hi):
            raise CaseError(f"geometry.{name}", _m(v), f"a fingertip dimension within {lo * 1e3:g} mm .. "
                                                       f"{hi * 1e2:g} cm; check the units")
    t = g.skin_thickness
    if g.variant == "fixed_outer":
        a, b = g.outer_half_width, g.outer_height
        r_min = min(b * b / a, a * a / b)
        if not t < r_min:
            raise CaseError("geometry.skin_thickness", _m(t),
                            f"< {r_min:g} m, the smallest radius of curvature of the outer ellipse "
                            f"(min(b^2/a, a^2/b)): a thicker inward offset has cusps")
    length = surface_length(g)
    h0, h1 = g.contact_size / g.refinement, g.far_size / g.refinement
    for name, h in (("contact_size", h0), ("far_size", h1)):
        if not (math.isfinite(h) and h > 0.0):
            field = _size_blame(g, name)
            raise CaseError(f"geometry.{field}", _value(g, field),
                            f"needs {name} / refinement finite and > 0 (here {h:g} m)")
    if g.far_size < g.contact_size:
        changed = _changed(g)
        field = "contact_size" if ("contact_size" in changed and "far_size" not in changed) else "far_size"
        other = "far_size" if field == "contact_size" else "contact_size"
        relation = "<=" if field == "contact_size" else ">="
        raise CaseError(f"geometry.{field}", _value(g, field),
                        f"{relation} {other} ({getattr(g, other):g} m): sizes grow away from the contact")
    if g.refine_width > length:
        raise CaseError("geometry.refine_width", _m(g.refine_width),
                        f"<= {length:g} m, the arc length of the outer surface")
    for name, h, limit, bound, what in (
            ("contact_size", h0, t, "skin_thickness", "the skin thickness (one element through it)"),
            ("contact_size", h0, g.refine_width, "refine_width", "refine_width (one element across it)"),
            ("far_size", h1, length, None, "the arc length of the outer surface")):
        if h > limit:
            field = _size_blame(g, name, bound)
            raise CaseError(f"geometry.{field}", _value(g, field),
                            f"needs {name} / refinement = {h:g} m at most {limit:g} m, {what}")
    n = _element_count(g)
    if n > MAX_ELEMENTS:
        changed = [f for f in (*SIZE_FIELDS, "refinement") if f in _changed(g)] or ["contact_size"]
        field = min(changed, key=lambda f: _element_count(g.model_copy(update={f: getattr(_default(), f)})))
        hint = "" if field in ("refinement", "n_through") else "; check the units"
        raise CaseError(f"geometry.{field}", _value(g, field),
                        f"a mesh of at most {MAX_ELEMENTS} elements (this one: about {n:.3g}){hint}")


def _check_block(g: Geometry) -> None:
    """:func:`check_geometry` of the block: its width and height within :data:`DIMENSION_RANGE`,
    the element size ``element_size / refinement`` finite, positive and at most the width and
    the height, at most :data:`MAX_ELEMENTS` elements."""
    lo, hi = DIMENSION_RANGE
    for name in ("block_width", "block_height"):
        v = getattr(g, name)
        if not (math.isfinite(v) and lo <= v <= hi):
            raise CaseError(f"geometry.{name}", _m(v), f"a dimension within {lo * 1e3:g} mm .. {hi * 1e2:g} cm; "
                                                       "check the units")
    h = g.element_size / g.refinement
    field = "refinement" if "refinement" in _changed(g) and "element_size" not in _changed(g) else "element_size"
    if not (math.isfinite(h) and h > 0.0):
        raise CaseError(f"geometry.{field}", _value(g, field), f"needs element_size / refinement finite and > 0 "
                                                                f"(here {h:g} m)")
    limit = min(g.block_width, g.block_height)
    if h > limit:
        raise CaseError(f"geometry.{field}", _value(g, field), f"needs element_size / refinement = {h:g} m at most "
                        f"{limit:g} m, the block's width and height (one element across each)")
    n = g.block_width / h * g.block_height / h * (2 if g.element == "CPE6" else 1)
    if n <= MAX_ELEMENTS:
        nx, ny = block_divisions(g)
        n = nx * sum(ny) * (2 if g.element == "CPE6" else 1)
    if n > MAX_ELEMENTS:
        raise CaseError(f"geometry.{field}", _value(g, field),
                        f"a mesh of at most {MAX_ELEMENTS} elements (this one: about {n:.3g}); check the units")


def block_divisions(g: Geometry) -> tuple[int, tuple[int, ...]]:
    """Elements across the block (nx) and through each layer, from the top down (sizes checked)."""
    h = g.element_size / g.refinement
    return max(1, round(g.block_width / h)), tuple(max(1, round(t / h)) for t in g.layer_thicknesses())


@lru_cache(maxsize=1)
def _default() -> Geometry:
    return Geometry()


def _changed(g: Geometry) -> set[str]:
    """The fields of ``g`` that differ from the section's defaults."""
    d = _default()
    return {name for name in Geometry.model_fields if getattr(g, name) != getattr(d, name)}


def _size_blame(g: Geometry, size: str, limit: str | None = None) -> str:
    """The field to blame for an element size ``size / refinement`` out of bounds (``limit``:
    the field bounding it): the first of ``size``, ``refinement``, ``limit`` that differs from
    its default (``size`` if none does)."""
    changed = _changed(g)
    return next((f for f in (size, "refinement", limit) if f is not None and f in changed), size)


def _m(v: float) -> str:
    return f"{v:g} m"


def _value(g: Geometry, field: str):
    """The value of ``field`` as an error shows it (lengths with their unit)."""
    v = getattr(g, field)
    return v if field in ("refinement", "n_through") else _m(v)


def _element_count(g: Geometry) -> float:
    """Elements of the mesh of ``g`` (sizes already checked): a lower bound from the sizes,
    then, if that is within :data:`MAX_ELEMENTS`, the exact count of the layout."""
    rho, t, w = g.refinement, g.skin_thickness, g.refine_width
    length = surface_length(g)
    n_arc = w * rho / g.contact_size + (length - w) * rho / g.far_size
    n_t = max(1.0, t * rho / g.contact_size if g.n_through is None else g.n_through * rho)
    per_quad = (2 if g.element == "CPE6" else 1) * _halves(g)
    n = n_arc * n_t * per_quad
    if n <= MAX_ELEMENTS:
        n = _n_elements(g, _layout_for(g, rho))
    return n


def _halves(g: Geometry) -> int:
    """2 for the full section (the half section and its mirror image), else 1."""
    return 2 if g.section == "full" else 1


def _n_elements(g: Geometry, lay: "ArcLayout") -> int:
    return lay.n_arc * lay.n_through * (2 if g.element == "CPE6" else 1) * _halves(g)


def arc_layout(g: Geometry) -> "ArcLayout":
    """Element layout along the arc and through the thickness of the fingertip mesh of ``g``."""
    check_geometry(g)
    if g.variant == "block":
        raise CaseError("geometry.variant", g.variant, "a fingertip (uniform_skin, fixed_outer): the block has "
                        "no arc (block_divisions)")
    return _layout_for(g, g.refinement)


def mesh_dof(g: Geometry) -> int:
    """Degrees of freedom (2 per node) of the mesh :func:`parametric_mesh` makes of ``g`` (exact, no gmsh)."""
    if g.variant == "block":
        check_geometry(g)
        nx, ny = block_divisions(g)
        n = (2 * nx + 1) * (2 * sum(ny) + 1) - (nx * sum(ny) if g.element == "CPE8" else 0)
        return 2 * n
    return _dof(g, arc_layout(g))


def _dof(g: Geometry, lay: "ArcLayout") -> int:
    na, nt = lay.n_arc, lay.n_through
    half = (2 * na + 1) * (2 * nt + 1) - (na * nt if g.element == "CPE8" else 0)
    if g.section == "full":  # the mirror image shares the 2 nt + 1 nodes of the symmetry line
        return 2 * (2 * half - (2 * nt + 1))
    return 2 * half


def geometry_for_dof(target_dof: int, **fields_) -> Geometry:
    """The Geometry with ``refinement`` chosen so that :func:`mesh_dof` is nearest ``target_dof``.

    ``fields_`` are any other fields of :class:`~fingersim.case.fe.Geometry`, as a case file
    gives them (e.g. ``skin_thickness="3 mm"``, ``element="CPE6"``).
    """
    names = set(Geometry.model_fields) - {"refinement"}
    for key in fields_:
        if key not in names:
            raise CaseError(f"geometry.{key}", fields_[key],
                            f"a field of the geometry section: {', '.join(sorted(names))}")
    try:
        target = int(target_dof)
    except (TypeError, ValueError):
        raise CaseError("geometry.target_dof", target_dof, "an integer > 0") from None
    if target < 8:
        raise CaseError("geometry.target_dof", target_dof, "an integer >= 8")
    base = Geometry(**fields_)
    # DOF ~ refinement^2; scan a fine grid around the estimate (n_dof is piecewise constant)
    rho0 = math.sqrt(target / mesh_dof(base))
    best = None
    for rho in rho0 * np.exp(np.linspace(-0.7, 0.7, 281)):
        lay = _layout_for(base, float(rho))
        if _n_elements(base, lay) > MAX_ELEMENTS:
            continue
        dof = _dof(base, lay)
        err = abs(dof - target)
        if best is None or err < best[0]:
            best = (err, float(rho))
    if best is None:
        raise CaseError("geometry.target_dof", target_dof, f"a mesh of at most {MAX_ELEMENTS} elements")
    g = Geometry(**fields_, refinement=best[1])
    check_geometry(g)
    return g


def quarter_perimeter(a: float, b: float) -> float:
    """Arc length [m] of the quarter ellipse with semi-axes a, b [m]: ``a E(1 - b^2/a^2)``."""
    from scipy.special import ellipe  # lazy: 50-100 ms at import, needed to lay out a mesh only

    return float(a * ellipe(1.0 - (b / a) ** 2))


# ---------------------------------------------------------------------------------------------
# the layout along the arc (pure numpy: also counts DOF without gmsh)
# ---------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class ArcLayout:
    """Where the element boundaries go along the outer surface, and how it is cut into blocks.

    ``s`` (n_arc + 1,) [m]: arc length of the element corners on the outer surface from x = 0;
    ``theta`` (n_arc + 1,) [rad]: their ellipse parameter (pi/2 at x = 0, 0 at the base);
    ``blocks``: (first corner, last corner, progression ratio) of each mapped block.
    """

    s: np.ndarray
    theta: np.ndarray
    blocks: tuple[tuple[int, int, float], ...]
    n_through: int
    h_contact: float  # uniform size under the contact [m]
    growth: float  # ratio of consecutive sizes in the graded zone (1: none)
    n_layers: tuple[int, ...] = ()  # elements through each layer, from the surface inwards (sum: n_through)

    @property
    def n_arc(self) -> int:
        return len(self.s) - 1


@lru_cache(maxsize=64)
def _arc_table(a: float, b: float, t: float, side: float, n: int = 20001):
    """theta (n,) decreasing from pi/2 to 0, outer arc length s (n,) [m] and normal angle psi (n,)."""
    theta = np.linspace(math.pi / 2, 0.0, n)
    st, ct = np.sin(theta), np.cos(theta)
    g = np.sqrt(a * a * st * st + b * b * ct * ct)
    kappa = a * b / g ** 3
    rate = g * (1.0 + t * kappa) if side > 0 else g  # |d(outer)/dtheta|
    ds = 0.5 * (rate[1:] + rate[:-1]) * (theta[:-1] - theta[1:])
    s = np.concatenate([[0.0], np.cumsum(ds)])
    psi = np.arctan2(a * st, b * ct)  # direction of the outward normal
    return theta, s, psi


def _geometric_zone(length: float, h0: float, h1: float) -> tuple[np.ndarray, float]:
    """Sizes (n,) [m] of a zone of ``length`` starting after an element ``h0``, growing to ~``h1``."""
    from scipy.optimize import brentq  # lazy: 130 ms at import, needed to lay out a mesh only

    if length <= 0.0:
        return np.zeros(0), 1.0
    if h1 <= h0 * (1.0 + 1e-9) or length <= h0:
        n = max(1, round(length / h0))
        return np.full(n, length / n), 1.0
    # h0 sum_{i=1..n} r^i = length and h0 r^n ~ h1  ->  r = length / (length - (h1 - h0))
    r = length / (length - (h1 - h0)) if length > h1 - h0 else math.inf
    r = min(r, MAX_GROWTH)
    n = max(1, round(math.log(1.0 + length * (r - 1.0) / (h0 * r)) / math.log(r)))
    if n * h0 >= length:
        n = max(1, round(length / h0))
        return np.full(n, length / n), 1.0

    def excess(q):
        return h0 * q * math.expm1(n * math.log(q)) / (q - 1.0) - length

    hi = max(1.0 + 1e-6, (length / h0) ** (1.0 / n))
    while excess(hi) < 0.0:  # h0 r^n >= length guarantees a bracket; guard against rounding
        hi *= 1.01
    r = brentq(excess, 1.0 + 1e-12, hi, xtol=1e-14, rtol=1e-14)
    sizes = h0 * r ** np.arange(1, n + 1)
    sizes *= length / sizes.sum()
    return sizes, r


def _layout_for(p: Geometry, rho: float) -> ArcLayout:
    """The layout of ``p`` with the refinement ``rho`` (``p`` checked by the caller)."""
    a, b = ellipse_axes(p)
    return _layout(a, b, p.skin_thickness, skin_side(p), p.contact_size, p.far_size, p.n_through,
                   p.refine_width, float(rho), p.layer_thicknesses())


@lru_cache(maxsize=256)
def _layout(a: float, b: float, t: float, side: float, contact_size: float, far_size: float,
            n_through: int | None, refine_width: float, rho: float,
            layers: tuple[float, ...] | None = None) -> ArcLayout:
    theta_tab, s_tab, psi_tab = _arc_table(a, b, t, side)
    length = s_tab[-1]
    h0 = contact_size / rho
    h1 = far_size / rho
    if n_through is None:
        n_t = max(1, round(t / h0))
    else:
        n_t = max(1, round(n_through * rho))
    if layers is None or len(layers) <= 1:
        n_layers = (n_t,)
    else:  # the through-thickness size of the single skin, in every layer (at least one element each)
        n_layers = tuple(max(1, round(tk * n_t / t)) for tk in layers)
        n_t = sum(n_layers)
    w = min(refine_width, length)
    if length - w < 0.5 * h0:  # a sliver of graded zone: mesh it all at the contact size
        w = length
    n_u = math.ceil(w / h0 - 1e-9) if w > 0.0 else 0
    h_u = w / n_u if n_u else h0
    sizes_g, growth = _geometric_zone(length - w, h_u, h1)
    sizes = np.concatenate([np.full(n_u, h_u), sizes_g])
    s = np.concatenate([[0.0], np.cumsum(sizes)])
    s[-1] = length
    if n_u:
        s[n_u] = w
    theta = np.interp(s, s_tab, theta_tab)
    theta[0], theta[-1] = math.pi / 2, 0.0
    psi = np.interp(s, s_tab, psi_tab)
    blocks = []
    for k0, k1, ratio in ((0, n_u, 1.0), (n_u, len(s) - 1, growth)):
        start = k0
        for k in range(k0 + 1, k1 + 1):
            if psi[start] - psi[k] > MAX_BLOCK_TURN and k - 1 > start:
                blocks.append((start, k - 1, ratio))
                start = k - 1
        if k1 > start:
            blocks.append((start, k1, ratio))
    return ArcLayout(s=s, theta=theta, blocks=tuple(blocks), n_through=n_t, h_contact=h_u, growth=growth,
                     n_layers=n_layers)


# ---------------------------------------------------------------------------------------------
# curves
# ---------------------------------------------------------------------------------------------

def _ellipse_points(a: float, b: float, theta: np.ndarray, d: float) -> np.ndarray:
    """(n, 2) [m]: ``E(theta) + d n(theta)``."""
    st, ct = np.sin(theta), np.cos(theta)
    g = np.sqrt(a * a * st * st + b * b * ct * ct)
    return np.column_stack([a * ct + d * b * ct / g, b * st + d * a * st / g])


def ellipse_distance(q: np.ndarray, a: float, b: float, theta0: np.ndarray) -> np.ndarray:
    """Distance (n,) [m] of points ``q`` (n, 2) to the ellipse, by Newton on the foot parameter.

    ``theta0`` (n,) is a starting foot parameter (the nearer, the safer). Valid inside the
    ellipse for points closer than the smallest radius of curvature.
    """
    th = np.array(theta0, dtype=float)
    for _ in range(30):
        st, ct = np.sin(th), np.cos(th)
        ex, ey = a * ct - q[:, 0], b * st - q[:, 1]
        dx, dy = -a * st, b * ct  # E'
        f = ex * dx + ey * dy
        fp = dx * dx + dy * dy + ex * (-a * ct) + ey * (-b * st)
        step = f / fp
        th -= step
        if np.max(np.abs(step)) < 1e-15:
            break
    return np.hypot(a * np.cos(th) - q[:, 0], b * np.sin(th) - q[:, 1])


# ---------------------------------------------------------------------------------------------
# gmsh
# ---------------------------------------------------------------------------------------------

_OPTIONS = {  # gmsh options set for the build (restored if the caller had a gmsh session)
    "General.Terminal": 0,
    "General.Verbosity": 2,
    "Mesh.ElementOrder": 2,
    "Mesh.SecondOrderIncomplete": 1,
    "Mesh.SecondOrderLinear": 0,
    "Mesh.HighOrderOptimize": 0,
    "Mesh.RecombineAll": 0,
    "Mesh.Optimize": 0,
}


@contextmanager
def gmsh_session(model_name: str):
    """A private gmsh model with fingersim's options; gmsh finalised afterwards if we started it.

    Serialised by a lock (gmsh is a process-wide state). If the caller already runs gmsh, its
    current model and the options touched here are restored.
    """
    import gmsh  # lazy: loads its shared library (11 ms), needed to mesh only

    with _GMSH_LOCK:
        owner = not gmsh.isInitialized()
        if owner:
            # no SIGINT handler (it fails outside the main thread), no user config files
            gmsh.initialize(readConfigFiles=False, interruptible=False)
            gmsh.option.setNumber("General.Terminal", 0)
            previous_model, saved = None, {}
        else:
            previous_model = gmsh.model.getCurrent()
            saved = {k: gmsh.option.getNumber(k) for k in _OPTIONS}
        try:
            for key, value in _OPTIONS.items():
                gmsh.option.setNumber(key, value)
            if owner:  # a caller's logger is theirs
                gmsh.logger.start()
            gmsh.model.add(model_name)
            try:
                yield gmsh
            finally:
                if owner:
                    for line in gmsh.logger.get():
                        log.debug("gmsh: %s", line)
                    gmsh.logger.stop()
                gmsh.model.remove()
        finally:
            if owner:
                gmsh.finalize()
            else:
                for key, value in saved.items():
                    gmsh.option.setNumber(key, value)
                if previous_model:
                    gmsh.model.setCurrent(previous_model)


def _depths(p: Geometry) -> list[float]:
    """Offsets d [m] from the exact ellipse of the skin's curves, from the bone to the surface:
    the bone, the layer interfaces, the surface (two, without layers)."""
    t = p.skin_thickness
    side = skin_side(p)
    d_in, d_out = (0.0, t) if side > 0 else (-t, 0.0)
    depths = [d_out]
    for tk in p.layer_thicknesses()[:-1]:  # from the surface inwards
        depths.append(depths[-1] - tk)
    depths.append(d_in)
    return depths[::-1]


def _build_geometry(gmsh, p: Geometry, lay: ArcLayout, per_radian: float):
    """Blocks of the strip in the built-in kernel, cut by the layer interfaces.

    Returns ``curves`` (one list per depth of :func:`_depths`, bone first, one curve per block),
    ``radial`` (per block boundary, one line per layer, from the bone outwards), ``surfaces``
    (per block, one per layer, from the bone outwards) and the offset splines
    (tag, theta0, theta1, d)."""
    geo = gmsh.model.geo
    a, b = ellipse_axes(p)
    depths = _depths(p)
    levels = len(depths)
    exact_level = 0 if skin_side(p) > 0 else levels - 1
    th_b = lay.theta[[blk[0] for blk in lay.blocks] + [lay.blocks[-1][1]]]
    xy = [_ellipse_points(a, b, th_b, d) for d in depths]
    for q in xy:  # exact corners on the axes (no round-off off x = 0 or y = 0)
        q[0, 0] = 0.0
        q[-1, 1] = 0.0
    pts = [[geo.addPoint(x, y, 0.0) for x, y in q] for q in xy]
    center = geo.addPoint(0.0, 0.0, 0.0)
    exact_pts = pts[exact_level]
    if a >= b:
        major = exact_pts[-1]  # (A, 0)
    else:
        major = exact_pts[0]  # (0, B)

    def exact_arc(p0, p1):
        if a == b:
            return geo.addCircleArc(p0, center, p1)
        return geo.addEllipseArc(p0, center, major, p1)

    splines = []  # (curve tag, theta0, theta1, d)

    def offset_spline(th0, th1, d, p0, p1):
        n = max(4, math.ceil(abs(th1 - th0) * per_radian))
        th = np.linspace(th0, th1, n + 1)
        xy = _ellipse_points(a, b, th[1:-1], d)
        mid = [geo.addPoint(x, y, 0.0) for x, y in xy]
        tag = geo.addSpline([p0, *mid, p1])
        splines.append((tag, th0, th1, d))
        return tag

    curves = [[] for _ in range(levels)]
    radial = []
    for j in range(len(th_b)):
        radial.append([geo.addLine(pts[k][j], pts[k + 1][j]) for k in range(levels - 1)])
    for j in range(len(th_b) - 1):
        for k in range(levels):
            if k == exact_level:
                curves[k].append(exact_arc(pts[k][j], pts[k][j + 1]))
            else:
                curves[k].append(offset_spline(th_b[j], th_b[j + 1], depths[k], pts[k][j], pts[k][j + 1]))
    surfaces = []
    for j in range(len(th_b) - 1):
        row = []
        for k in range(levels - 1):
            loop = geo.addCurveLoop([curves[k][j], radial[j + 1][k], -curves[k + 1][j], -radial[j][k]])
            row.append(geo.addPlaneSurface([loop]))
        surfaces.append(row)
    geo.synchronize()
    return curves, radial, surfaces, splines


def _offset_error(gmsh, p: Geometry, splines) -> float:
    """Max distance [m] of the offset splines from the exact offset curves (sampled)."""
    a, b = ellipse_axes(p)
    worst = 0.0
    for tag, th0, th1, d in splines:
        lo, hi = gmsh.model.getParametrizationBounds(1, tag)
        u = np.linspace(lo[0], hi[0], 401)
        q = np.asarray(gmsh.model.getValue(1, tag, u)).reshape(-1, 3)[:, :2]
        guess = th0 + (u - lo[0]) / (hi[0] - lo[0]) * (th1 - th0)
        dist = ellipse_distance(q, a, b, guess)
        worst = max(worst, float(np.max(np.abs(dist - abs(d)))))
    return worst


def fingertip_mesh(geometry: Geometry | None = None) -> Mesh:
    """The structured quadratic mesh of the fingertip skin (see the module docstring).

    Node sets (sorted node indices): ``"base"`` (y = 0), ``"bone"`` (skin-bone interface),
    ``"symmetry"`` (x = 0), ``"surface"`` (outer surface); element set ``"skin"`` (all);
    sensors ``"surface"`` (the node at (0, bone top + t), below the plate) and ``"above_bone"``
    (the first node above the bone on x = 0: a mid-side node at depth ``t - t / (2 n_through)``
    below the surface, so it moves with the mesh; add fixed-depth sensors with
    :func:`fingersim.model.fe.io.with_sensors`); ``info`` holds the parameters and mesh figures.
    :func:`boundary_faces` gives the surface faces, ordered from the base to x = 0.
    """
    p = Geometry() if geometry is None else geometry
    lay = arc_layout(p)  # checks p (check_geometry)
    tol = OFFSET_TOLERANCE * p.skin_thickness
    t0 = time.perf_counter()
    with gmsh_session("fingersim_fingertip") as gmsh:
        per_radian = 40.0  # spline points per radian of ellipse parameter (doubled until accurate)
        for _attempt in range(6):
            curves, radial, surfaces, splines = _build_geometry(gmsh, p, lay, per_radian)
            err = _offset_error(gmsh, p, splines)
            if err <= tol:
                break
            log.debug("offset spline error %.3g m > %.3g m with %g points/rad: refining", err, tol, per_radian)
            gmsh.model.remove()
            gmsh.model.add("fingersim_fingertip")
            per_radian *= 2.0
        else:
            raise SimulationError(f"offset spline error {err:.3g} m above {tol:.3g} m")
        mesh_ = gmsh.model.mesh
        for j, (k0, k1, ratio) in enumerate(lay.blocks):
            # the arcs run from the symmetry line to the base: sizes grow by `ratio` along them
            for level in curves:
                mesh_.setTransfiniteCurve(level[j], k1 - k0 + 1, "Progression", ratio)
        through = lay.n_layers[::-1]  # elements through each layer, from the bone outwards
        for segments in radial:
            for tag, n in zip(segments, through):
                mesh_.setTransfiniteCurve(tag, n + 1)
        for row in surfaces:
            for tag in row:
                mesh_.setTransfiniteSurface(tag, "AlternateLeft")
                if p.element == "CPE8":
                    mesh_.setRecombine(2, tag)
        groups = {
            (1, "bone"): curves[0], (1, "surface"): curves[-1], (1, "symmetry"): radial[0],
            (1, "base"): radial[-1], (2, "skin"): [tag for row in surfaces for tag in row],
        }
        group_tags = {key: gmsh.model.addPhysicalGroup(key[0], tags, name=key[1]) for key, tags in groups.items()}
        mesh_.generate(2)
        node_tags, coords, _ = mesh_.getNodes()
        xy_all = np.asarray(coords).reshape(-1, 3)[:, :2]
        etype = GMSH_QUAD8 if p.element == "CPE8" else GMSH_TRI6
        conn, layer_of = [], []  # connectivity per surface; the layer of its elements (0: the surface's)
        n_layers = len(lay.n_layers)
        for row in surfaces:
            for k, s in enumerate(row):
                types, _, enodes = mesh_.getElements(2, s)
                if list(types) != [etype]:
                    raise SimulationError(f"gmsh made element types {list(types)} on surface {s}, expected [{etype}]")
                conn.append(np.asarray(enodes[0], dtype=np.int64))
                layer_of.append(np.full(len(enodes[0]) // (8 if p.element == "CPE8" else 6), n_layers - 1 - k))
        sets_tags = {
            key[1]: np.asarray(mesh_.getNodesForPhysicalGroup(1, tag)[0], dtype=np.int64)
            for key, tag in group_tags.items() if key[0] == 1
        }
        gmsh_version = gmsh.__version__
    seconds = time.perf_counter() - t0

    nen = 8 if p.element == "CPE8" else 6
    elem_tags = np.concatenate(conn).reshape(-1, nen)
    # compact, 0-based numbering over the nodes of the elements, then reverse Cuthill-McKee
    tag_to_row = np.full(int(node_tags.max()) + 1, -1, dtype=np.int64)
    tag_to_row[np.asarray(node_tags, dtype=np.int64)] = np.arange(len(node_tags))
    rows = tag_to_row[elem_tags]
    used = np.unique(rows)
    compact = np.full(len(node_tags), -1, dtype=np.int64)
    compact[used] = np.arange(len(used))
    elements = compact[rows]
    perm = _rcm_order(elements, len(used))  # perm[new] = old
    new_of_old = np.empty_like(perm)
    new_of_old[perm] = np.arange(len(perm))
    elements = new_of_old[elements]
    nodes = xy_all[used][perm]
    order = np.argsort(elements.min(axis=1), kind="stable")
    elements = elements[order]
    layer = np.concatenate(layer_of)[order]
    elements = orient_counterclockwise(nodes, elements, p.element)

    def to_new(tags):
        r = compact[tag_to_row[tags]]
        if np.any(r < 0):
            raise SimulationError("a boundary node is not a node of any element")
        return np.unique(new_of_old[r])

    node_sets = {name: to_new(tags) for name, tags in sets_tags.items()}
    sym = node_sets["symmetry"]
    sym = sym[np.argsort(nodes[sym, 1])]
    surface_node, above_bone_node = int(sym[-1]), int(sym[1])
    mesh = Mesh(
        nodes=nodes,
        elements=elements,
        kind=p.element,
        element_sets={"skin": np.arange(len(elements), dtype=np.int64),
                      **({name: np.flatnonzero(layer == k) for k, name in enumerate(p.layer_names())}
                         if p.layers else {})},
        node_sets=node_sets,
        sensors={"surface": surface_node, "above_bone": above_bone_node},
        info={
            "source": "fingersim.model.fe.geometry.fingertip_mesh",
            "geometry": p.model_dump(),
            "n_arc": lay.n_arc,
            "n_through": lay.n_through,
            "n_through_layers": lay.n_layers,  # elements through each layer, from the surface inwards
            "n_blocks": len(lay.blocks),
            "contact_element_size": lay.h_contact,  # [m] on the outer surface
            "growth_ratio": lay.growth,
            "skin_area": skin_area(p),  # exact [m^2]
            "offset_error": err,  # [m], offset spline vs exact offset
            "offset_tolerance": tol,  # [m]
            "gmsh_version": gmsh_version,
            "gmsh_seconds": seconds,
        },
    )
    if p.section == "full":
        mesh = mirrored(mesh)
    log.debug("fingertip mesh: %d nodes, %d %s elements in %.2f s", mesh.n_node, mesh.n_elem, p.element, seconds)
    return mesh


def mirrored(mesh: Mesh, line: str = "symmetry") -> Mesh:
    """The mesh joined with its mirror image ``(x, y) -> (-x, y)`` on the node set ``line`` (on x = 0).

    The nodes of ``line`` are shared (they are their own images), every other node gets an image
    with its x negated exactly; the image of an element is renumbered counter-clockwise. Every
    node and element set of the same name holds a member and its image (``line`` itself is
    dropped: it is no boundary any more), sensors keep their nodes (on ``line`` they are their
    own images). Nodes are renumbered by reverse Cuthill-McKee as a new mesh is; ``info`` is the
    half's with ``"section": "full"``.
    """
    shared = np.asarray(mesh.node_sets[line], dtype=np.int64)
    n = mesh.n_node
    others = np.setdiff1d(np.arange(n), shared)
    image = np.arange(n, dtype=np.int64)
    image[others] = n + np.arange(len(others))
    nodes = np.vstack([mesh.nodes, mesh.nodes[others] * np.array([-1.0, 1.0])])
    ne = mesh.n_elem
    elements = np.vstack([mesh.elements, image[mesh.elements][:, _REVERSED[mesh.kind]]])
    perm = _rcm_order(elements, len(nodes))  # perm[new] = old
    new_of_old = np.empty_like(perm)
    new_of_old[perm] = np.arange(len(perm))
    elements = new_of_old[elements]
    order = np.argsort(elements.min(axis=1), kind="stable")  # order[new element] = old element
    elements = elements[order]
    new_elem = np.empty_like(order)
    new_elem[order] = np.arange(len(order))

    def nodes_of(ids):
        return np.unique(new_of_old[np.concatenate([ids, image[ids]])])

    node_sets = {k: nodes_of(np.asarray(v, dtype=np.int64)) for k, v in mesh.node_sets.items() if k != line}
    element_sets = {k: np.sort(new_elem[np.concatenate([v, np.asarray(v, dtype=np.int64) + ne])])
                    for k, v in mesh.element_sets.items()}
    return Mesh(nodes=nodes[perm], elements=elements, kind=mesh.kind, element_sets=element_sets,
                node_sets=node_sets, sensors={k: int(new_of_old[v]) for k, v in mesh.sensors.items()},
                info={**mesh.info, "section": "full"})


def _rcm_order(elements: np.ndarray, n_node: int) -> np.ndarray:
    """Reverse Cuthill-McKee node order (perm[new] = old) of the node graph of the elements."""
    # lazy: scipy.sparse.csgraph takes 100 ms to import (it loads scipy.sparse.linalg), needed
    # to number a new mesh only
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import reverse_cuthill_mckee

    nen = elements.shape[1]
    i = np.repeat(elements, nen, axis=1).ravel()
    j = np.tile(elements, (1, nen)).ravel()
    graph = coo_matrix((np.ones(len(i), dtype=np.int8), (i, j)), shape=(n_node, n_node)).tocsr()
    return np.asarray(reverse_cuthill_mckee(graph, symmetric_mode=True), dtype=np.int64)


# ---------------------------------------------------------------------------------------------
# element geometry
# ---------------------------------------------------------------------------------------------

_G3 = math.sqrt(3.0 / 5.0)
_DUNAVANT4 = (  # degree-4 rule, 6 points: (a, weight) with points (a, a), (1-2a, a), (a, 1-2a)
    (0.445948490915965, 0.223381589678011),
    (0.091576213509771, 0.109951743655322),
)


def gauss_points(kind: str) -> tuple[np.ndarray, np.ndarray]:
    """Reference Gauss points (nq, 2) and weights (nq,) (weights sum to the reference area)."""
    if kind == "CPE8":
        g = np.array([-_G3, 0.0, _G3])
        w = np.array([5.0, 8.0, 5.0]) / 9.0
        xi, eta = np.meshgrid(g, g, indexing="ij")
        return np.column_stack([xi.ravel(), eta.ravel()]), np.outer(w, w).ravel()
    if kind == "CPE6":
        pts, wts = [], []
        for a, w in _DUNAVANT4:
            for pt in ((a, a), (1 - 2 * a, a), (a, 1 - 2 * a)):
                pts.append(pt)
                wts.append(w / 2.0)
        return np.array(pts), np.array(wts)
    raise CaseError("mesh.kind", kind, f"one of {', '.join(ELEMENTS)}")


def shape_gradients(kind: str, xi: np.ndarray) -> np.ndarray:
    """Reference gradients dN_a/dxi (nq, nen, 2) of the Abaqus CPE8 / CPE6 shape functions."""
    x, e = xi[:, 0], xi[:, 1]
    if kind == "CPE8":
        cx = np.array([-1.0, 1.0, 1.0, -1.0])
        ce = np.array([-1.0, -1.0, 1.0, 1.0])
        d = np.empty((len(xi), 8, 2))
        for a in range(4):
            d[:, a, 0] = 0.25 * cx[a] * (1 + e * ce[a]) * (2 * x * cx[a] + e * ce[a])
            d[:, a, 1] = 0.25 * ce[a] * (1 + x * cx[a]) * (x * cx[a] + 2 * e * ce[a])
        for a, ei in ((4, -1.0), (6, 1.0)):  # mid-sides at xi = 0
            d[:, a, 0] = -x * (1 + e * ei)
            d[:, a, 1] = 0.5 * (1 - x * x) * ei
        for a, xi_ in ((5, 1.0), (7, -1.0)):  # mid-sides at eta = 0
            d[:, a, 0] = 0.5 * xi_ * (1 - e * e)
            d[:, a, 1] = -e * (1 + x * xi_)
        return d
    if kind == "CPE6":
        l1 = 1.0 - x - e
        d = np.empty((len(xi), 6, 2))
        d[:, 0] = np.column_stack([-(4 * l1 - 1), -(4 * l1 - 1)])
        d[:, 1] = np.column_stack([4 * x - 1, np.zeros_like(x)])
        d[:, 2] = np.column_stack([np.zeros_like(x), 4 * e - 1])
        d[:, 3] = np.column_stack([4 * (l1 - x), -4 * x])
        d[:, 4] = np.column_stack([4 * e, 4 * x])
        d[:, 5] = np.column_stack([-4 * e, 4 * (l1 - e)])
        return d
    raise CaseError("mesh.kind", kind, f"one of {', '.join(ELEMENTS)}")


def _det_j(nodes: np.ndarray, elements: np.ndarray, kind: str) -> np.ndarray:
    xi, _ = gauss_points(kind)
    dn = shape_gradients(kind, xi)  # (nq, nen, 2)
    xe = nodes[elements]  # (ne, nen, 2)
    jac = np.einsum("eai,qaj->eqij", xe, dn)  # (ne, nq, 2, 2): dx_i/dxi_j
    return jac[..., 0, 0] * jac[..., 1, 1] - jac[..., 0, 1] * jac[..., 1, 0]


def jacobian_determinants(mesh: Mesh) -> np.ndarray:
    """det(dx/dxi) (n_elem, nq) [m^2 per reference area] at the Gauss points of each element."""
    return _det_j(mesh.nodes, mesh.elements, mesh.kind)


def element_areas(mesh: Mesh) -> np.ndarray:
    """Element areas (n_elem,) [m^2] (exact for the isoparametric geometry)."""
    _, w = gauss_points(mesh.kind)
    return jacobian_determinants(mesh) @ w


def orient_counterclockwise(nodes: np.ndarray, elements: np.ndarray, kind: str) -> np.ndarray:
    """``elements`` with every clockwise element (all det J < 0) renumbered counter-clockwise."""
    det = _det_j(nodes, elements, kind)
    flip = np.all(det < 0.0, axis=1)
    if not np.any(flip):
        return elements
    out = elements.copy()
    out[flip] = elements[flip][:, _REVERSED[kind]]
    return out


def boundary_faces(mesh: Mesh, node_set: str | np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Element faces lying on a boundary node set.

    Returns ``element`` (k,), ``face`` (k,) (0-based Abaqus face: 0 = S1, ...) and ``nodes``
    (k, 3) = (corner, corner, mid-side) in the element's counter-clockwise sense (the outward
    normal is on the right of corner 1 -> corner 2). Faces are those whose three nodes are all in
    the set and that belong to one element only; ordered along a chain when the set is one.
    """
    if isinstance(node_set, str):
        if node_set not in mesh.node_sets:
            raise CaseError("mesh.node_set", node_set, f"one of {', '.join(sorted(mesh.node_sets))}")
        members = mesh.node_sets[node_set]
    else:
        members = np.asarray(node_set, dtype=np.int64)
    inside = np.zeros(mesh.n_node, dtype=bool)
    inside[members] = True
    local = FACES[mesh.kind]
    fn = mesh.elements[:, local]  # (ne, nf, 3)
    on = inside[fn].all(axis=2)
    # keep only faces shared by no other element (a boundary)
    all_keys = np.sort(fn[..., :2].reshape(-1, 2), axis=1)
    _, inverse, counts = np.unique(all_keys, axis=0, return_inverse=True, return_counts=True)
    single = (counts[inverse.ravel()] == 1).reshape(on.shape)
    e, f = np.nonzero(on & single)
    nodes = fn[e, f]
    order = _chain_order(nodes)
    return e[order].astype(np.int64), f[order].astype(np.int64), nodes[order].astype(np.int64)


_GAUSS3 = ((-math.sqrt(0.6), 5.0 / 9.0), (0.0, 8.0 / 9.0), (math.sqrt(0.6), 5.0 / 9.0))  # (s, w) on [-1, 1]


def tributary_lengths(mesh: Mesh, surface: np.ndarray, node_set: str = "surface") -> np.ndarray:
    """(m,) [m]: the consistent-load weight of each node of ``surface`` on the faces of ``node_set``.

    A uniform unit pressure on a quadratic face (corners a, b, mid-side node m; the face
    ``x(s) = N_a x_a + N_b x_b + N_m x_m``, ``s in [-1, 1]``) loads node i with
    ``int N_i |x'(s)| ds``. With ``|x'|`` constant along the face (a straight face with its
    mid-side node in the middle, or an arc parametrised by arc length) that is L/6 at each
    corner and 2L/3 at the mid-side node, L the face's arc length ``int |x'(s)| ds`` (here by
    3-point Gauss); these weights, summed over the faces meeting at a node, are returned.
    Contact pressure = nodal reaction / (weight x out-of-plane thickness) (CPRESS).
    """
    _, _, faces = boundary_faces(mesh, node_set)
    X = mesh.nodes
    a, b, mid = X[faces[:, 0]], X[faces[:, 1]], X[faces[:, 2]]
    length = np.zeros(len(faces))
    for s, wt in _GAUSS3:  # x'(s) = (s - 1/2) x_a + (s + 1/2) x_b - 2 s x_m
        length += wt * np.hypot(*((s - 0.5) * a + (s + 0.5) * b - 2 * s * mid).T)
    w = np.zeros(mesh.n_node)
    np.add.at(w, faces[:, 0], length / 6)
    np.add.at(w, faces[:, 1], length / 6)
    np.add.at(w, faces[:, 2], 2 * length / 3)
    return w[np.asarray(surface, dtype=np.int64)]


def _chain_order(faces: np.ndarray) -> np.ndarray:
    """Order of faces (k, 3) following corner 2 -> next corner 1; input order if not one chain."""
    k = len(faces)
    if k <= 1:
        return np.arange(k)
    nxt = {int(f[0]): i for i, f in enumerate(faces)}
    ends = set(int(f[1]) for f in faces)
    starts = [i for i, f in enumerate(faces) if int(f[0]) not in ends]
    if len(starts) != 1 or len(nxt) != k:
        return np.arange(k)
    order = [starts[0]]
    while len(order) < k:
        j = nxt.get(int(faces[order[-1]][1]))
        if j is None:
            return np.arange(k)
        order.append(j)
    return np.array(order)


def _grid_elements(kind: str, nx: int, ny: int) -> np.ndarray:
    """Connectivity (ne, nen) of nx x ny quadratic elements on the (2 nx + 1) x (2 ny + 1) node grid
    numbered ``i * (2 ny + 1) + j`` (CPE6: each quad split along its diagonal), row by row in x."""
    gy = 2 * ny + 1

    def n(i, j):
        return i * gy + j

    els = []
    for i in range(nx):
        for j in range(ny):
            a, b = 2 * i, 2 * j
            if kind == "CPE8":
                els.append([n(a, b), n(a + 2, b), n(a + 2, b + 2), n(a, b + 2),
                            n(a + 1, b), n(a + 2, b + 1), n(a + 1, b + 2), n(a, b + 1)])
            else:
                els.append([n(a, b), n(a + 2, b), n(a + 2, b + 2), n(a + 1, b), n(a + 2, b + 1), n(a + 1, b + 1)])
                els.append([n(a, b), n(a + 2, b + 2), n(a, b + 2), n(a + 1, b + 1), n(a + 1, b + 2), n(a, b + 1)])
    return np.array(els, dtype=np.int64)


def rectangle_mesh(kind: str, nx: int, ny: int, lx: float = 2e-3, ly: float = 1e-3, distort: float = 0.0,
                   seed: int = 0) -> Mesh:
    """A structured nx x ny mesh of the rectangle [0, lx] x [0, ly] [m] (CPE8, or CPE6 splitting each
    quad along its diagonal), for blocks, patch tests and material tests.

    ``distort`` moves interior corner nodes by up to ``distort`` x the element size and bows the
    interior mid-side nodes (curved edges); boundary edges stay straight. Node sets "left",
    "right", "bottom", "top"; element set "all".
    """
    if kind not in ("CPE8", "CPE6"):
        raise CaseError("geometry.element", kind, "CPE8 or CPE6")
    gx, gy = 2 * nx + 1, 2 * ny + 1
    I, J = np.meshgrid(np.arange(gx), np.arange(gy), indexing="ij")
    P = np.stack([I * lx / (gx - 1), J * ly / (gy - 1)], -1).astype(float)
    if distort:
        d = np.random.default_rng(seed).uniform(-1, 1, P.shape) * distort * np.array([lx / nx, ly / ny])
        inner = (I > 0) & (I < gx - 1) & (J > 0) & (J < gy - 1)
        corner = (I % 2 == 0) & (J % 2 == 0)
        P[inner & corner] += d[inner & corner]
        P[1::2, ::2] = 0.5 * (P[:-1:2, ::2] + P[2::2, ::2])
        P[::2, 1::2] = 0.5 * (P[::2, :-1:2] + P[::2, 2::2])
        P[1::2, 1::2] = 0.25 * (P[:-1:2, :-1:2] + P[2::2, :-1:2] + P[:-1:2, 2::2] + P[2::2, 2::2])
        P[inner & ~corner] += 0.2 * d[inner & ~corner]
    els = _grid_elements(kind, nx, ny)
    used = np.unique(els)
    remap = np.full(gx * gy, -1, dtype=np.int64)
    remap[used] = np.arange(len(used))
    Ii, Jj = I.ravel()[used], J.ravel()[used]
    sets = {"left": np.flatnonzero(Ii == 0), "right": np.flatnonzero(Ii == gx - 1),
            "bottom": np.flatnonzero(Jj == 0), "top": np.flatnonzero(Jj == gy - 1)}
    return Mesh(nodes=P.reshape(-1, 2)[used], elements=remap[els], kind=kind,
                element_sets={"all": np.arange(len(els), dtype=np.int64)}, node_sets=sets,
                info={"rectangle": (nx, ny, lx, ly, distort, seed)})


def block_mesh(geometry: Geometry) -> Mesh:
    """The structured mesh of the block ``[0, block_width] x [0, block_height]`` [m] of a case.

    ``nx = round(block_width / h)`` elements across and ``round(t_k / h)`` (at least one) through
    each layer k, ``h = element_size / refinement``; the element rows of a layer are uniform and
    its interfaces are node lines (the mesh conforms to the layers). Node sets ``bottom`` (y = 0),
    ``top`` (y = block_height), ``left`` (x = 0), ``right`` (x = block_width) and ``surface`` (the
    top: the plate's contact candidates); element set ``block`` (all) and, with layers, one set
    per layer (:meth:`~fingersim.case.fe.Geometry.layer_names`, the top layer first); sensors
    ``surface`` (the top node nearest x = block_width / 2) and ``centre`` (the node nearest the
    block's centre).
    """
    g = geometry
    check_geometry(g)
    kind = g.element
    w, height = g.block_width, g.block_height
    nx, per_layer = block_divisions(g)
    thick = g.layer_thicknesses()
    # corner rows from the bottom up: the layers from the bottom (the last one) to the top
    ys, layer_of_row = [0.0], []
    for k in range(len(thick) - 1, -1, -1):
        n = per_layer[k]
        y0 = ys[-1]
        ys.extend(y0 + thick[k] * np.arange(1, n + 1) / n)
        layer_of_row.extend([k] * n)
    ys = np.asarray(ys)
    ys[-1] = height
    ny = len(ys) - 1
    xs = np.linspace(0.0, w, nx + 1)
    xg = np.empty(2 * nx + 1)
    xg[::2], xg[1::2] = xs, 0.5 * (xs[:-1] + xs[1:])
    yg = np.empty(2 * ny + 1)
    yg[::2], yg[1::2] = ys, 0.5 * (ys[:-1] + ys[1:])
    gx, gy = len(xg), len(yg)
    I, J = np.meshgrid(np.arange(gx), np.arange(gy), indexing="ij")
    P = np.column_stack([xg[I.ravel()], yg[J.ravel()]])
    els = _grid_elements(kind, nx, ny)
    used = np.unique(els)
    remap = np.full(gx * gy, -1, dtype=np.int64)
    remap[used] = np.arange(len(used))
    Ii, Jj = I.ravel()[used], J.ravel()[used]
    nodes = P[used]
    per_quad = 2 if kind == "CPE6" else 1
    row = np.tile(np.repeat(np.arange(ny), per_quad), nx)  # the element row of each element (as _grid_elements)
    layer = np.asarray(layer_of_row)[row]
    top = np.flatnonzero(Jj == gy - 1)
    node_sets = {"bottom": np.flatnonzero(Jj == 0), "top": top, "left": np.flatnonzero(Ii == 0),
                 "right": np.flatnonzero(Ii == gx - 1), "surface": top.copy()}
    element_sets = {"block": np.arange(len(els), dtype=np.int64)}
    if g.layers:
        element_sets.update({name: np.flatnonzero(layer == k) for k, name in enumerate(g.layer_names())})
    surface = int(top[np.argmin(np.abs(nodes[top, 0] - 0.5 * w))])
    centre = int(np.argmin(np.hypot(nodes[:, 0] - 0.5 * w, nodes[:, 1] - 0.5 * height)))
    return Mesh(nodes=nodes, elements=remap[els], kind=kind, element_sets=element_sets, node_sets=node_sets,
                sensors={"surface": surface, "centre": centre},
                info={"source": "fingersim.model.fe.geometry.block_mesh", "geometry": g.model_dump(),
                      "n_across": nx, "n_through_layers": per_layer, "area": w * height})


def parametric_mesh(geometry: Geometry) -> Mesh:
    """The mesh of a parametric geometry: the block (:func:`block_mesh`) or the fingertip
    (:func:`fingertip_mesh`)."""
    return block_mesh(geometry) if geometry.variant == "block" else fingertip_mesh(geometry)

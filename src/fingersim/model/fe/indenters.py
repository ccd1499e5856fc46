r"""Rigid analytic indenters: the signed gap of skin points to a rigid 2D object, its closest
point, outward normal, tangent, curvature and surface coordinate, for frictional contact.

Convention
----------
The finger is pressed onto an object. In the indenter's own frame (x, y) the object's surface
is a curve, a graph y = h(x) or a circle, and the object occupies the side below it
(``side = "below"``, the default: the finger comes from above). With ``side = "above"`` the
object is the mirror image (x, y) -> (x, -y): above the curve y = -h(x), pressed down onto the
finger, as the flat plate is. The frame's origin is the indenter's reference point; it sits at
``position`` [m] in the global frame and moves rigidly by the displacement u = (U1, U2) [m] of
that point (no rotation)::

    X_local = M (X - position - u),     M = diag(1, 1) (below), diag(1, -1) (above)

``position`` is given, or :func:`touching_position` places the indenter just touching the skin:
its reference point at the x of the skin's lowest surface point (below) or highest (above), at
the height where the smallest gap over the skin's surface points is zero.

For each point X, :meth:`Indenter.closest` returns (:class:`Closest`):

* ``g`` [m], the signed gap: the distance to the surface, positive outside the object,
  negative inside; ``g = (X - point) . normal``;
* ``point`` [m], the closest surface point;
* ``normal`` [-], the object's outward unit normal there, the gradient of g: ``dg/dX = n``;
* ``tangent`` [-], the normal rotated by -90 deg, ``t = (n_y, -n_x)``: +x on a flat below,
  -x on a flat above;
* ``curvature`` kappa [1/m], positive where the object is convex (a cylinder: 1/R), negative
  where it is concave (a fillet), zero on a flat or a flank: ``dn/ds = kappa t``,
  ``dt/ds = -kappa n``; mirroring keeps it;
* ``s`` [m], the arc length of the closest point along the surface, increasing along ``t``
  (zero at the reference point's x): the coordinate slip is tracked in.

Since X = P(s) + g n(s), the derivatives the consistent linearisation of the gap and of the
tangential slip need are (for 1 + kappa g > 0, i.e. nearer than a convex centre of curvature)::

    dg/dX = n,     ds/dX = t / (1 + kappa g),     dn/dX = kappa / (1 + kappa g) t t^T

Shapes (own frame, side below)
------------------------------
* ``Flat``: the line y = 0.
* ``Cylinder``: the circle of radius R centred at (0, -R), apex at the origin. Closed form:
  g = |X - C| - R, n = (X - C) / |X - C|, kappa = 1/R, s = R atan2(n_x, n_y).
* ``Wedge``: two flanks of included angle alpha (half-angle beta = alpha/2 from the y axis),
  tangent (C1) to a tip circle of radius r centred at (0, -r): the tip arc spans the normals
  within 90 deg - beta of +y, the flanks leave it at (+-r cos beta, -r + r sin beta) with
  normals (+-cos beta, sin beta).
* ``Braille``: N dots on the flat y = 0 at x_j = (j - (N-1)/2) p. A dot is a circular cap of
  height h and base width b: radius R_c = (h^2 + b^2/4) / (2h), centre (x_j, h - R_c), so that its
  circle passes through (x_j +- b/2, 0) and (x_j, h) (h <= b/2: at most a half-disc). A concave
  fillet of radius r_f, tangent to the flat and to the cap (centres R_c + r_f apart), joins them
  (C1); it meets the flat at x_j +- d, d = sqrt(b^2/4 + 2 r_f h), and the cap at the angle
  phi_t = atan2(d, r_f - h + R_c) from the cap's top. Default r_f = 0.1 mm: small against the
  dot (b/2 = 0.72 mm) and against the 0.25 mm contact elements, the dot stays as specified and
  the surface is C1.
* ``Grating``: h = A cos(k x), k = 2 pi / lambda, for |x| <= L/2, and the flat h = -A beyond;
  L is an odd number of wavelengths, so the sinusoid ends at troughs with zero slope (C1; the
  curvature jumps from A k^2 to 0 there). Arc length in closed form:
  s(x) = sqrt(1 + a^2)/k [E(m) - E(pi/2 - k x | m)], a = A k, m = a^2/(1 + a^2), with E the
  (incomplete) elliptic integral of the second kind.
* ``Profile``: tabulated points (x_i, y_i), x strictly increasing, joined by scipy's PCHIP
  (Fritsch-Carlson monotone piecewise-cubic Hermite): C1, and shape-preserving: no overshoot
  between the points, so a measured profile gets no bumps (and no spurious contacts) that are
  not in its data, which a C2 cubic spline would add next to steep steps. Beyond the table the
  surface continues along its end tangents (C1). Arc length by 16-point Gauss-Legendre
  quadrature of sqrt(1 + h'^2) per cubic piece.

Closest point
-------------
Lines and circular arcs have closed forms (``Flat``, ``Cylinder``). ``Wedge`` and ``Braille``
are chains of line pieces and arcs: the closest point on each piece (the projection clamped to
the piece), and the nearest of them: exact. For a graph y = h(x) (``Grating``, ``Profile``) the closest point's
x_c solves::

    f(x) = (x - X) + (h(x) - Y) h'(x) = 0,     f'(x) = 1 + h'^2 + (h - Y) h''

It lies within |x_c - X| <= |X - P| <= |Y - h(X)| (the vertical distance bounds the distance),
so the search window is X +- w, w = min(|Y - h(X)|, ``window``): 17 samples of the squared
distance pick the best sample, its neighbours bracket the root, and a safeguarded Newton
iteration (bisection whenever a step leaves the bracket or f' <= 0) converges to round-off. For
points nearer the surface than about its smallest radius of curvature the closest point is
unique in the window and found exactly; farther out (within ``window``) the best of the local
minima the samples reach; beyond ``window`` (default 2 mm, many element sizes from contact)
the search is capped: |g| is then an upper bound of the distance, with the right sign (the sign
of g comes from Y - h(X) on a graph).

References
----------
* K. L. Johnson (1985), Contact Mechanics, Cambridge University Press, ch. 4 and 7.
* F. N. Fritsch, R. E. Carlson (1980), Monotone piecewise cubic interpolation, SIAM J. Numer.
  Anal. 17, 238-246 (PCHIP).
* US Library of Congress, Specification 800: braille dot height 0.48 mm, base diameter 1.44 mm,
  dot spacing 2.34 mm.
"""
from __future__ import annotations

import copy
import math
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from fingersim.case.fe import (
    BrailleIndenter,
    CylinderIndenter,
    FlatIndenter,
    GratingIndenter,
    ProfileIndenter,
    WedgeIndenter,
)

SIDES = ("below", "above")
SEARCH_WINDOW = 2e-3  # [m] half-width cap of a graph's closest-point search (module docstring)
N_SAMPLES = 17  # [-] samples of the squared distance over the search window
MAX_ITERATIONS = 100  # [-] safeguarded Newton iterations (bisection alone halves a bracket 53 times to round-off)
_UNIT = np.linspace(-1.0, 1.0, N_SAMPLES)  # (K,) [-]
_GL_X, _GL_W = np.polynomial.legendre.leggauss(16)  # (16,) [-] Gauss-Legendre nodes and weights on [-1, 1]


@dataclass(frozen=True)
class Closest:
    """The closest surface point of each of n points, in the global frame (module docstring)."""

    g: np.ndarray  # (n,) [m] signed gap, > 0 outside the object
    point: np.ndarray  # (n, 2) [m] closest surface point
    normal: np.ndarray  # (n, 2) [-] outward unit normal of the object
    tangent: np.ndarray  # (n, 2) [-] unit tangent, the normal rotated by -90 deg
    curvature: np.ndarray  # (n,) [1/m] > 0 convex object
    s: np.ndarray  # (n,) [m] arc length of the closest point, increasing along the tangent


class Indenter(ABC):
    """A rigid object with a C1 surface, placed at ``position`` (its reference point [m], global
    frame), on ``side`` ``"below"`` or ``"above"`` of its surface."""

    def __init__(self, side: str = "below", position: Sequence[float] = (0.0, 0.0)):
        if side not in SIDES:
            raise ValueError(f"side = {side!r}: allowed: {', '.join(SIDES)}")
        p = np.array(position, dtype=float).reshape(2)  # (2,) [m]
        if not np.all(np.isfinite(p)):
            raise ValueError(f"position = {position!r}: a finite point (x, y) [m]")
        self.side = side
        self.position = p  # (2,) [m]
        self.position.flags.writeable = False

    def placed(self, position: Sequence[float]) -> Indenter:
        """The same indenter with its reference point at ``position`` (x, y) [m]."""
        other = copy.copy(self)
        Indenter.__init__(other, self.side, position)
        return other

    def closest(self, X: np.ndarray, u: Sequence[float] = (0.0, 0.0)) -> Closest:
        """The closest point data of the points ``X`` (n, 2) [m] (global frame) with the
        indenter's reference point displaced by ``u`` = (U1, U2) [m]."""
        X = np.asarray(X, dtype=float)  # (n, 2) [m]
        if X.ndim != 2 or X.shape[1] != 2:
            raise ValueError(f"X has shape {X.shape}: points (n, 2) [m]")
        ref = self.position + np.asarray(u, dtype=float).reshape(2)  # (2,) [m]
        local = X - ref
        above = self.side == "above"
        if above:
            local[:, 1] = -local[:, 1]
        g, p, n, kappa, s = self._closest(local)
        if above:
            p[:, 1] = -p[:, 1]
            n[:, 1] = -n[:, 1]
            s = -s  # the tangent turns with the mirrored normal: s still increases along it
        t = np.column_stack((n[:, 1], -n[:, 0]))
        return Closest(g, p + ref, n, t, kappa, s)

    def surface_height(self, x: np.ndarray, u: Sequence[float] = (0.0, 0.0)) -> np.ndarray:
        """The surface's y [m] (global frame) above (side below; below, side above) the global
        x (n,) [m]; -inf (below) or +inf (above) where the object has no surface over x."""
        ref = self.position + np.asarray(u, dtype=float).reshape(2)
        h = self.height(np.asarray(x, dtype=float) - ref[0])
        return ref[1] + (-h if self.side == "above" else h)

    @abstractmethod
    def height(self, x: np.ndarray) -> np.ndarray:
        """h(x) [m], the surface over the own-frame x (n,) [m], side below; -inf where none."""

    @abstractmethod
    def _closest(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(g (n,), point (n, 2), normal (n, 2), curvature (n,), s (n,)) of own-frame points
        x (n, 2) [m], side below. The arrays are new (the caller may change them)."""


def touching_position(indenter: Indenter, surface: np.ndarray) -> np.ndarray:
    """The position (2,) [m] of ``indenter`` just touching the skin's surface points ``surface``
    (m, 2) [m]: the reference point at the x of the lowest point (side below) or the highest
    (side above), at the height where the smallest gap over the points is zero. Where several
    points share the extreme height (a flat block's top), the x midway between the outermost of
    them.

    The vertical and the normal gap have the same sign at every point (the object is the region
    below or above a graph), so the height is the extreme vertical gap: exact, no search."""
    S = np.asarray(surface, dtype=float)  # (m, 2) [m]
    if S.ndim != 2 or S.shape[1] != 2 or len(S) == 0:
        raise ValueError(f"surface has shape {S.shape}: points (m, 2) [m]")
    below = indenter.side == "below"
    y_ext = S[:, 1].min() if below else S[:, 1].max()
    span = float(np.ptp(S, axis=0).max()) or 1.0
    tied = S[np.abs(S[:, 1] - y_ext) <= 1e-12 * span, 0]
    x0 = 0.5 * (tied.min() + tied.max())
    if below:
        y0 = np.min(S[:, 1] - indenter.height(S[:, 0] - x0))
    else:
        y0 = np.max(S[:, 1] + indenter.height(S[:, 0] - x0))
    if not math.isfinite(y0):
        raise ValueError("no surface point lies over the indenter: it cannot touch the skin")
    return np.array([x0, y0])


# ---------------------------------------------------------------------------------------------
# circles and chains of lines and arcs: closed forms
# ---------------------------------------------------------------------------------------------

class Cylinder(Indenter):
    """A rigid cylinder of radius ``radius`` [m], its apex at the reference point."""

    def __init__(self, radius: float, side: str = "below", position: Sequence[float] = (0.0, 0.0)):
        if not radius > 0.0:
            raise ValueError(f"radius = {radius!r}: must be > 0 m")
        super().__init__(side, position)
        self.radius = float(radius)  # [m]

    def height(self, x: np.ndarray) -> np.ndarray:
        R = self.radius
        x = np.asarray(x, dtype=float)
        inside = np.abs(x) <= R
        return np.where(inside, np.sqrt(np.maximum(R * R - x * x, 0.0)) - R, -np.inf)

    def _closest(self, x):
        R = self.radius
        v = x - np.array([0.0, -R])  # (n, 2) [m] from the centre
        r = np.hypot(v[:, 0], v[:, 1])  # (n,) [m]
        n = np.empty_like(v)
        at_centre = r == 0.0
        safe = np.where(at_centre, 1.0, r)
        n[:, 0] = np.where(at_centre, 0.0, v[:, 0] / safe)
        n[:, 1] = np.where(at_centre, 1.0, v[:, 1] / safe)
        p = n * R + np.array([0.0, -R])
        return r - R, p, n, np.full(len(x), 1.0 / R), R * np.arctan2(n[:, 0], n[:, 1])


class _Chain(Indenter):
    """A C1 chain of line pieces and circular arcs, ordered along s.

    Line k: P0_k + tau t_k, tau in [lo_k, hi_k] (may be infinite), s = s0_k + tau, normal
    rot(+90 deg) t_k, curvature 0. Arc k: centre C_k, radius R_k, angle phi (clockwise from +y:
    the point C + R (sin phi, cos phi)) within half_k of mid_k, sigma_k = +1 (the object inside
    the circle, convex) or -1 (outside, concave): normal sigma (sin phi, cos phi), curvature
    sigma / R, s = smid_k + sigma R (phi - mid_k)."""

    def _set_chain(self, lines: list[tuple], arcs: list[tuple]) -> None:
        L = np.array(lines, dtype=float).reshape(-1, 7)  # (mL, 7): P0x, P0y, tx, ty, lo, hi, s0
        A = np.array(arcs, dtype=float).reshape(-1, 7)  # (mA, 7): Cx, Cy, R, sigma, mid, half, smid
        self._lines = L
        self._arcs = A

    def _closest(self, x):
        n_pt = len(x)
        L, A = self._lines, self._arcs
        X = x[:, 0:1]  # (n, 1) [m]
        Y = x[:, 1:2]
        # lines (n, mL)
        tau = np.clip((X - L[:, 0]) * L[:, 2] + (Y - L[:, 1]) * L[:, 3], L[:, 4], L[:, 5])
        lx = L[:, 0] + tau * L[:, 2]
        ly = L[:, 1] + tau * L[:, 3]
        d2 = [(X - lx) ** 2 + (Y - ly) ** 2]
        # arcs (n, mA)
        if len(A):
            rel = np.arctan2(X - A[:, 0], Y - A[:, 1]) - A[:, 4]
            rel = np.clip((rel + np.pi) % (2.0 * np.pi) - np.pi, -A[:, 5], A[:, 5])
            phi = A[:, 4] + rel
            ux, uy = np.sin(phi), np.cos(phi)
            ax = A[:, 0] + A[:, 2] * ux
            ay = A[:, 1] + A[:, 2] * uy
            d2.append((X - ax) ** 2 + (Y - ay) ** 2)
        d2 = np.concatenate(d2, axis=1)  # (n, mL + mA) [m^2]
        k = np.argmin(d2, axis=1)  # (n,) the nearest piece
        rows = np.arange(n_pt)
        p = np.empty((n_pt, 2))
        nrm = np.empty((n_pt, 2))
        kappa = np.zeros(n_pt)
        s = np.empty(n_pt)
        on_line = k < len(L)
        i, kl = rows[on_line], k[on_line]
        p[i, 0], p[i, 1] = lx[i, kl], ly[i, kl]
        nrm[i, 0], nrm[i, 1] = -L[kl, 3], L[kl, 2]
        s[i] = L[kl, 6] + tau[i, kl]
        if len(A):
            i, ka = rows[~on_line], k[~on_line] - len(L)
            sig = A[ka, 3]
            p[i, 0], p[i, 1] = ax[i, ka], ay[i, ka]
            nrm[i, 0], nrm[i, 1] = sig * ux[i, ka], sig * uy[i, ka]
            kappa[i] = sig / A[ka, 2]
            s[i] = A[ka, 6] + sig * A[ka, 2] * rel[i, ka]
        dist = np.sqrt(d2[rows, k])
        dot = (x[:, 0] - p[:, 0]) * nrm[:, 0] + (x[:, 1] - p[:, 1]) * nrm[:, 1]
        return np.where(dot < 0.0, -dist, dist), p, nrm, kappa, s


class Flat(Indenter):
    """A rigid plane: the line y = 0 through the reference point (g = y, s = x)."""

    def height(self, x: np.ndarray) -> np.ndarray:
        return np.zeros_like(np.asarray(x, dtype=float))

    def _closest(self, x):
        n_pt = len(x)
        p = np.column_stack((x[:, 0], np.zeros(n_pt)))
        nrm = np.zeros((n_pt, 2))
        nrm[:, 1] = 1.0
        return x[:, 1].copy(), p, nrm, np.zeros(n_pt), x[:, 0].copy()


class Wedge(_Chain):
    """A rounded edge: flanks of included angle ``angle`` [rad] tangent to a tip circle of
    radius ``tip_radius`` [m], the tip's apex at the reference point."""

    def __init__(self, angle: float, tip_radius: float, side: str = "below",
                 position: Sequence[float] = (0.0, 0.0)):
        if not 0.0 < angle < math.pi:
            raise ValueError(f"angle = {angle!r}: must be within 0 and pi rad (180 deg), exclusive")
        if not tip_radius > 0.0:
            raise ValueError(f"tip_radius = {tip_radius!r}: must be > 0 m")
        super().__init__(side, position)
        self.angle, self.tip_radius = float(angle), float(tip_radius)
        r, b = self.tip_radius, self.angle / 2.0
        half = math.pi / 2.0 - b  # [rad] the tip arc's half-angle
        xt, yt = r * math.cos(b), -r + r * math.sin(b)  # [m] right tangent point
        st = r * half  # [m] its arc length from the apex
        self._tangent_point = (xt, yt)
        self._set_chain(
            [(-xt, yt, math.sin(b), math.cos(b), -np.inf, 0.0, -st),  # left flank, up to the tip
             (xt, yt, math.sin(b), -math.cos(b), 0.0, np.inf, st)],  # right flank, from the tip
            [(0.0, -r, r, 1.0, 0.0, half, 0.0)])

    def height(self, x: np.ndarray) -> np.ndarray:
        r, b = self.tip_radius, self.angle / 2.0
        xt, yt = self._tangent_point
        a = np.abs(np.asarray(x, dtype=float))
        tip = np.sqrt(np.maximum(r * r - a * a, 0.0)) - r
        return np.where(a <= xt, tip, yt - (a - xt) / math.tan(b))


class Braille(_Chain):
    """A row of ``dots`` braille dots (height, base diameter, pitch, fillet radius [m]) on the
    flat y = 0, centred on the reference point's x (module docstring)."""

    def __init__(self, dot_height: float = 0.48e-3, base_diameter: float = 1.44e-3, pitch: float = 2.34e-3,
                 dots: int = 3, fillet_radius: float = 0.1e-3, side: str = "below",
                 position: Sequence[float] = (0.0, 0.0)):
        h, b, pch, rf = float(dot_height), float(base_diameter), float(pitch), float(fillet_radius)
        for name, v in (("dot_height", h), ("base_diameter", b), ("pitch", pch), ("fillet_radius", rf)):
            if not v > 0.0:
                raise ValueError(f"{name} = {v!r}: must be > 0 m")
        if int(dots) != dots or dots < 1:
            raise ValueError(f"dots = {dots!r}: a whole number >= 1")
        if h > b / 2.0:
            raise ValueError(f"dot_height = {h!r}: a cap is at most a half-disc, <= base_diameter / 2 = {b / 2!r} m")
        super().__init__(side, position)
        self.dot_height, self.base_diameter, self.pitch, self.dots, self.fillet_radius = h, b, pch, int(dots), rf
        Rc = (h * h + b * b / 4.0) / (2.0 * h)  # [m] cap radius
        yc = h - Rc  # [m] cap centre height (<= 0)
        d = math.sqrt(b * b / 4.0 + 2.0 * rf * h)  # [m] where a fillet meets the flat, from the dot's centre
        if self.dots > 1 and 2.0 * d > pch:
            raise ValueError(f"fillet_radius = {rf!r}: the fillets of neighbouring dots overlap "
                             f"(a dot is {2 * d!r} m wide, the pitch {pch!r} m)")
        pt = math.atan2(d, rf - yc)  # [rad] the cap's half-angle: its tangent point with the fillet
        self.cap_radius, self.footprint, self.cap_angle = Rc, d, pt
        self.centres = (np.arange(self.dots) - (self.dots - 1) / 2.0) * pch  # (N,) [m]
        l_fillet, l_cap, gap = rf * pt, 2.0 * Rc * pt, pch - 2.0 * d  # [m] arc lengths
        finite = self.dots * (2.0 * l_fillet + l_cap) + (self.dots - 1) * gap
        s = -finite / 2.0  # [m] s at the first dot's left foot: s = 0 at x = 0 (symmetry)
        lines = [(self.centres[0] - d, 0.0, 1.0, 0.0, -np.inf, 0.0, s)]
        arcs = []
        for j, c in enumerate(self.centres):
            arcs.append((c - d, rf, rf, -1.0, math.pi - pt / 2.0, pt / 2.0, s + l_fillet / 2.0))  # left fillet
            s += l_fillet
            arcs.append((c, yc, Rc, 1.0, 0.0, pt, s + l_cap / 2.0))  # cap
            s += l_cap
            arcs.append((c + d, rf, rf, -1.0, -math.pi + pt / 2.0, pt / 2.0, s + l_fillet / 2.0))  # right fillet
            s += l_fillet
            last = j == self.dots - 1
            lines.append((c + d, 0.0, 1.0, 0.0, 0.0, np.inf if last else gap, s))
            s += 0.0 if last else gap
        self._set_chain(lines, arcs)

    def height(self, x: np.ndarray) -> np.ndarray:
        x = np.asarray(x, dtype=float)
        j = np.clip(np.rint(x / self.pitch + (self.dots - 1) / 2.0), 0, self.dots - 1)
        a = np.abs(x - self.centres[j.astype(int)])  # [m] from the nearest dot's centre
        Rc, rf, d = self.cap_radius, self.fillet_radius, self.footprint
        xt = Rc * math.sin(self.cap_angle)  # [m] cap-fillet tangent point
        cap = np.sqrt(np.maximum(Rc * Rc - a * a, 0.0)) + (self.dot_height - Rc)
        fillet = rf - np.sqrt(np.maximum(rf * rf - (d - a) ** 2, 0.0))
        return np.where(a <= xt, cap, np.where(a < d, fillet, 0.0))


# ---------------------------------------------------------------------------------------------
# graphs y = h(x): safeguarded Newton in a window
# ---------------------------------------------------------------------------------------------

class _Graph(Indenter):
    """A surface y = h(x); subclasses give h, h', h'' and the arc length s(x)."""

    window = SEARCH_WINDOW  # [m]

    @abstractmethod
    def _h(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(h [m], h' [-], h'' [1/m]) at x (any shape) [m]."""

    @abstractmethod
    def height(self, x: np.ndarray) -> np.ndarray:
        """h [m] alone, at x (any shape) [m]."""

    @abstractmethod
    def _arc(self, x: np.ndarray) -> np.ndarray:
        """s(x) [m], the arc length from x = 0, at x (n,) [m]."""

    def _closest(self, x):
        X, Y = x[:, 0], x[:, 1]
        n_pt = len(x)
        vertical = Y - self.height(X)  # (n,) [m]
        w = np.minimum(np.abs(vertical), self.window)
        grid = X[:, None] + w[:, None] * _UNIT  # (n, K) [m]
        hg = self.height(grid)
        D = (grid - X[:, None]) ** 2 + (hg - Y[:, None]) ** 2  # (n, K) [m^2]
        j = np.argmin(D, axis=1)
        rows = np.arange(n_pt)
        xc = grid[rows, j]
        best, d_best = xc.copy(), D[rows, j]
        lo = grid[rows, np.maximum(j - 1, 0)]
        hi = grid[rows, np.minimum(j + 1, N_SAMPLES - 1)]
        tol = 4.0 * np.finfo(float).eps * (np.abs(X) + w + self.window)  # [m]
        done = np.zeros(n_pt, dtype=bool)
        for _ in range(MAX_ITERATIONS):
            h, h1, h2 = self._h(xc)
            r = h - Y
            f = (xc - X) + r * h1
            fp = 1.0 + h1 * h1 + r * h2
            lo = np.where(f < 0.0, xc, lo)
            hi = np.where(f > 0.0, xc, hi)
            with np.errstate(divide="ignore", invalid="ignore"):
                step = -f / fp
            newton = xc + step
            ok = (fp > 0.0) & (newton >= lo) & (newton <= hi)
            x_new = np.where(done | (f == 0.0), xc, np.where(ok, newton, 0.5 * (lo + hi)))
            # converged: a Newton step within round-off, or a bracket closed to round-off
            done |= (f == 0.0) | (ok & (np.abs(step) <= tol)) | (hi - lo <= tol)
            xc = x_new
            if done.all():
                break
        h = self.height(xc)
        # never worse than the best sample (the window's centre is X itself: |g| <= |Y - h(X)|)
        xc = np.where((X - xc) ** 2 + (Y - h) ** 2 > d_best, best, xc)
        h, h1, h2 = self._h(xc)
        root = np.sqrt(1.0 + h1 * h1)
        nrm = np.column_stack((-h1 / root, 1.0 / root))
        dist = np.hypot(X - xc, Y - h)
        g = np.where(vertical < 0.0, -dist, dist)
        return g, np.column_stack((xc, h)), nrm, -h2 / root ** 3, self._arc(xc)


class Grating(_Graph):
    """A sinusoidal grating h = A cos(2 pi x / lambda) over |x| <= extent / 2 (an odd number of
    wavelengths), the flat h = -A beyond; lengths [m]."""

    def __init__(self, wavelength: float, amplitude: float, extent: float, side: str = "below",
                 position: Sequence[float] = (0.0, 0.0)):
        lam, A, ext = float(wavelength), float(amplitude), float(extent)
        for name, v in (("wavelength", lam), ("amplitude", A), ("extent", ext)):
            if not v > 0.0:
                raise ValueError(f"{name} = {v!r}: must be > 0 m")
        m = ext / lam
        if abs(m - (2 * max(0, round((m - 1) / 2)) + 1)) > 1e-9 * m:
            raise ValueError(f"extent = {ext!r}: must be an odd number of wavelengths ({lam!r} m)")
        super().__init__(side, position)
        # lazy: scipy.special takes 0.16 s to import (measured, 2-core machine), for a grating only
        from scipy.special import ellipeinc

        self._ellipeinc = ellipeinc
        self.wavelength, self.amplitude, self.extent = lam, A, ext
        self.k = 2.0 * math.pi / lam  # [1/m]
        a = A * self.k
        self._m = a * a / (1.0 + a * a)  # [-] elliptic parameter
        self._scale = math.sqrt(1.0 + a * a) / self.k  # [m]
        self._E = float(ellipeinc(math.pi / 2.0, self._m))  # complete E(m)
        self._s_end = float(self._arc_sine(np.array([ext / 2.0]))[0])  # [m] s at x = extent / 2

    def _h(self, x):
        A, k = self.amplitude, self.k
        inside = np.abs(x) <= self.extent / 2.0
        c, s = np.cos(k * x), np.sin(k * x)
        return (np.where(inside, A * c, -A), np.where(inside, -A * k * s, 0.0),
                np.where(inside, -A * k * k * c, 0.0))

    def height(self, x):
        x = np.asarray(x, dtype=float)
        return np.where(np.abs(x) <= self.extent / 2.0, self.amplitude * np.cos(self.k * x), -self.amplitude)

    def _arc_sine(self, x):
        return self._scale * (self._E - self._ellipeinc(math.pi / 2.0 - self.k * x, self._m))

    def _arc(self, x):
        half = self.extent / 2.0
        inside = np.abs(x) <= half
        out = np.sign(x) * (self._s_end + np.abs(x) - half)
        return np.where(inside, self._arc_sine(np.clip(x, -half, half)), out)


class Profile(_Graph):
    """A tabulated surface: points ``x``, ``y`` (m,) [m], x strictly increasing, joined by PCHIP
    (C1), continued along the end tangents beyond the table."""

    def __init__(self, x: Sequence[float], y: Sequence[float], side: str = "below",
                 position: Sequence[float] = (0.0, 0.0)):
        xk = np.array(x, dtype=float)  # (m,) [m]
        yk = np.array(y, dtype=float)  # (m,) [m]
        if xk.ndim != 1 or xk.shape != yk.shape or len(xk) < 2:
            raise ValueError(f"x, y have shapes {xk.shape}, {yk.shape}: two lists of the same length >= 2")
        if not (np.all(np.isfinite(xk)) and np.all(np.isfinite(yk))):
            raise ValueError("x, y: finite values [m]")
        if not np.all(np.diff(xk) > 0.0):
            i = int(np.flatnonzero(np.diff(xk) <= 0.0)[0]) + 1
            raise ValueError(f"x[{i}] = {xk[i]!r}: x must increase strictly (the surface must be a function of x)")
        super().__init__(side, position)
        # lazy: scipy.interpolate takes 0.3 s to import (measured, 2-core machine), for a profile only
        from scipy.interpolate import PchipInterpolator

        pchip = PchipInterpolator(xk, yk)
        self.x, self.y = xk, yk
        m0, m1 = float(pchip(xk[0], 1)), float(pchip(xk[-1], 1))  # [-] end tangents
        # pieces: 0 the line before x_0, 1..m-1 the cubics, m the line after x_{m-1}; piece k
        # is h = c0 t^3 + c1 t^2 + c2 t + c3 with t = x - base_k
        self._coef = np.vstack(([0.0, 0.0, m0, yk[0]], np.array(pchip.c).T, [0.0, 0.0, m1, yk[-1]]))  # (m+1, 4)
        self._base = np.concatenate(([xk[0]], xk[:-1], [xk[-1]]))  # (m+1,) [m]
        # arc length at each piece's base, from x_0; then shifted to s(0) = 0
        lengths = self._piece_arc(np.arange(1, len(xk)), np.diff(xk))
        S = np.concatenate(([0.0], np.cumsum(lengths)))  # (m,) [m] at the knots
        self._S = np.concatenate(([0.0], S[:-1], [S[-1]]))  # (m+1,) [m]
        self._S -= self._arc(np.zeros(1))[0]

    def _piece(self, x):
        i = np.searchsorted(self.x, x, side="right")
        return i, x - self._base[i]

    def _h(self, x):
        i, t = self._piece(x)
        c = self._coef[i]  # (..., 4)
        c0, c1, c2, c3 = c[..., 0], c[..., 1], c[..., 2], c[..., 3]
        return ((c0 * t + c1) * t + c2) * t + c3, (3.0 * c0 * t + 2.0 * c1) * t + c2, 6.0 * c0 * t + 2.0 * c1

    def height(self, x):
        i, t = self._piece(np.asarray(x, dtype=float))
        c = self._coef[i]
        return ((c[..., 0] * t + c[..., 1]) * t + c[..., 2]) * t + c[..., 3]

    def _piece_arc(self, i: np.ndarray, t: np.ndarray) -> np.ndarray:
        """Arc length [m] along piece i (n,) from its base to the offset t (n,) [m] (signed)."""
        tq = 0.5 * t[:, None] * (_GL_X + 1.0)  # (n, 16) [m]
        c = self._coef[i]
        h1 = (3.0 * c[:, 0:1] * tq + 2.0 * c[:, 1:2]) * tq + c[:, 2:3]
        return 0.5 * t * (np.sqrt(1.0 + h1 * h1) @ _GL_W)

    def _arc(self, x):
        i, t = self._piece(np.asarray(x, dtype=float))
        return self._S[i] + self._piece_arc(i, t)


# ---------------------------------------------------------------------------------------------
# from the case
# ---------------------------------------------------------------------------------------------

def indenter_from_case(section, surface: np.ndarray | None = None) -> Indenter:
    """The indenter of a validated ``[indenter]`` section (:data:`fingersim.case.fe.Indenter`).

    Placed at ``section.position``; without one, just touching the skin's surface points
    ``surface`` (m, 2) [m] (:func:`touching_position`), which must then be given."""
    side = section.side
    if isinstance(section, FlatIndenter):
        ind: Indenter = Flat(side)
    elif isinstance(section, CylinderIndenter):
        ind = Cylinder(section.radius, side)
    elif isinstance(section, WedgeIndenter):
        ind = Wedge(section.angle, section.tip_radius, side)
    elif isinstance(section, BrailleIndenter):
        ind = Braille(section.dot_height, section.base_diameter, section.pitch, section.dots,
                      section.fillet_radius, side)
    elif isinstance(section, GratingIndenter):
        ind = Grating(section.wavelength, section.amplitude, section.extent, side)
    elif isinstance(section, ProfileIndenter):
        ind = Profile(section.x, section.y, side)
    else:
        raise TypeError(f"not an indenter section: {type(section).__name__}")
    if section.position is not None:
        return ind.placed(section.position)
    if surface is None:
        raise ValueError("indenter.position is not given: pass the skin's surface points to place it touching")
    return ind.placed(touching_position(ind, surface))

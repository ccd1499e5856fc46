r"""Sensor arrays placed in the reference mesh: their points, their host elements, their local coordinates.

A ``[[sensor_arrays]]`` table of the case (:class:`fingersim.case.fe.SensorArray`) becomes a
:class:`SensorArrayPoints`: the reference positions of its points and an evaluation table that
the engine's recorder (:mod:`fingersim.engine.fe.probes`) reads at every increment. Everything
here is computed once, when the model is built.

Placement (reference configuration):

* ``depth`` d at x: ``y = y_s(x) - d``, with ``y_s(x)`` the highest point of the outer surface
  (node set ``surface``) above x: the intersection of the vertical line through x with the
  surface's quadratic element faces (solved exactly on each face);
* ``y``: the absolute height;
* ``film``: ``y = y_b(x)``, the highest point of the bone surface (node set ``bone``) at x.

A ``footprint`` w places k = :data:`FOOTPRINT_POINTS` sub-points at
``x + w ((j + 1/2)/k - 1/2)`` (each placed as its point is: at the same depth below the surface,
on the bone), whose values are averaged (the midpoint rule over the width). On a half section
(a mesh from x = 0 with the node set ``symmetry``) a sub-point at x < 0 reads its mirror image
at -x.

Location: for every (sub-)point, the elements whose bounding box holds it are candidates; the
inverse isoparametric map ``X(xi) = sum_a N_a(xi) X_a = p`` is solved by Newton's method from the
element's centre, and the element hosts the point if the solution lies in the reference element
(within :data:`LOCAL_TOLERANCE`). A point on an edge or at a node is hosted by every element
holding it, each with an equal share: at a node this is the frames' nodal averaging. A point in
no element is outside the body (a CaseError naming the field that put it there).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from fingersim.errors import CaseError
from fingersim.model.fe.geometry import boundary_faces, shape_gradients
from fingersim.model.fe.mesh import Mesh

FOOTPRINT_POINTS = 5  # sub-points averaged over a footprint
LOCAL_TOLERANCE = 1e-8  # [-] a local coordinate this far outside the reference element is still inside
NEWTON_ITERATIONS = 40
NEWTON_TOLERANCE = 1e-13  # [-] of the element's size


@dataclass(frozen=True)
class SensorArrayPoints:
    """One sensor array, located in the reference mesh.

    ``x``, ``y`` (p,) [m] the reference positions of its points (grid: x fastest, then depth:
    point ``j n + i`` is the i-th x at the j-th depth); ``shape`` the layout ((p,) or (m, n)).
    The evaluation table has one row per (sub-point, host element): ``row_sub`` (r,) the
    sub-point, ``element`` (r,), ``local`` (r, 2) its local coordinates there and ``share``
    (r,) the row's share of its sub-point (1 / number of hosts); sub-point s belongs to point
    ``s // k`` with ``k = n_sub`` sub-points per point (1 without a footprint)."""

    name: str
    kind: str
    quantities: tuple[str, ...]
    x: np.ndarray
    y: np.ndarray
    shape: tuple[int, ...]
    n_sub: int
    row_sub: np.ndarray
    element: np.ndarray
    local: np.ndarray
    share: np.ndarray
    footprint: float | None = None  # [m]
    time_constant: float = 0.0  # [s]

    @property
    def n_points(self) -> int:
        return len(self.x)


def shape_values(kind: str, xi: np.ndarray) -> np.ndarray:
    """Shape functions N (p, nen) of the Abaqus CPE8 / CPE6 elements at local points xi (p, 2)."""
    x, e = xi[:, 0], xi[:, 1]
    if kind == "CPE8":
        N = np.empty((len(xi), 8))
        for a, (cx, ce) in enumerate(((-1, -1), (1, -1), (1, 1), (-1, 1))):
            N[:, a] = 0.25 * (1 + x * cx) * (1 + e * ce) * (x * cx + e * ce - 1)
        N[:, 4] = 0.5 * (1 - x * x) * (1 - e)
        N[:, 6] = 0.5 * (1 - x * x) * (1 + e)
        N[:, 5] = 0.5 * (1 + x) * (1 - e * e)
        N[:, 7] = 0.5 * (1 - x) * (1 - e * e)
        return N
    L = 1.0 - x - e
    return np.column_stack([L * (2 * L - 1), x * (2 * x - 1), e * (2 * e - 1), 4 * x * L, 4 * x * e, 4 * e * L])


def _inside(kind: str, xi: np.ndarray, tol: float = LOCAL_TOLERANCE) -> bool:
    if kind == "CPE8":
        return bool(abs(xi[0]) <= 1 + tol and abs(xi[1]) <= 1 + tol)
    return bool(xi[0] >= -tol and xi[1] >= -tol and xi[0] + xi[1] <= 1 + tol)


def inverse_map(kind: str, X: np.ndarray, p: np.ndarray) -> np.ndarray | None:
    """Local coordinates (2,) of the point p (2,) [m] in the element of nodes X (nen, 2) by
    Newton's method (None if it does not converge)."""
    xi = np.zeros(2) if kind == "CPE8" else np.full(2, 1.0 / 3.0)
    size = float(np.ptp(X, axis=0).max())
    for _ in range(NEWTON_ITERATIONS):
        r = shape_values(kind, xi[None])[0] @ X - p
        if np.hypot(*r) <= NEWTON_TOLERANCE * size:
            return xi
        J = np.einsum("ai,aj->ij", X, shape_gradients(kind, xi[None])[0])  # dX_i / dxi_j
        try:
            xi = xi - np.linalg.solve(J, r)
        except np.linalg.LinAlgError:
            return None
        if not np.all(np.isfinite(xi)) or np.abs(xi).max() > 10.0:
            return None
    return xi if np.hypot(*(shape_values(kind, xi[None])[0] @ X - p)) <= 1e3 * NEWTON_TOLERANCE * size else None


class Locator:
    """Host elements of points of ``mesh`` (bounding boxes once, Newton per candidate)."""

    def __init__(self, mesh: Mesh):
        self.mesh = mesh
        X = mesh.nodes[mesh.elements]  # (ne, nen, 2)
        self._X = X
        pad = 1e-9 * float(np.ptp(mesh.nodes, axis=0).max())
        self._lo = X.min(axis=1) - pad
        self._hi = X.max(axis=1) + pad

    def hosts_many(self, P, chunk: int = 2000) -> list[list[tuple[int, np.ndarray]]]:
        """:meth:`hosts` of every point of P (p, 2) [m], Newton's method batched over all
        (point, candidate element) pairs."""
        P = np.asarray(P, dtype=float).reshape(-1, 2)
        out: list[list[tuple[int, np.ndarray]]] = [[] for _ in range(len(P))]
        kind = self.mesh.kind
        for start in range(0, len(P), chunk):
            Q = P[start:start + chunk]
            ip, ie = np.nonzero(np.all((self._lo[None] <= Q[:, None]) & (Q[:, None] <= self._hi[None]), axis=2))
            if ip.size == 0:
                continue
            X = self._X[ie]  # (c, nen, 2)
            target = Q[ip]
            size = np.ptp(X, axis=1).max(axis=1)
            xi = np.zeros((len(ip), 2)) if kind == "CPE8" else np.full((len(ip), 2), 1.0 / 3.0)
            done = np.zeros(len(ip), dtype=bool)
            for _ in range(NEWTON_ITERATIONS):
                r = np.einsum("ca,cai->ci", shape_values(kind, xi), X) - target
                done = np.hypot(r[:, 0], r[:, 1]) <= NEWTON_TOLERANCE * size
                live = ~done & np.all(np.abs(xi) <= 10.0, axis=1)
                if not live.any():
                    break
                J = np.einsum("cai,caj->cij", X[live], shape_gradients(kind, xi[live]))
                det = J[:, 0, 0] * J[:, 1, 1] - J[:, 0, 1] * J[:, 1, 0]
                ok = np.abs(det) > 0
                rl = r[live]
                step = np.column_stack([J[:, 1, 1] * rl[:, 0] - J[:, 0, 1] * rl[:, 1],
                                        -J[:, 1, 0] * rl[:, 0] + J[:, 0, 0] * rl[:, 1]])
                step /= np.where(ok, det, 1.0)[:, None]
                xi[live] -= np.where(ok[:, None], step, 0.0)
                xi[~np.isfinite(xi).all(axis=1)] = 99.0
            r = np.einsum("ca,cai->ci", shape_values(kind, xi), X) - target
            conv = np.hypot(r[:, 0], r[:, 1]) <= 1e3 * NEWTON_TOLERANCE * size
            for c in np.flatnonzero(conv):
                if _inside(kind, xi[c]):
                    out[start + int(ip[c])].append((int(ie[c]), xi[c].copy()))
        return out

    def hosts(self, p) -> list[tuple[int, np.ndarray]]:
        """[(element, local coordinates (2,))] of every element holding the point p (2,) [m]."""
        p = np.asarray(p, dtype=float)
        cand = np.flatnonzero(np.all((self._lo <= p) & (p <= self._hi), axis=1))
        out = []
        for e in cand:
            xi = inverse_map(self.mesh.kind, self._X[e], p)
            if xi is not None and _inside(self.mesh.kind, xi):
                out.append((int(e), xi))
        return out


def boundary_height(mesh: Mesh, node_set: str, x: np.ndarray) -> np.ndarray:
    """[m] the highest y of the boundary faces of ``node_set`` above each x (NaN where no face
    reaches x): the vertical line through x met exactly on each quadratic face."""
    _, _, faces = boundary_faces(mesh, node_set)  # (k, 3): corner, corner, mid-side
    P = mesh.nodes[faces]  # (k, 3, 2)
    # x(s) = x1 s(s-1)/2 + x2 s(s+1)/2 + x3 (1 - s^2), s in [-1, 1]
    x1, x2, x3 = P[:, 0, 0], P[:, 1, 0], P[:, 2, 0]
    y1, y2, y3 = P[:, 0, 1], P[:, 1, 1], P[:, 2, 1]
    a = 0.5 * (x1 + x2) - x3
    b = 0.5 * (x2 - x1)
    span = float(np.ptp(mesh.nodes[:, 0])) or 1.0
    out = np.full(len(x), np.nan)
    for i, x0 in enumerate(np.asarray(x, dtype=float)):
        c = x3 - x0
        best = -math.inf
        for k in range(len(faces)):
            if abs(a[k]) <= 1e-12 * span:
                roots = [-c[k] / b[k]] if abs(b[k]) > 1e-15 * span else []
            else:
                disc = b[k] ** 2 - 4 * a[k] * c[k]
                if disc < -(1e-12 * span) ** 2:
                    continue
                sq = math.sqrt(max(disc, 0.0))
                roots = [(-b[k] - sq) / (2 * a[k]), (-b[k] + sq) / (2 * a[k])]
            for s in roots:
                if -1 - 1e-9 <= s <= 1 + 1e-9:
                    s = min(1.0, max(-1.0, s))
                    best = max(best, y1[k] * s * (s - 1) / 2 + y2[k] * s * (s + 1) / 2 + y3[k] * (1 - s * s))
        if best > -math.inf:
            out[i] = best
    return out


def locate_array(mesh: Mesh, sec, index: int, locator: Locator | None = None) -> SensorArrayPoints:
    """The points of the case's sensor array ``sec`` (``sensor_arrays[index]``), located in ``mesh``.
    Raises CaseError naming the field that puts a point outside the body."""
    where = f"sensor_arrays[{index}]"
    locator = locator or Locator(mesh)
    xs = np.linspace(sec.x[0], sec.x[1], sec.n) if sec.n > 1 else np.array([0.5 * (sec.x[0] + sec.x[1])])
    k = FOOTPRINT_POINTS if sec.footprint is not None else 1
    offsets = sec.footprint * ((np.arange(k) + 0.5) / k - 0.5) if k > 1 else np.zeros(1)
    x_min, x_max = float(mesh.nodes[:, 0].min()), float(mesh.nodes[:, 0].max())
    if sec.footprint is not None and sec.footprint > (x_max - x_min):
        raise CaseError(f"{where}.footprint", sec.footprint, f"at most the body's width ({x_max - x_min:g} m)")
    surface_set = "bone" if sec.kind == "film" else "surface"
    if surface_set not in mesh.node_sets or len(mesh.node_sets[surface_set]) == 0:
        raise CaseError(f"{where}.kind", sec.kind, f"a mesh with a node set {surface_set!r}")
    if sec.kind == "grid":
        depths = np.linspace(sec.depth[0], sec.depth[1], sec.m) if sec.m > 1 else np.array([sec.depth[0]])
        blame = "depth"
    elif sec.kind == "line" and sec.y is None:
        depths, blame = np.array([sec.depth]), "depth"
    elif sec.kind == "line":
        depths, blame = None, "y"
    else:
        depths, blame = np.zeros(1), "x"
    sub_x = (xs[:, None] + offsets[None, :]).ravel()  # (n k,)
    if "symmetry" in mesh.node_sets and abs(x_min) <= 1e-12 * (x_max - x_min) and (xs >= 0).all():
        sub_x = np.abs(sub_x)  # a half section: a footprint across x = 0 reads its mirror image
    if sec.kind == "line" and sec.y is not None:
        top = np.full(len(sub_x), float(sec.y))
        top_c = np.full(len(xs), float(sec.y))
    else:
        top = boundary_height(mesh, surface_set, sub_x)
        top_c = boundary_height(mesh, surface_set, xs)
        bad = np.flatnonzero(~np.isfinite(top))
        if bad.size:
            field = "footprint" if sec.footprint is not None and np.isfinite(top_c).all() else "x"
            raise CaseError(f"{where}.{field}", sec.footprint if field == "footprint" else list(sec.x),
                            f"points above the {surface_set} (x = {sub_x[bad[0]]:g} m has no {surface_set} "
                            f"above it)")
    if depths is None:
        sub_y, px, py = top[None, :], xs, top_c
    else:
        sub_y = top[None, :] - depths[:, None]  # (m, n k)
        px = np.tile(xs, len(depths))
        py = (top_c[None, :] - depths[:, None]).ravel()
    sub_x_all = np.tile(sub_x, sub_y.shape[0])
    sub_y_all = sub_y.ravel()
    rows_sub, rows_e, rows_xi, rows_w = [], [], [], []
    all_hosts = locator.hosts_many(np.column_stack([sub_x_all, sub_y_all]))
    for s, (xx, yy) in enumerate(zip(sub_x_all, sub_y_all)):
        hosts = all_hosts[s]
        if not hosts:
            what = {"depth": "beyond the skin (into the bone, below the base) or outside the body",
                    "y": "outside the body", "x": "outside the body"}[blame]
            field = "footprint" if (k > 1 and locator.hosts((px[s // k], py[s // k]))) else blame
            value = {"depth": sec.depth, "y": sec.y, "x": list(sec.x), "footprint": sec.footprint}[field]
            raise CaseError(f"{where}.{field}", list(value) if isinstance(value, tuple) else value,
                            f"points inside the body: ({xx:g}, {yy:g}) m is {what}")
        for e, xi in hosts:
            rows_sub.append(s)
            rows_e.append(e)
            rows_xi.append(xi)
            rows_w.append(1.0 / len(hosts))
    return SensorArrayPoints(
        name=sec.name, kind=sec.kind, quantities=tuple(sec.quantities), x=np.asarray(px, dtype=float),
        y=np.asarray(py, dtype=float), shape=(sec.m, sec.n) if sec.kind == "grid" else (sec.n,), n_sub=k,
        row_sub=np.asarray(rows_sub, dtype=np.int64), element=np.asarray(rows_e, dtype=np.int64),
        local=np.asarray(rows_xi, dtype=float).reshape(-1, 2), share=np.asarray(rows_w, dtype=float),
        footprint=sec.footprint, time_constant=float(sec.time_constant))


def locate_arrays(mesh: Mesh, sections) -> tuple[SensorArrayPoints, ...]:
    """Every sensor array of the case, located (one locator for all)."""
    if not sections:
        return ()
    loc = Locator(mesh)
    return tuple(locate_array(mesh, sec, i, loc) for i, sec in enumerate(sections))

r"""The plate's active set: exact frictionless contact of the surface nodes with a flat rigid plate.

The plate is at height ``h0 + d`` (``d`` its U2 [m]). A contact candidate i (a surface node,
reference height Y_i, vertical DOF u_yi) in the active set A is held on the plate::

    y_i = Y_i + u_yi = h0 + d                                  (constraint row, replaces its
                                                                vertical equilibrium row)

and its reaction ``lambda_i = -f_int,yi`` [N] (>= 0) is what the plate pushes with. The plate
row closes the system::

    sum_{i in A} f_int,yi + F(t) = 0      force control
    d = d(t)                              displacement control
    d = d_n                               released (A empty; afterwards the plate is placed on
                                          the surface at zero force, d = max_i y_i - h0)

The active set is right when no held node pulls (``lambda_i >= -1e-9 max |lambda|``) and no
free node penetrates (gap ``g_i = h0 + d - y_i >= -GAP_TOL``).

Contact edge (:meth:`PlateContact.beyond_edge`): near the edge of a smooth contact the
pressure goes like ``sqrt(a - s)`` (s the distance from the apex), so ``p^2`` is linear in s;
``p_i = lambda_i / w_i`` with ``w_i`` the node's tributary length
(:func:`fingersim.model.fe.geometry.tributary_lengths`, the same weights as CPRESS).
"""
from __future__ import annotations

import numpy as np

from fingersim.model.fe.geometry import tributary_lengths
from fingersim.model.fe.model import DISP_CONTROL, FORCE_CONTROL, FEModel

GAP_TOL = 1e-9  # [m] penetration allowed to an inactive surface node


class PlateContact:
    """The contact candidates of a model (``model.surface``) and their active-set tests.

    ``rows`` (m,): the row of each candidate's vertical DOF in the reduced system (``nf`` free
    DOFs, the plate's row ``nf`` last).
    """

    def __init__(self, model: FEModel, rows: np.ndarray, nf: int):
        mesh = model.mesh
        self.model = model
        self.rows = rows  # (m,) int
        self.nf = nf
        self.y_dof = 2 * model.surface + 1  # (m,) int: each candidate's y DOF
        self.Y = mesh.nodes[model.surface, 1]  # (m,) [m] reference heights
        # distance of each candidate from the highest one (the apex)
        apex = mesh.nodes[model.surface[int(np.argmax(self.Y))]]
        self.dist = np.hypot(*(mesh.nodes[model.surface] - apex).T)  # (m,) [m]
        w = tributary_lengths(mesh, model.surface)  # (m,) [m]
        # a candidate on no face of the "surface" set (none in a valid mesh) gets the largest
        # weight: it only enters the edge prediction
        self.weight = np.where(w > 0, w, max(float(w.max(initial=0.0)), 1.0))  # (m,) [m]

    def fill_rows(self, r: np.ndarray, f: np.ndarray, u: np.ndarray, d: float, t: float, active: np.ndarray,
                  mode: int, d_held: float) -> None:
        """Write the constraint rows of the active nodes and the plate row into the reduced
        residual ``r`` (nf + 1,); ``f`` (n_dof,) [N] internal force, ``u`` (n_dof,) [m], ``d`` [m]
        plate U2, ``d_held`` [m] the plate U2 kept while released."""
        m = self.model
        act = np.flatnonzero(active)
        r[self.rows[act]] = (self.Y[act] + u[self.y_dof[act]]) - (m.h0 + d)
        if mode == FORCE_CONTROL:
            r[self.nf] = f[self.y_dof[act]].sum() + m.plate_target(t)
        elif mode == DISP_CONTROL:
            r[self.nf] = d - m.plate_target(t)
        else:
            r[self.nf] = d - d_held  # held; the plate is placed on the surface afterwards

    def change(self, f: np.ndarray, u: np.ndarray, d: float, active: np.ndarray):
        """(leave, join, lam): (m,) masks of the active nodes pulling and the inactive ones
        penetrating, and the reactions lam (m,) [N] at the state (f, u, d)."""
        lam = -f[self.y_dof]
        gap = (self.model.h0 + d) - (self.Y + u[self.y_dof])
        lam_tol = 1e-9 * max(1.0, float(np.abs(lam[active]).max(initial=0.0)))
        return active & (lam < -lam_tol), ~active & (gap < -GAP_TOL), lam

    def next_set(self, active: np.ndarray, leave: np.ndarray, join: np.ndarray, lam: np.ndarray,
                 cautious: bool) -> np.ndarray:
        """The next active set: the penetrating nodes join; the pulling ones leave all at once,
        with the held nodes beyond the predicted contact edge, or (``cautious``, after a
        recurring set) only the most tensile one."""
        new = active | join
        if leave.any():
            if cautious:  # release the most tensile one first: the others may follow
                new[np.flatnonzero(leave)[np.argmin(lam[leave])]] = False
            else:
                new &= ~leave
                new &= ~self.beyond_edge(lam, active & ~leave)
                if not new.any():
                    new = (active | join) & ~leave
        return new

    def beyond_edge(self, lam: np.ndarray, held: np.ndarray, n_fit: int = 4) -> np.ndarray:
        """(m,) bool: held nodes beyond the predicted edge of the contact zone around the apex.

        A least-squares line through the outermost ``n_fit`` held nodes' p^2 = (lam / tributary
        length)^2 against their distance from the apex gives the edge a (module docstring).
        Releasing what lies beyond it at once saves the one-node-per-iteration peeling of an
        active set that started too wide. Only the path to the active set changes: the exit
        test does not.
        """
        idx = np.flatnonzero(held)
        out = np.zeros(len(held), dtype=bool)
        if len(idx) < n_fit + 2:
            return out
        idx = idx[np.argsort(self.dist[idx])][-n_fit:]
        p = lam[idx] / self.weight[idx]
        if np.any(p <= 0.0):
            return out
        sx = self.dist[idx]
        slope, icpt = np.polyfit(sx, p * p, 1)
        if not slope < 0.0:
            return out
        a = -icpt / slope
        return held & (self.dist > a)

    def resting_height(self, u: np.ndarray) -> float:
        """The plate U2 [m] resting on the highest point of the surface (released plate)."""
        return float((self.Y + u[self.y_dof]).max() - self.model.h0)

    def highest_gap_node(self, u: np.ndarray, d: float) -> int:
        """Index into the candidates of the node nearest the plate (the first to touch)."""
        return int(np.argmax(self.Y + u[self.y_dof] - (self.model.h0 + d)))

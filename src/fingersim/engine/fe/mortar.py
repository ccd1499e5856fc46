r"""Contact of the skin's surface with a rigid analytic indenter, integrated over the surface segments.

The skin's contact surface is the chain of quadratic element faces on the node set ``surface``
(corners a, b, mid-side node m; ``s in [-1, 1]``; standard shape functions ``N_a = s (s - 1)/2``,
``N_b = s (s + 1)/2``, ``N_m = 1 - s^2``). Each surface node j carries a normal and a tangential
multiplier, interpolated on every face by the *dual* shape functions ``psi_j`` (Wohlmuth 2000;
Popp et al. 2010): on each face ``psi = A N`` with ``A = D M^-1``, ``M`` the face's mass matrix
``int N N^T dS`` and ``D = diag(int N dS)``, so that they are biorthogonal to the shape functions,
``int psi_j N_k dS = delta_jk w_j``, ``w_j = int N_j dS`` the node's weight (its tributary length
[m], the same as :func:`fingersim.model.fe.geometry.tributary_lengths`). The integrals are over
the reference faces (``dS`` reference length): the multipliers are forces per reference area.

Weighted gap and weighted slip of node j (``g``, ``s`` the signed gap and the surface coordinate
of a point of the face to the indenter, :mod:`fingersim.model.fe.indenters`; ``s^n`` the same
material point's coordinate at the start of the increment)::

    g~_j = (1 / w_j) int psi_j g(x(S)) dS,      u~_T,j = (1 / w_j) int psi_j (s(x(S)) - s^n(S)) dS

by 6-point Gauss-Legendre quadrature on every face. Where ``g`` and ``s`` are affine in the
point's position (a flat indenter) biorthogonality makes these the nodal gap and slip exactly:
the formulation is then nodal collocation with consistent weights (a flat press is today's
plate to round-off). On a curved object the gap is integrated, not sampled at the nodes.

Kinematics. The unknowns of one face are its nodes' displacements and the indenter's
displacement ``d`` (2,), which enters every point as ``x - d``; they are numbered in an
*extended* DOF vector: the mesh's ``n_dof`` DOFs, then ``d_1``, ``d_2``. At a point
``x = sum_k N_k x_k`` with data from :meth:`~fingersim.model.fe.indenters.Indenter.closest`
(normal n, tangent t, curvature kappa, gap g)::

    dg/dx = n,                  d2g/dx2 = kappa / (1 + kappa g) t t^T
    ds/dx = t / (1 + kappa g),  d2s/dx2 = -kappa (n t^T + t n^T) / (1 + kappa g)^2

(the term of d kappa / ds is left out: zero on lines and arcs, and multiplied by g, which
vanishes on the contact, elsewhere). The point's position depends on the extended DOFs through
``P = [N_a I, N_b I, N_m I, -I]``. The contact force on the extended DOFs of multipliers
``lam_N``, ``lam_T`` (m,) [N] is ``f_c = B_N^T lam_N + B_T^T lam_T`` with ``B = d(g~, u~_T)/dz``;
its rows ``n_dof``, ``n_dof + 1`` are the force of the skin on the indenter, and its derivative
``K_c = sum_j lam_N,j d2 g~_j / dz2 + lam_T,j d2 u~_T,j / dz2``.

References: B. I. Wohlmuth (2000), A mortar finite element method using dual spaces for the
Lagrange multiplier, SIAM J. Numer. Anal. 38, 989-1012; A. Popp, M. Gitterle, M. W. Gee,
W. A. Wall (2010), A dual mortar approach to 3D finite deformation contact with consistent
linearization, IJNME 83, 1428-1465.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from fingersim.model.fe.geometry import boundary_faces
from fingersim.model.fe.indenters import Indenter
from fingersim.model.fe.mesh import Mesh

N_GAUSS = 6  # [-] Gauss-Legendre points per face
_GX, _GW = np.polynomial.legendre.leggauss(N_GAUSS)


def _shape(s: np.ndarray) -> np.ndarray:
    """(q, 3): N_a, N_b, N_m of the quadratic face at ``s`` (q,)."""
    return np.column_stack((0.5 * s * (s - 1.0), 0.5 * s * (s + 1.0), 1.0 - s * s))


def _dshape(s: np.ndarray) -> np.ndarray:
    return np.column_stack((s - 0.5, s + 0.5, -2.0 * s))


@dataclass(frozen=True)
class Kinematics:
    """The weighted gaps and slips at one configuration, and their first derivatives.

    ``g`` (m,) [m], ``uT`` (m,) [m] (the slip since the increment's start), ``s`` (k, q) [m]
    every quadrature point's surface coordinate (the next increment's ``s^n``), ``BN``, ``BT``
    (m, n_dof + 2) sparse [-] (d g~ / dz, d u~_T / dz over the extended DOFs); ``point`` the
    indenter data at the quadrature points (flattened (k q,)), for the second derivatives."""

    g: np.ndarray
    uT: np.ndarray
    s: np.ndarray
    BN: sp.csr_matrix
    BT: sp.csr_matrix
    normal: np.ndarray  # (k q, 2)
    tangent: np.ndarray  # (k q, 2)
    kappa: np.ndarray  # (k q,) [1/m]
    gq: np.ndarray  # (k q,) [m] the gap at the quadrature points
    bn: np.ndarray  # (k, 3, 8) [-] each face's entries of BN: rows its 3 nodes, columns its 8 DOFs
    bt: np.ndarray  # (k, 3, 8) [-] the same of BT


class SegmentContact:
    """The contact surface of ``mesh`` (faces on the node set ``surface``) against ``indenter``.

    ``nodes`` (m,) int: the surface nodes (sorted), the multipliers' owners; ``weight`` (m,) [m]
    their weights ``w_j``."""

    def __init__(self, mesh: Mesh, indenter: Indenter, node_set: str = "surface"):
        _, _, faces = boundary_faces(mesh, node_set)
        if len(faces) == 0:
            raise ValueError(f"no element face lies on the node set {node_set!r}")
        self.mesh = mesh
        self.indenter = indenter
        self.n_dof = mesh.n_dof
        self.faces = faces  # (k, 3) node indices: corner a, corner b, mid-side m
        self.nodes = np.unique(faces)  # (m,)
        self.local = np.searchsorted(self.nodes, faces)  # (k, 3) index into nodes
        k = len(faces)
        X = mesh.nodes[faces]  # (k, 3, 2)
        N = _shape(_GX)  # (q, 3)
        dN = _dshape(_GX)
        J = np.hypot(*np.einsum("qa,kai->kqi", dN, X).transpose(2, 0, 1))  # (k, q) reference |dx/ds|
        wq = J * _GW[None, :]  # (k, q) [m]
        M = np.einsum("qa,qb,kq->kab", N, N, wq)  # (k, 3, 3)
        Dd = np.einsum("qa,kq->ka", N, wq)  # (k, 3)
        A = Dd[:, :, None] * np.linalg.inv(M)  # (k, 3, 3): psi = A N
        psi = np.einsum("kab,qb->kqa", A, N)  # (k, q, 3)
        self.weight = np.zeros(len(self.nodes))
        np.add.at(self.weight, self.local, Dd)
        self.N = N  # (q, 3)
        # c[k, q, a] = psi_a(s_q) J W_q / w_a: the weight of point q in node a's weighted quantities
        self.c = psi * wq[:, :, None] / self.weight[self.local][:, None, :]
        self.n_points = k * N_GAUSS
        # extended DOFs of every face: (k, 8) = x_a, y_a, x_b, y_b, x_m, y_m, d1, d2
        dofs = np.empty((k, 8), dtype=np.int64)
        dofs[:, 0:6:2] = 2 * faces
        dofs[:, 1:6:2] = 2 * faces + 1
        dofs[:, 6] = self.n_dof
        dofs[:, 7] = self.n_dof + 1
        self.dofs = dofs
        # P[q] (2, 8): d x_q / d z_face
        P = np.zeros((N_GAUSS, 2, 8))
        for a in range(3):
            P[:, 0, 2 * a] = N[:, a]
            P[:, 1, 2 * a + 1] = N[:, a]
        P[:, 0, 6] = -1.0
        P[:, 1, 7] = -1.0
        self.P = P
        # sparsity of B (rows: the face's 3 owners; cols: its 8 DOFs), and of K (8 x 8 per face)
        self._brow = np.repeat(self.local, 8, axis=1)  # (k, 24)
        self._bcol = np.tile(dofs, (1, 3))  # (k, 24)
        self._krow = np.repeat(dofs, 8, axis=1)  # (k, 64)
        self._kcol = np.tile(dofs, (1, 8))

    @property
    def n_ext(self) -> int:
        """The extended DOF count: the mesh's DOFs and the indenter's two."""
        return self.n_dof + 2

    def points(self, u: np.ndarray) -> np.ndarray:
        """(k, q, 2) [m] the current positions of the quadrature points (u (n_dof,) [m])."""
        x = self.mesh.nodes[self.faces] + u.reshape(-1, 2)[self.faces]  # (k, 3, 2)
        return np.einsum("qa,kai->kqi", self.N, x)

    def coordinates(self, u: np.ndarray, d) -> np.ndarray:
        """(k, q) [m] every quadrature point's surface coordinate s at (u, d)."""
        cl = self.indenter.closest(self.points(u).reshape(-1, 2), d)
        return cl.s.reshape(len(self.faces), N_GAUSS)

    def node_gaps(self, u: np.ndarray, d) -> np.ndarray:
        """(m,) [m] the signed gap of each surface node itself (not weighted)."""
        x = self.mesh.nodes[self.nodes] + u.reshape(-1, 2)[self.nodes]
        return self.indenter.closest(x, d).g

    def evaluate(self, u: np.ndarray, d, s_old: np.ndarray) -> Kinematics:
        """The weighted gaps and slips at displacement ``u`` (n_dof,) [m], indenter
        displacement ``d`` (2,) [m], the quadrature points' coordinates at the increment's start
        ``s_old`` (k, q) [m], with their derivatives."""
        k = len(self.faces)
        cl = self.indenter.closest(self.points(u).reshape(-1, 2), d)
        g = cl.g.reshape(k, N_GAUSS)
        s = cl.s.reshape(k, N_GAUSS)
        m = len(self.nodes)
        gN = np.zeros(m)
        uT = np.zeros(m)
        np.add.at(gN, self.local, np.einsum("kqa,kq->ka", self.c, g))
        np.add.at(uT, self.local, np.einsum("kqa,kq->ka", self.c, s - s_old))
        n = cl.normal.reshape(k, N_GAUSS, 2)
        t = cl.tangent.reshape(k, N_GAUSS, 2)
        kappa = cl.curvature.reshape(k, N_GAUSS)
        ds = t / (1.0 + kappa * g)[:, :, None]  # (k, q, 2)
        # d g_q / d z_face = n^T P_q: (k, q, 8)
        dg = np.einsum("kqi,qiz->kqz", n, self.P)
        dsz = np.einsum("kqi,qiz->kqz", ds, self.P)
        bn = np.einsum("kqa,kqz->kaz", self.c, dg)  # (k, 3, 8)
        bt = np.einsum("kqa,kqz->kaz", self.c, dsz)
        shape = (m, self.n_ext)
        BN = sp.csr_matrix((bn.reshape(k, 24).ravel(), (self._brow.ravel(), self._bcol.ravel())), shape=shape)
        BT = sp.csr_matrix((bt.reshape(k, 24).ravel(), (self._brow.ravel(), self._bcol.ravel())), shape=shape)
        return Kinematics(gN, uT, s, BN, BT, cl.normal, cl.tangent, cl.curvature, cl.g, bn, bt)

    def stiffness(self, kin: Kinematics, lam_N: np.ndarray, lam_T: np.ndarray) -> sp.csr_matrix:
        """``K_c`` (n_ext, n_ext) sparse [N/m]: the derivative of the contact force
        ``B_N^T lam_N + B_T^T lam_T`` over the extended DOFs at fixed multipliers (its curvature
        terms; zero on a flat)."""
        Ke = self.stiffness_blocks(kin, lam_N, lam_T)
        if Ke is None:
            return sp.csr_matrix((self.n_ext, self.n_ext))
        k = len(self.faces)
        return sp.csr_matrix((Ke.reshape(k, 64).ravel(), (self._krow.ravel(), self._kcol.ravel())),
                             shape=(self.n_ext, self.n_ext))

    def stiffness_blocks(self, kin: Kinematics, lam_N: np.ndarray, lam_T: np.ndarray) -> np.ndarray | None:
        """(k, 8, 8) [N/m] each face's block of :meth:`stiffness` over its extended DOFs
        (``dofs``), or None where the object has no curvature at any point."""
        k = len(self.faces)
        n = kin.normal.reshape(k, N_GAUSS, 2)
        t = kin.tangent.reshape(k, N_GAUSS, 2)
        kappa = kin.kappa.reshape(k, N_GAUSS)
        g = kin.gq.reshape(k, N_GAUSS)
        if not np.any(kappa):
            return None
        lamN = np.einsum("kqa,ka->kq", self.c, lam_N[self.local])  # (k, q) [N] per point
        lamT = np.einsum("kqa,ka->kq", self.c, lam_T[self.local])
        den = 1.0 + kappa * g
        tt = np.einsum("kqi,kqj->kqij", t, t)
        nt = np.einsum("kqi,kqj->kqij", n, t)
        H = (lamN * kappa / den)[:, :, None, None] * tt \
            - (lamT * kappa / den ** 2)[:, :, None, None] * (nt + nt.transpose(0, 1, 3, 2))  # (k, q, 2, 2)
        return np.einsum("qiz,kqij,qjy->kzy", self.P, H, self.P)  # (k, 8, 8)

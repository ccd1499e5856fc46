r"""One-step integrators of the lumped finger, as step operators for the compiled kernel.

Both integrators share one stage order (see :mod:`fingersim.engine.lumped.kernel`)::

    predict   v_free = Pq q_k + Pv v_k + Pa a            (a = load amplitudes at t, t+h/2, t+h)
    contacts  index set: g + (h/2) u_N <= tol (predicted gap at mid-step)
    solve     one-step non-smooth problem: u = W p + u_free (+ e u_N,k), 2D Coulomb, as an LCP
    correct   v_{k+1} = v_free + G p
    advance   q_{k+1} = q_k + h (theta_q v_{k+1} + (1 - theta_q) v_k)   on the Moreau DOFs,
              x_f,{k+1} = Rx x_f + Rc0 x_c,k + Rc1 x_c,{k+1} + Ra a   on the RK4 DOFs (split only)

``theta_moreau_jean`` (monolithic theta-Moreau-Jean, Jean 1999; Acary & Brogliato 2008, ch. 10),
for all DOFs (q displacement, F = B a)::

    W_hat = M + h theta C + h^2 theta^2 K
    W_hat v_{k+1} = (M - h(1-theta) C - h^2 theta (1-theta) K) v_k - h K q_k
                    + h (theta F_{k+1} + (1-theta) F_k) + H^T p
    q_{k+1} = q_k + h (theta v_{k+1} + (1-theta) v_k)

It is the trapezoidal rule for theta = 1/2 (energy-conserving without damping or impacts) and
unconditionally stable for theta >= 1/2. Delassus operator W = H W_hat^-1 H^T.

``moreau_rk4`` (the split scheme of the lumped-finger paper): the contact nodes c step with
Moreau's midpoint scheme, the others f with classical RK4; the springs couple them explicitly::

    q_m = q_k + (h/2) v_k                                   (all nodes)
    M_c (v_c,{k+1} - v_c,k) = h (F_c(t + h/2) - K_c: q_m - C_c: v_k) + H_c^T p
    q_c,{k+1} = q_m,c + (h/2) v_c,{k+1}
    RK4 on x_f = (q_f, v_f):  x_f' = A_ff x_f + A_fc x_c(s) + B_f a(s),
        with x_c(s) linear between (q_c, v_c)_k and (q_c, v_c)_{k+1}

The split is explicit: its stability limit comes from the model (see ``stability``); its
Delassus operator H_c M_c^-1 H_c^T is block-diagonal, one 2 x 2 block per contact. Because the
network is linear, the RK4 stages collapse into constant matrices (Rx, Rc0, Rc1, Ra) computed
here by matrix algebra; ``tests/unit/test_lumped_kernel_reference.py`` evaluates the same
stages one by one from M, K and C and checks that the kernel agrees to round-off.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fingersim.model.lumped import LumpedModel


@dataclass(frozen=True)
class StepOperators:  # arrays are made C-contiguous in __post_init__ (numba specialises on layout)
    """Constant operators of one step of size h, for the compiled kernel. Shapes: n = n_dof,
    p = number of Moreau DOFs, f = number of RK4 DOFs, l = number of load components."""

    name: str
    h: float  # [s]
    theta_q: float  # [-] position weight on the Moreau DOFs
    pred: np.ndarray  # (p,) int, the Moreau DOFs
    Pq: np.ndarray  # (p, n) [1/s]
    Pv: np.ndarray  # (p, n) [-]
    Pa: np.ndarray  # (p, 3 l) [m/(N s)] for amplitudes (a(t), a(t+h/2), a(t+h))
    G: np.ndarray  # (p, 2 nc) [1/kg]
    W: np.ndarray  # (2 nc, 2 nc) [1/kg] Delassus operator, rows (N, T) per contact
    cpos: np.ndarray  # (nc, 2) int: where contact c's x and y DOFs are in `pred`
    free: np.ndarray  # (f,) int, the RK4 DOFs (empty for the monolithic scheme)
    Rx: np.ndarray  # (2f, 2f)
    Rc0: np.ndarray  # (2f, 2p)
    Rc1: np.ndarray  # (2f, 2p)
    Ra: np.ndarray  # (2f, 3 l)

    def __post_init__(self):
        for name, value in vars(self).items():
            if isinstance(value, np.ndarray):
                object.__setattr__(self, name, np.ascontiguousarray(value))

    @property
    def P(self) -> np.ndarray:
        """(p, 2n + 3l) = [Pq Pv Pa], acting on (q, v, a): one contiguous mat-vec in the kernel."""
        return np.ascontiguousarray(np.hstack([self.Pq, self.Pv, self.Pa]))

    @property
    def R(self) -> np.ndarray:
        """(2f, 2f + 3p + 3l), acting on (x_f, q_c0, v_c0, v_c1, a).

        The Moreau position update q_c1 = q_c0 + (h/2)(v_c0 + v_c1) (theta_q = 1/2) is folded
        into the columns, so the new contact positions need not be fed in: p columns fewer."""
        if len(self.free) == 0:
            return np.zeros((0, 0))
        assert self.theta_q == 0.5
        p = len(self.pred)
        Rq1, Rv1 = self.Rc1[:, :p], self.Rc1[:, p:]
        half = 0.5 * self.h
        Rc0 = self.Rc0 + np.hstack([Rq1, half * Rq1])
        Rv = half * Rq1 + Rv1
        return np.ascontiguousarray(np.hstack([self.Rx, Rc0, Rv, self.Ra]))


def _load_matrix(model: LumpedModel) -> np.ndarray:
    """B (n_dof, n_load): F(t) = B a(t)."""
    if not model.loads:
        return np.zeros((model.n_dof, 0))
    return np.stack([L.b for L in model.loads], axis=1)


def _cpos(model: LumpedModel, pred: np.ndarray) -> np.ndarray:
    where = {int(d): i for i, d in enumerate(pred)}
    return np.array([[where[2 * c], where[2 * c + 1]] for c in model.contact_nodes], dtype=np.int64).reshape(-1, 2)


def theta_moreau_jean(model: LumpedModel, h: float, theta: float = 0.5) -> StepOperators:
    M, K, C = model.M, model.K, model.C
    n = model.n_dof
    B = _load_matrix(model)
    l = B.shape[1]
    What = M + h * theta * C + h * h * theta * theta * K
    Wi = np.linalg.inv(What)
    Pq = -h * Wi @ K
    Pv = Wi @ (M - h * (1 - theta) * C - h * h * theta * (1 - theta) * K)
    WiB = h * Wi @ B
    Pa = np.hstack([(1 - theta) * WiB, np.zeros((n, l)), theta * WiB])
    H = model.H()
    G = Wi @ H.T
    W = H @ G
    pred = np.arange(n, dtype=np.int64)
    e = np.zeros((0, 0))
    return StepOperators("theta_moreau_jean", h, theta, pred, Pq, Pv, Pa, G, 0.5 * (W + W.T),
                         _cpos(model, pred), np.zeros(0, dtype=np.int64), e,
                         np.zeros((0, 2 * n)), np.zeros((0, 2 * n)), np.zeros((0, 3 * l)))


def moreau_rk4(model: LumpedModel, h: float, theta: float = 0.5) -> StepOperators:
    """The lumped-finger paper's split (Moreau + RK4). ``theta`` is unused (the Moreau part is the midpoint scheme)."""
    M, K, C = model.M, model.K, model.C
    n = model.n_dof
    B = _load_matrix(model)
    l = B.shape[1]
    cdofs = np.sort(np.concatenate([2 * model.contact_nodes, 2 * model.contact_nodes + 1])).astype(np.int64)
    fdofs = np.setdiff1d(np.arange(n), cdofs).astype(np.int64)
    p, f = len(cdofs), len(fdofs)
    minv_c = 1.0 / np.diag(M)[cdofs]
    Kc, Cc = K[cdofs], C[cdofs]
    E = np.zeros((p, n)); E[np.arange(p), cdofs] = 1.0
    Pq = -h * minv_c[:, None] * Kc
    Pv = E - h * minv_c[:, None] * (0.5 * h * Kc + Cc)
    Pa = np.hstack([np.zeros((p, l)), h * minv_c[:, None] * B[cdofs], np.zeros((p, l))])
    H = model.H()[:, cdofs]
    G = minv_c[:, None] * H.T
    W = H @ G

    # RK4 on x_f = (q_f, v_f) with x_c(s) linear in s; every stage is affine in
    # z = (x_f, x_c0, x_c1, a0, am, a1). Represent each stage value as a matrix acting on z.
    minv_f = 1.0 / np.diag(M)[fdofs]
    Aff = np.block([[np.zeros((f, f)), np.eye(f)],
                    [-minv_f[:, None] * K[np.ix_(fdofs, fdofs)], -minv_f[:, None] * C[np.ix_(fdofs, fdofs)]]])
    Afc = np.block([[np.zeros((f, p)), np.zeros((f, p))],
                    [-minv_f[:, None] * K[np.ix_(fdofs, cdofs)], -minv_f[:, None] * C[np.ix_(fdofs, cdofs)]]])
    Bf = np.vstack([np.zeros((f, l)), minv_f[:, None] * B[fdofs]])
    nz = 2 * f + 4 * p + 3 * l
    o_x, o_c0, o_c1, o_a = 0, 2 * f, 2 * f + 2 * p, 2 * f + 4 * p
    X = np.zeros((2 * f, nz)); X[:, o_x:o_x + 2 * f] = np.eye(2 * f)

    def xc(s: float) -> np.ndarray:  # x_c at fraction s of the step
        Z = np.zeros((2 * p, nz))
        Z[:, o_c0:o_c0 + 2 * p] = (1 - s) * np.eye(2 * p)
        Z[:, o_c1:o_c1 + 2 * p] = s * np.eye(2 * p)
        return Z

    def a(j: int) -> np.ndarray:  # amplitudes at t, t+h/2, t+h
        Z = np.zeros((l, nz))
        Z[:, o_a + j * l:o_a + (j + 1) * l] = np.eye(l)
        return Z

    def rhs(s: float, j: int, x: np.ndarray) -> np.ndarray:
        return Aff @ x + Afc @ xc(s) + Bf @ a(j)

    k1 = rhs(0.0, 0, X)
    k2 = rhs(0.5, 1, X + 0.5 * h * k1)
    k3 = rhs(0.5, 1, X + 0.5 * h * k2)
    k4 = rhs(1.0, 2, X + h * k3)
    R = X + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    return StepOperators("moreau_rk4", h, 0.5, cdofs, Pq, Pv, Pa, G, W, _cpos(model, cdofs), fdofs,
                         R[:, o_x:o_x + 2 * f], R[:, o_c0:o_c0 + 2 * p], R[:, o_c1:o_c1 + 2 * p],
                         R[:, o_a:])


INTEGRATORS = {"theta_moreau_jean": theta_moreau_jean, "moreau_rk4": moreau_rk4}


def step_operators(model: LumpedModel, scheme: str, h: float, theta: float = 0.5) -> StepOperators:
    return INTEGRATORS[scheme](model, h, theta)

#!/usr/bin/python3
r"""FEniCSx (dolfinx 0.5) peer of fingersim's FE creep problem (the artificial-skin fingertip).

Standalone script for the *system* interpreter (Debian python3-dolfinx 0.5.2 with petsc4py,
ufl, basix, mpi4py; fingersim itself never imports dolfinx)::

    /usr/bin/python3 benchmarks/peers/dolfinx_creep.py PROBLEM.npz OUT.json [--penalty-factor K]
        [--predictor rate|none] [--cache-dir DIR]

``PROBLEM.npz`` is written by ``benchmarks/peers/fe_peer_problem.py`` (the project's venv) from
fingersim's own model: nodes, 6-node triangles (Abaqus / gmsh node order), the held DOFs, the
contact candidates, the plate height, the sensors, the material constants and the increment
times of fingersim's accepted increments. This script steps exactly those increments.

The discrete problem (the same as fingersim's CPE6, ``formulation = "standard"``)
-------------------------------------------------------------------------------
* P2 displacement on the P2 (curved, isoparametric) mesh, built with ``create_mesh`` from the
  gmsh-ordered connectivity permuted by ``dolfinx.io.gmshio.cell_perm_array`` (gmsh mid-sides
  01, 12, 20 -> dolfinx edges 12, 20, 01); the node map is checked on the coordinates.
* Total Lagrangian, plane strain (3D ``F`` with ``F33 = 1``), out-of-plane thickness ``t``
  multiplying the residual (forces in N for the slice). Quadrature: degree 2, basix' default
  3-point rule, points ``(1/6, 1/6), (2/3, 1/6), (1/6, 2/3)``: the same physical points as
  fingersim's CPE6 rule (the set is symmetric under the vertex permutations between the two
  reference numberings).
* Ogden (Abaqus form) with the *instantaneous* constants, written as an energy of the in-plane
  eigenvalues of ``C`` (closed form; the root regularised by ``SQRT_EPS``, which moves the
  stress by ~1e-14 relative; the energy is even in the root so the tangent stays finite),
  plus ``U_vol = (J - 1)^2 / D1``; ``S0iso = 2 dW_iso/dC``, ``S0vol = 2 dU_vol/dC`` by ufl.diff.
* Prony (Simo 1987), fingersim's recursion: ``Q_i(n+1) = E_i Q_i(n) + g_i (a_i S0iso(n+1) +
  b_i S0iso(n))``, so that ``S(n+1) = S0vol + w S0iso(n+1) - H`` with ``w = 1 - sum g_i a_i``
  (a ``Constant``) and ``H = sum_i (E_i Q_i(n) + g_i b_i S0iso(n))`` (a function on a
  degree-2 ``Quadrature`` element). ``Q_i`` and ``S0iso(n)`` are kept per quadrature point
  (numpy arrays, in-plane 2x2), updated after each converged increment from
  ``fem.Expression(S0iso(u)).eval(cells)``. k_i = 0 (the library's materials): no volumetric
  memory. The tangent is ufl.derivative of the residual: the consistent tangent.
* Contact: node-to-plane penalty on fingersim's contact candidates (the outer-surface nodes
  whose y DOF is free): a node i with penetration ``p_i = (Y_i - h0) + (u_yi - d) > 0`` gets the
  force ``-k p_i`` in y (the residual ``+k p_i``, the tangent ``+k`` on its diagonal), added to
  the assembled PETSc vector / matrix. As ``k -> inf`` this is fingersim's exact nodal
  constraint ``y_i = h0 + d`` on its active set, so the two discrete problems coincide up to
  ``O(p) = O(lambda / k)``. ``k = penalty_factor * E0 * t`` [N/m] (E0: instantaneous Young's
  modulus; ``E0 t`` is the order of a nodal stiffness in 2D). RF2 = sum_i k p_i.
* Plate displacement-controlled: ``d(t)`` from the piecewise-linear table.
* Newton: ``dolfinx.nls.petsc.NewtonSolver``, ``convergence_criterion = "residual"``,
  ``atol = tolerance`` [N] on the 2-norm of the residual (>= fingersim's max-norm test with
  the same number, so at least as strict), ``rtol`` off, ``max_it``; linear solves direct LU
  (MUMPS where PETSc has it, else SuperLU_dist, else PETSc's LU), symbolic factorisation kept
  by PETSc across the solves (same nonzero pattern). Each increment starts from the previous
  state extrapolated at the last increment's rate within one segment of the plate table
  (fingersim's predictor; ``--predictor none`` starts from the previous state).

Outputs (JSON)
--------------
``t``, ``plate_U2``, ``RF2`` [N], ``max_penetration`` [m], ``n_contact``, ``contact_half_width``
[m], ``newton_iterations`` (per increment), ``sensors``: name -> ``U2`` [m], ``LE22`` [-] (LE =
ln V from the quadrature-point F of the cells around the node, extrapolated linearly per cell
to the node and averaged over the cells: fingersim's nodal output), ``wall_time`` [s] (the time
loop only: Newton, history updates, output), ``compile_time`` [s] (form and expression JIT, or
cache load), ``setup_time`` (mesh, spaces, BCs), ``import_time``, solver details, and, if the
problem asks for it, ``f_int_check`` (the internal force at given displacements, for the
constitutive cross-check).
"""
from __future__ import annotations

import argparse
import json
import logging
import math
import os
import sys
import time

T_START = time.perf_counter()

import numpy as np  # noqa: E402
import ufl  # noqa: E402
from mpi4py import MPI  # noqa: E402
from petsc4py import PETSc  # noqa: E402

import basix  # noqa: E402
import dolfinx  # noqa: E402
import dolfinx.fem.petsc  # noqa: E402
import dolfinx.jit  # noqa: E402
import dolfinx.io.gmshio  # noqa: E402
import dolfinx.nls.petsc  # noqa: E402
from dolfinx import fem  # noqa: E402

IMPORT_TIME = time.perf_counter() - T_START

SQRT_EPS = 1e-20  # [-] regularisation under the root of the in-plane eigenvalues of C
QUAD_DEGREE = 2


def prony_weights(x: float):
    """(E, a, b) of fingersim's linear-in-time recursion for x = dt/tau (the same series below 1e-2)."""
    if x < 1e-2:
        e = math.exp(-x)
        x2 = x * x
        a = x * (0.5 - x / 6.0 + x2 / 24.0 - x2 * x / 120.0 + x2 * x2 / 720.0 - x2 * x2 * x / 5040.0)
        b = x * (0.5 - x / 3.0 + x2 / 8.0 - x2 * x / 30.0 + x2 * x2 / 144.0 - x2 * x2 * x / 840.0)
        return e, a, b
    e = math.exp(-x)
    f = -math.expm1(-x) / x
    return e, 1.0 - f, f - e


def log_strain_22(F: np.ndarray) -> np.ndarray:
    """LE22 of ln V, V^2 = F F^T, for in-plane F (..., 2, 2): fingersim's closed form."""
    f00, f01, f10, f11 = F[..., 0, 0], F[..., 0, 1], F[..., 1, 0], F[..., 1, 1]
    a11 = f00 * f00 + f01 * f01
    a22 = f10 * f10 + f11 * f11
    a12 = f00 * f10 + f01 * f11
    jac = f00 * f11 - f01 * f10
    rr = np.hypot(0.5 * (a11 - a22), a12)
    b1 = 0.5 * (a11 + a22) + rr
    b2 = jac * jac / b1
    th = 0.5 * np.arctan2(2.0 * a12, a11 - a22)
    co, si = np.cos(th), np.sin(th)
    return 0.5 * np.log(b1) * si * si + 0.5 * np.log(b2) * co * co


def lu_solver_type() -> str:
    for name in ("mumps", "superlu_dist"):
        if PETSc.Sys.hasExternalPackage(name):
            return name
    return "petsc"


class Peer:
    """The dolfinx model of one problem file."""

    def __init__(self, P: dict, penalty_factor: float | None = None, cache_dir: str | None = None,
                 cflags: str | None = None):
        t0 = time.perf_counter()
        self.P = P
        comm = MPI.COMM_SELF
        nodes = np.asarray(P["nodes"], dtype=np.float64)
        elements = np.asarray(P["elements"], dtype=np.int64)
        perm = dolfinx.io.gmshio.cell_perm_array(dolfinx.mesh.CellType.triangle, 6)
        domain = ufl.Mesh(ufl.VectorElement("Lagrange", ufl.triangle, 2))
        self.mesh = mesh = dolfinx.mesh.create_mesh(comm, elements[:, perm], nodes, domain)
        self.V = V = fem.VectorFunctionSpace(mesh, ("Lagrange", 2))
        n_cells = mesh.topology.index_map(2).size_local
        self.n_cells = n_cells
        # fingersim node -> dolfinx (blocked) dof, through the geometry numbering
        gdofs = mesh.geometry.dofmap.array.reshape(n_cells, 6)
        vdofs = V.dofmap.list.array.reshape(n_cells, 6)
        inp = np.asarray(mesh.geometry.input_global_indices, dtype=np.int64)
        node_dof = np.full(len(nodes), -1, dtype=np.int64)
        node_dof[inp[gdofs.ravel()]] = vdofs.ravel()
        if np.any(node_dof < 0):
            raise RuntimeError("a fingersim node has no dolfinx dof")
        xdof = V.tabulate_dof_coordinates()[:, :2]
        err = float(np.abs(xdof[node_dof] - nodes).max())
        if err > 1e-12:
            raise RuntimeError(f"node map: dof coordinates differ from the nodes by {err:.3g} m")
        self.node_dof = node_dof
        self.node_map_error = err
        self._gdofs = gdofs  # (cells, 6) geometry nodes, for the sensors' cells
        self._input_index = inp  # geometry node -> fingersim node

        # boundary conditions: fingersim's fixed DOFs (2 node + component)
        fixed = np.asarray(P["fixed"], dtype=np.int64)
        fx_nodes, comp = fixed // 2, fixed % 2
        both = np.intersect1d(fx_nodes[comp == 0], fx_nodes[comp == 1])
        only_x = np.setdiff1d(fx_nodes[comp == 0], both)
        only_y = np.setdiff1d(fx_nodes[comp == 1], both)
        zero2 = np.zeros(2, dtype=PETSc.ScalarType)
        bcs = [fem.dirichletbc(zero2, node_dof[both].astype(np.int32), V)]
        for c, ns in ((0, only_x), (1, only_y)):
            if len(ns):
                bcs.append(fem.dirichletbc(PETSc.ScalarType(0.0), (2 * node_dof[ns] + c).astype(np.int32), V.sub(c)))
        self.bcs = bcs
        self.fixed_unrolled = np.concatenate([2 * node_dof[fx_nodes] + comp])

        # contact candidates
        self.surface = np.asarray(P["surface"], dtype=np.int64)
        self.sy = 2 * node_dof[self.surface] + 1  # unrolled dof of u_y
        self.sx = 2 * node_dof[self.surface]
        self.h0 = float(P["h0"])
        self.Ygap = nodes[self.surface, 1] - self.h0  # (Y_i - h0) <= 0
        self.Xs = nodes[self.surface, 0]
        self.thickness = float(P["thickness"])

        # material
        self.mu = [float(x) for x in P["mu"]]
        self.alpha = [float(x) for x in P["alpha"]]
        self.D1 = float(P["D1"])
        self.g = [float(x) for x in np.atleast_1d(P["g"])]
        self.tau = [float(x) for x in np.atleast_1d(P["tau"])]
        self.viscous = bool(int(P["viscous"])) and len(self.g) > 0
        mu0 = sum(self.mu)
        K0 = 2.0 / self.D1
        E0 = 9.0 * K0 * mu0 / (3.0 * K0 + mu0)
        pf = float(P["penalty_factor"]) if penalty_factor is None else float(penalty_factor)
        self.penalty_factor = pf
        self.k_pen = pf * E0 * self.thickness  # [N/m]
        self.setup_time = time.perf_counter() - t0

        t1 = time.perf_counter()
        self._forms(cache_dir, cflags)
        self.compile_time = time.perf_counter() - t1

    # ---- UFL -----------------------------------------------------------------------------------
    def _stresses(self, u):
        """(F2, S0iso, S0vol) as UFL in-plane 2x2 tensors for the displacement u."""
        d = 2
        I2 = ufl.Identity(d)
        F2 = ufl.variable(I2 + ufl.grad(u))
        C = ufl.variable(F2.T * F2)
        c11, c22 = C[0, 0], C[1, 1]
        c12 = 0.5 * (C[0, 1] + C[1, 0])
        detC = c11 * c22 - c12 * c12
        J = ufl.sqrt(detC)
        m = 0.5 * (c11 + c22)
        r = ufl.sqrt(0.25 * (c11 - c22) ** 2 + c12 * c12 + SQRT_EPS)
        ca, cb = m + r, m - r  # in-plane eigenvalues of C; C33 = 1
        W = 0
        for mu_i, a_i in zip(self.mu, self.alpha):
            jm = J ** (-a_i / 3.0)
            W += 2.0 * mu_i / a_i ** 2 * (jm * (ca ** (0.5 * a_i) + cb ** (0.5 * a_i) + 1.0) - 3.0)
        Uvol = (J - 1.0) ** 2 / self.D1
        S_iso = 2.0 * ufl.diff(W, C)
        S_vol = 2.0 * ufl.diff(Uvol, C)
        return F2, S_iso, S_vol

    def _forms(self, cache_dir, cflags):
        mesh, V = self.mesh, self.V
        jit = {"cache_dir": cache_dir} if cache_dir else {}
        if cflags:
            jit["cffi_extra_compile_args"] = cflags.split()
        self.jit = jit
        self.u = u = fem.Function(V, name="u")
        v = ufl.TestFunction(V)
        md = {"quadrature_degree": QUAD_DEGREE, "quadrature_scheme": "default"}
        dx = ufl.Measure("dx", domain=mesh, metadata=md)
        Qe = ufl.TensorElement("Quadrature", mesh.ufl_cell(), degree=QUAD_DEGREE, quad_scheme="default")
        self.W = W = fem.FunctionSpace(mesh, Qe)
        self.H = fem.Function(W, name="H")  # sum_i (E_i Q_i(n) + g_i b_i S0iso(n))
        self.w_iso = fem.Constant(mesh, PETSc.ScalarType(1.0))
        F2, S_iso, S_vol = self._stresses(u)
        S = S_vol + self.w_iso * S_iso - self.H
        self.residual = self.thickness * ufl.inner(F2 * S, ufl.grad(v)) * dx
        self.problem = ContactProblem(self, self.residual, u, self.bcs, jit)
        pts, wts = basix.make_quadrature(basix.CellType.triangle, QUAD_DEGREE)
        self.qpoints = np.asarray(pts)
        self.nq = len(pts)
        self.expr_S0iso = fem.Expression(S_iso, self.qpoints, jit_params=jit)
        self.expr_gradu = fem.Expression(ufl.grad(u), self.qpoints, jit_params=jit)
        # the layout of the quadrature space: dof of (cell, point)
        self.W_dofs = W.dofmap.list.array.reshape(self.n_cells, self.nq)
        self.cells = np.arange(self.n_cells, dtype=np.int32)
        # check the Quadrature element's points are the Expression's points: int x H_00 = int x^2
        xq = fem.Expression(ufl.SpatialCoordinate(mesh)[0] * ufl.Identity(2), self.qpoints, jit_params=jit)
        self._set_H(xq.eval(self.cells).reshape(self.n_cells, self.nq, 2, 2))
        X = ufl.SpatialCoordinate(mesh)
        a1 = fem.assemble_scalar(fem.form(X[0] * self.H[0, 0] * dx, jit_params=jit))
        a2 = fem.assemble_scalar(fem.form(X[0] ** 2 * dx, jit_params=jit))
        self.quadrature_check = abs(a1 - a2) / abs(a2)
        if self.quadrature_check > 1e-12:
            raise RuntimeError(f"quadrature element points differ from the Expression's ({self.quadrature_check:.3g})")
        self._set_H(np.zeros((self.n_cells, self.nq, 2, 2)))
        self.area = fem.assemble_scalar(fem.form(fem.Constant(mesh, PETSc.ScalarType(1.0)) * dx, jit_params=jit))  # [m^2], checks the P2 cells
        self.solver = dolfinx.nls.petsc.NewtonSolver(MPI.COMM_SELF, self.problem)

    def _set_H(self, H: np.ndarray):
        arr = self.H.x.array.reshape(-1, 4)
        arr[self.W_dofs.ravel()] = H.reshape(-1, 4)
        self.H.x.scatter_forward()

    def S0iso_at_points(self) -> np.ndarray:
        return self.expr_S0iso.eval(self.cells).reshape(self.n_cells, self.nq, 2, 2)

    # ---- contact -------------------------------------------------------------------------------
    def penetration(self, uy: np.ndarray) -> np.ndarray:
        return self.Ygap + (uy - self.d)

    # ---- output --------------------------------------------------------------------------------
    def sensor_cells(self, node: int):
        """(cells, local node index in each) of the cells holding fingersim node ``node``."""
        g = int(np.flatnonzero(self._input_index == node)[0])
        cells, local = np.nonzero(self._gdofs == g)
        return cells.astype(np.int32), local

    def sensor_LE22(self, cells, local) -> float:
        Fg = self.expr_gradu.eval(cells).reshape(len(cells), self.nq, 2, 2) + np.eye(2)
        le = log_strain_22(Fg)  # (nc, nq)
        # linear field through the point values in the dolfinx reference cell, at the node
        P = np.column_stack([np.ones(self.nq), self.qpoints])
        ref_nodes = np.array([[0, 0], [1, 0], [0, 1], [0.5, 0.5], [0, 0.5], [0.5, 0]], dtype=float)
        Nn = np.column_stack([np.ones(6), ref_nodes])
        ext = Nn @ np.linalg.inv(P)  # (6, nq)
        return float(np.mean([ext[loc] @ le[c] for c, loc in enumerate(local)]))


class ContactProblem(dolfinx.fem.petsc.NonlinearProblem):
    """The residual and tangent of fingersim's problem, plus the nodal penalty of the plate."""

    def __init__(self, peer: Peer, F, u, bcs, jit):
        super().__init__(F, u, bcs=bcs, jit_params=jit)
        self.peer = peer
        self._diag = None
        self.F_time = 0.0  # [s] residual assembly (with the penalty)
        self.J_time = 0.0  # [s] tangent assembly (with the penalty)

    def F(self, x, b):
        t0 = time.perf_counter()
        super().F(x, b)
        p = self.peer
        xa = x.getArray(readonly=True)
        pen = p.penetration(xa[p.sy])
        on = pen > 0.0
        if on.any():
            ba = b.getArray()
            ba[p.sy[on]] += p.k_pen * pen[on]
        self.F_time += time.perf_counter() - t0

    def J(self, x, A):
        t0 = time.perf_counter()
        super().J(x, A)
        p = self.peer
        xa = x.getArray(readonly=True)
        pen = p.penetration(xa[p.sy])
        on = pen > 0.0
        if on.any():
            if self._diag is None:
                self._diag = A.createVecLeft()
            self._diag.set(0.0)
            da = self._diag.getArray()
            da[p.sy[on]] = p.k_pen
            A.setDiagonal(self._diag, addv=PETSc.InsertMode.ADD_VALUES)
        self.J_time += time.perf_counter() - t0


def plate_target(P, t: float) -> float:
    return float(np.interp(t, np.asarray(P["amp_time"], float), np.asarray(P["amp_value"], float)))


def segment(P, t: float) -> int:
    return int(np.searchsorted(np.asarray(P["amp_time"], float), t * (1 - 1e-12) - 1e-15, side="left"))


def run(P: dict, penalty_factor=None, predictor: str = "rate", cache_dir=None, cflags=None) -> dict:
    peer = Peer(P, penalty_factor=penalty_factor, cache_dir=cache_dir, cflags=cflags)
    out = {
        "dolfinx_version": dolfinx.__version__, "petsc_version": ".".join(map(str, PETSc.Sys.getVersion())),
        "n_dof": int(2 * len(P["nodes"])), "n_cells": int(peer.n_cells), "import_time": IMPORT_TIME,
        "setup_time": peer.setup_time, "compile_time": peer.compile_time,
        "node_map_error": peer.node_map_error, "quadrature_check": peer.quadrature_check, "area": peer.area,
        "penalty_factor": peer.penalty_factor, "penalty": peer.k_pen, "predictor": predictor,
        "viscous": peer.viscous, "omp_num_threads": os.environ.get("OMP_NUM_THREADS"),
        "jit_cflags": cflags or " ".join(dolfinx.jit.get_parameters()["cffi_extra_compile_args"]),
    }
    solver = peer.solver
    solver.convergence_criterion = "residual"
    solver.atol = float(P["tolerance"])
    solver.rtol = 1e-300
    solver.max_it = int(P["max_iterations"])
    solver.error_on_nonconvergence = False
    solver.report = False
    ksp = solver.krylov_solver
    ksp.setType("preonly")
    pc = ksp.getPC()
    pc.setType("lu")
    lu = lu_solver_type()
    if lu != "petsc":
        pc.setFactorSolverType(lu)
    out["linear_solver"] = f"PETSc preonly + LU ({lu})"

    if "check_u" in P:
        # the internal force at given displacements (fingersim's numbering): the form alone, no contact
        fchk = []
        for k, uu in enumerate(np.asarray(P["check_u"])):
            peer.w_iso.value = float(np.asarray(P["check_w_iso"])[k])
            arr = peer.u.x.array
            arr[2 * peer.node_dof] = uu[0::2]
            arr[2 * peer.node_dof + 1] = uu[1::2]
            peer.u.x.scatter_forward()
            b = dolfinx.fem.petsc.assemble_vector(fem.form(peer.residual, jit_params=peer.jit))
            b.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
            ba = b.getArray()
            f = np.empty(len(uu))
            f[0::2] = ba[2 * peer.node_dof]
            f[1::2] = ba[2 * peer.node_dof + 1]
            fchk.append(f.tolist())
        out["f_int_check"] = fchk
        peer.u.x.array[:] = 0.0
        peer.w_iso.value = 1.0

    times = np.asarray(P["increment_times"], dtype=float)
    names = [str(s) for s in np.atleast_1d(P["sensor_names"])]
    snodes = [int(s) for s in np.atleast_1d(P["sensor_nodes"])]
    scells = [peer.sensor_cells(n) for n in snodes]
    sdof = [2 * int(peer.node_dof[n]) + 1 for n in snodes]
    n_terms = len(peer.g) if peer.viscous else 0
    Q = np.zeros((n_terms, peer.n_cells, peer.nq, 2, 2))
    S0_old = np.zeros((peer.n_cells, peer.nq, 2, 2))
    rec = {k: [] for k in ("t", "plate_U2", "RF2", "max_penetration", "n_contact", "contact_half_width",
                           "newton_iterations", "converged")}
    sens = {n: {"U2": [], "LE22": []} for n in names}
    u = peer.u
    u_prev = None
    dt_prev = None
    failures = []

    def record(t, its, conv):
        xa = u.x.array
        pen = peer.penetration(xa[peer.sy])
        on = pen > 0.0
        rec["t"].append(float(t))
        rec["plate_U2"].append(float(peer.d))
        rec["RF2"].append(float(peer.k_pen * pen[on].sum()))
        rec["max_penetration"].append(float(pen.max(initial=0.0)) if on.any() else 0.0)
        rec["n_contact"].append(int(on.sum()))
        rec["contact_half_width"].append(float((peer.Xs[on] + xa[peer.sx[on]]).max()) if on.any() else 0.0)
        rec["newton_iterations"].append(int(its))
        rec["converged"].append(bool(conv))
        for n, (cells, local), dof in zip(names, scells, sdof):
            sens[n]["U2"].append(float(xa[dof]))
            sens[n]["LE22"].append(peer.sensor_LE22(cells, local))

    peer.d = plate_target(P, 0.0)
    clock = {"newton": 0.0, "history": 0.0, "output": 0.0}
    t_loop = time.perf_counter()
    record(times[0], 0, True)
    for k in range(1, len(times)):
        t_old, t_new = float(times[k - 1]), float(times[k])
        dt = t_new - t_old
        # the viscous split for this increment: S = S0vol + w S0iso - H
        if n_terms:
            w = 1.0
            H = np.zeros_like(S0_old)
            weights = []
            for i in range(n_terms):
                e, a, b = prony_weights(dt / peer.tau[i])
                weights.append((e, a, b))
                w -= peer.g[i] * a
                H += e * Q[i] + peer.g[i] * b * S0_old
            peer.w_iso.value = w
            peer._set_H(H)
        peer.d = plate_target(P, t_new)
        u_n = u.x.array.copy()
        if predictor == "rate" and u_prev is not None and segment(P, t_new) == segment(P, t_old):
            u.x.array[:] = u_n + (dt / dt_prev) * (u_n - u_prev)
            u.x.scatter_forward()
        c0 = time.perf_counter()
        its, conv = solver.solve(u)
        c1 = time.perf_counter()
        clock["newton"] += c1 - c0
        if not conv:
            failures.append({"t": t_new, "iterations": int(its)})
        if n_terms:
            S0_new = peer.S0iso_at_points()
            for i, (e, a, b) in enumerate(weights):
                Q[i] = e * Q[i] + peer.g[i] * (a * S0_new + b * S0_old)
            S0_old = S0_new
        u_prev, dt_prev = u_n, dt
        c2 = time.perf_counter()
        clock["history"] += c2 - c1
        record(t_new, its, conv)
        clock["output"] += time.perf_counter() - c2
    out["wall_time"] = time.perf_counter() - t_loop
    pb = peer.problem
    out["time_split"] = {"residual_assembly": pb.F_time, "tangent_assembly": pb.J_time,
                         "linear_solves": clock["newton"] - pb.F_time - pb.J_time,
                         "history_update": clock["history"], "output": clock["output"]}
    out["increments"] = len(times) - 1
    out["newton_iterations_total"] = int(sum(rec["newton_iterations"]))
    out["failures"] = failures
    out.update(rec)
    out["sensors"] = sens
    return out


def load_problem(path: str) -> dict:
    with np.load(path, allow_pickle=False) as z:
        return {k: z[k] for k in z.files}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("problem")
    ap.add_argument("out")
    ap.add_argument("--penalty-factor", type=float, default=None, help="override the problem's penalty factor")
    ap.add_argument("--predictor", choices=["rate", "none"], default="rate")
    ap.add_argument("--cache-dir", default=None, help="FFCx/CFFI JIT cache directory (a fresh one = cold compile)")
    ap.add_argument("--cflags", default=None, help="C flags of the JIT (default dolfinx's: -O2 -g0)")
    args = ap.parse_args(argv)
    logging.getLogger().setLevel(logging.WARNING)  # no CFFI build chatter
    P = load_problem(args.problem)
    out = run(P, penalty_factor=args.penalty_factor, predictor=args.predictor, cache_dir=args.cache_dir,
              cflags=args.cflags)
    with open(args.out, "w") as fh:
        json.dump(out, fh)
    print(f"dolfinx peer: {out['n_dof']} DOF, {out['increments']} increments, "
          f"{out['newton_iterations_total']} Newton iterations, wall {out['wall_time']:.2f} s, "
          f"compile {out['compile_time']:.2f} s, failures {len(out['failures'])}")
    return 0 if not out["failures"] else 3


if __name__ == "__main__":
    sys.exit(main())

"""FE assembly: consistent tangent, frame indifference, symmetry, CSR pattern, reduction, solvers."""
from __future__ import annotations

import numpy as np
import pytest

from fingersim.engine.fe import assembly as asm
from fingersim.engine.fe.assembly import Assembler
from fingersim.engine.fe.sparse import FreeDofSystem, LinearSolver, available_backends, csr_pattern
from fingersim.errors import CaseError
from fingersim.materials import Ogden, Prony
from fingersim.model.fe.mesh import Mesh
from fingersim.model.fe.geometry import rectangle_mesh as rect_mesh  # noqa: E402

MPa = 1e6
OGDEN = Ogden.from_poisson((0.60 * MPa, 0.08 * MPa), (1.6, 4.5), 0.475)
PRONY = Prony(base=OGDEN, g=(0.20, 0.12, 0.05), tau=(0.5, 5.0, 50.0), moduli="instantaneous")
KINDS = ("CPE8", "CPE6")
FORMS = ("standard", "fbar", "fbar_inplane")
# (formulation, j0) variants checked for the tangent
VARIANTS = [("standard", None), ("fbar", "average"), ("fbar", "linear"), ("fbar", "centroid"),
            ("fbar_inplane", "average"), ("fbar_inplane", "linear")]
T = 0.01  # out-of-plane thickness [m]




def deformed(mesh, scale=0.04, seed=1):
    """A smooth, non-homogeneous displacement (strains of order ``scale``) plus noise [m]."""
    X = mesh.nodes / mesh.nodes.max()
    rng = np.random.default_rng(seed)
    u = np.empty((mesh.n_node, 2))
    u[:, 0] = scale * (0.5 * X[:, 0] + 0.8 * X[:, 1] ** 2 - 0.3 * X[:, 0] * X[:, 1])
    u[:, 1] = scale * (-0.9 * X[:, 1] + 0.4 * np.sin(3 * X[:, 0]))
    u += rng.normal(0, 0.1 * scale, u.shape)
    return (u * mesh.nodes.max()).ravel()


def history(a: Assembler, seed=2):
    """A non-zero viscous history (ne, nq, 2n+2, 4) [Pa]."""
    st = a.new_state()
    if a.viscous:
        st[:] = np.random.default_rng(seed).normal(0, 0.05 * MPa, st.shape)
    return st


def fd_tangent(a, u, dt, so, h=1e-9):
    K = np.empty((a.n_dof, a.n_dof))
    for j in range(a.n_dof):
        up, um = u.copy(), u.copy()
        up[j] += h
        um[j] -= h
        fp = a.assemble(up, dt=dt, state_old=so, state_new=a.new_state() if a.viscous else None,
                        tangent=False).f_int.copy()
        fm = a.assemble(um, dt=dt, state_old=so, state_new=a.new_state() if a.viscous else None,
                        tangent=False).f_int.copy()
        K[:, j] = (fp - fm) / (2 * h)
    return K


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("material", [OGDEN, PRONY], ids=["ogden", "prony"])
@pytest.mark.parametrize("form, j0", VARIANTS)
def test_tangent_matches_central_differences(kind, material, form, j0):
    mesh = rect_mesh(kind, 2, 2, distort=0.25)
    a = Assembler(mesh, material, thickness=T, formulation=form, j0=j0)
    u = deformed(mesh)
    so = history(a)
    sn = a.new_state()
    res = a.assemble(u, dt=0.3, state_old=so, state_new=sn if a.viscous else None)
    assert res.ok
    K = a.matrix(res.data.copy()).toarray()
    Kfd = fd_tangent(a, u, 0.3, so)
    err = np.abs(K - Kfd).max() / np.abs(K).max()
    assert err < 1e-6, f"tangent error {err:.2e}"
    if form == "standard" or (kind == "CPE6" and j0 == "linear"):  # 3-point projection = identity
        assert np.abs(K - K.T).max() <= 1e-12 * np.abs(K).max()
    else:
        assert np.abs(K - K.T).max() > 1e-4 * np.abs(K).max()  # F-bar: genuinely non-symmetric


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("form", FORMS)
def test_rigid_rotation_gives_zero_internal_force(kind, form):
    mesh = rect_mesh(kind, 3, 2, distort=0.25)
    for material in (OGDEN, PRONY):
        a = Assembler(mesh, material, thickness=T, formulation=form)
        th = 0.7
        R = np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]])
        X = mesh.nodes
        u = (X @ R.T - X + np.array([1e-3, -2e-3])).ravel()
        so = a.new_state()
        res = a.assemble(u, dt=0.1, state_old=so, state_new=a.new_state() if a.viscous else None)
        assert res.ok
        # scale: the force a 1 % strain would give
        scale = OGDEN.mu0 * 0.01 * T * 1e-3
        assert np.abs(res.f_int).max() < 1e-9 * scale


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("form", FORMS)
def test_superposed_rotation_rotates_the_internal_force(kind, form):
    mesh = rect_mesh(kind, 2, 2, distort=0.25)
    a = Assembler(mesh, PRONY, thickness=T, formulation=form)
    u = deformed(mesh)
    so = history(a)
    f1 = a.assemble(u, dt=0.2, state_old=so, state_new=a.new_state()).f_int.copy()
    th = -1.1
    R = np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]])
    x = mesh.nodes + u.reshape(-1, 2)
    u2 = (x @ R.T - mesh.nodes).ravel()
    f2 = a.assemble(u2, dt=0.2, state_old=so, state_new=a.new_state()).f_int
    np.testing.assert_allclose(f2.reshape(-1, 2), f1.reshape(-1, 2) @ R.T, atol=1e-10 * np.abs(f1).max())


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("form", ("standard", "fbar"))
def test_csr_assembly_equals_dense_assembly(kind, form):
    mesh = rect_mesh(kind, 3, 2, distort=0.2)
    a = Assembler(mesh, OGDEN, thickness=T, formulation=form)
    u = deformed(mesh)
    res = a.assemble(u)
    K = a.matrix(res.data).toarray()
    # dense: each element's matrix from the element kernel, added by DOF numbers (no CSR)
    et = a.element
    nen, nq, nd = et.nen, et.nq, 2 * et.nen
    scratch = (np.empty((nen, 2)), np.empty((nq, 2, 2)), np.empty(nq), np.empty(nq), np.zeros((nq, nen, 2)),
               np.zeros((3, 3)),
               np.empty(4), np.empty(4), np.empty(4), np.empty((4, 4)), np.empty((3, nd)), np.empty((3, nd)))
    fe, ke = np.empty(nd), np.empty((nd, nd))
    dense = np.zeros((a.n_dof, a.n_dof))
    fd = np.zeros(a.n_dof)
    st = a.new_state()
    for e in range(mesh.n_elem):
        code, _ = asm._element(e, a.conn, a.dNdX, a.wdet, a.dNdX0, a.proj, u, T, a.form, a.j0mode, False,
                               a.props, a.terms, np.zeros((0, 3)),
                               st, st, True, *scratch, fe, ke, a.status)
        assert code == 0
        dofs = np.column_stack([2 * mesh.elements[e], 2 * mesh.elements[e] + 1]).ravel()
        dense[np.ix_(dofs, dofs)] += ke
        fd[dofs] += fe
    np.testing.assert_allclose(K, dense, rtol=0, atol=1e-12 * np.abs(dense).max())
    np.testing.assert_allclose(res.f_int, fd, rtol=0, atol=1e-12 * np.abs(fd).max())


@pytest.mark.parametrize("kind", KINDS)
def test_pattern_structure(kind):
    mesh = rect_mesh(kind, 3, 2)
    p = csr_pattern(mesh)
    n = mesh.n_dof
    # brute force: DOFs couple iff their nodes share an element
    coupled = np.zeros((n, n), dtype=bool)
    for el in mesh.elements:
        dofs = np.column_stack([2 * el, 2 * el + 1]).ravel()
        coupled[np.ix_(dofs, dofs)] = True
    S = np.zeros((n, n), dtype=bool)
    rows = np.repeat(np.arange(n), np.diff(p.indptr))
    S[rows, p.indices] = True
    np.testing.assert_array_equal(S, coupled)
    assert p.nnz == coupled.sum()                       # no duplicates
    for r in range(n):                                  # sorted columns
        assert np.all(np.diff(p.indices[p.indptr[r]:p.indptr[r + 1]]) > 0)
    np.testing.assert_array_equal(rows[p.diagonal], np.arange(n))
    np.testing.assert_array_equal(p.indices[p.diagonal], np.arange(n))
    # scatter map: entry (r, s) of element e lands at (dof_r, dof_s)
    for e, el in enumerate(mesh.elements):
        dofs = np.column_stack([2 * el, 2 * el + 1]).ravel()
        np.testing.assert_array_equal(rows[p.scatter[e]], np.repeat(dofs[:, None], len(dofs), 1))
        np.testing.assert_array_equal(p.indices[p.scatter[e]], np.repeat(dofs[None, :], len(dofs), 0))


def test_free_dof_system_blocks():
    mesh = rect_mesh("CPE8", 3, 2, distort=0.2)
    a = Assembler(mesh, OGDEN, thickness=T, formulation="fbar")
    res = a.assemble(deformed(mesh))
    K = a.matrix(res.data).toarray()
    fixed = np.array([0, 1, 7, 7, 20, 33])
    fs = FreeDofSystem(a.pattern, fixed)
    free = np.setdiff1d(np.arange(a.n_dof), fixed)
    np.testing.assert_array_equal(fs.free, free)
    np.testing.assert_array_equal(fs.K_ff(res.data).toarray(), K[np.ix_(free, free)])
    xc = np.arange(len(fs.fixed), dtype=float)
    np.testing.assert_allclose(fs.K_fc_dot(res.data, xc), K[np.ix_(free, fs.fixed)] @ xc, rtol=1e-13)
    with pytest.raises(CaseError):
        FreeDofSystem(a.pattern, [a.n_dof])


@pytest.mark.parametrize("backend", available_backends())
def test_linear_solver_reuses_the_analysis(backend):
    mesh = rect_mesh("CPE8", 4, 3, distort=0.2)
    a = Assembler(mesh, OGDEN, thickness=T, formulation="fbar")
    fs = FreeDofSystem(a.pattern, np.arange(2 * 5))
    s = LinearSolver(backend)
    rng = np.random.default_rng(0)
    for k in range(3):
        u = deformed(mesh, seed=k)
        Kff = fs.K_ff(a.assemble(u).data)
        b = rng.normal(size=fs.n_free)
        s.factor(Kff)
        x = s.solve(b)
        np.testing.assert_allclose(Kff @ x, b, atol=1e-9 * np.abs(b).max())
    assert s.n_factorizations == 3 and s.n_analyses == 1


@pytest.mark.parametrize("backend", available_backends())
def test_linear_solver_refuses_a_singular_matrix(backend):
    """A DOF with no stiffness (its row and column zero) makes the tangent
    singular: a RuntimeError, never a quiet answer (PARDISO would perturb the pivot; fingersim
    reports any perturbed pivot as singular)."""
    mesh = rect_mesh("CPE8", 3, 2)
    a = Assembler(mesh, OGDEN, thickness=T, formulation="standard")
    fs = FreeDofSystem(a.pattern, np.arange(2 * 3))
    K = fs.K_ff(a.assemble(np.zeros(a.n_dof)).data).tocsr()
    s = LinearSolver(backend)
    s.factor(K)  # regular
    k = K.shape[0] // 2
    K = K.tolil()
    K[k, :] = 0.0
    K[:, k] = 0.0
    K = K.tocsr()
    with pytest.raises(RuntimeError):
        s.factor(K)


def test_linear_solver_unknown_backend():
    with pytest.raises(CaseError):
        LinearSolver("superlu_dist")
    assert LinearSolver("pardiso", fallback=True).backend in ("pardiso", "splu")


@pytest.mark.parametrize("kind", KINDS)
def test_standard_internal_force_is_the_energy_gradient(kind):
    mesh = rect_mesh(kind, 2, 2, distort=0.25)
    a = Assembler(mesh, OGDEN, thickness=T, formulation="standard")
    u = deformed(mesh)
    f = a.assemble(u, tangent=False).f_int.copy()
    h = 1e-9
    g = np.array([(a.strain_energy(u + h * e) - a.strain_energy(u - h * e)) / (2 * h) for e in np.eye(a.n_dof)])
    np.testing.assert_allclose(g, f, atol=1e-6 * np.abs(f).max())
    assert a.strain_energy(np.zeros(a.n_dof)) == 0.0


@pytest.mark.parametrize("form", FORMS)
def test_inverted_element_is_reported(form):
    mesh = rect_mesh("CPE8", 3, 2)
    a = Assembler(mesh, OGDEN, thickness=T, formulation=form)
    u = np.zeros(a.n_dof)
    e = mesh.n_elem - 1
    el = mesh.elements[e]
    # fold the element's top-right corner (a node of no other element) past its opposite corner
    u[2 * el[2]:2 * el[2] + 2] = -1.6 * (mesh.nodes[el[2]] - mesh.nodes[el[0]])
    res = a.assemble(u)
    assert not res.ok and res.n_bad == 1
    assert res.worst_element == e
    assert np.any(res.status[e] == asm.BAD_JACOBIAN)


@pytest.mark.parametrize("kind", KINDS)
def test_parallel_kernel_and_element_subsets_equal_serial(kind):
    mesh = rect_mesh(kind, 3, 3, distort=0.2)
    u = deformed(mesh)
    ref = Assembler(mesh, PRONY, thickness=T, formulation="fbar")
    so = history(ref)
    sn_ref = ref.new_state()
    r0 = ref.assemble(u, dt=0.1, state_old=so, state_new=sn_ref)
    par = Assembler(mesh, PRONY, thickness=T, formulation="fbar", parallel=True, pattern=ref.pattern)
    sn = par.new_state()
    r1 = par.assemble(u, dt=0.1, state_old=so, state_new=sn)
    np.testing.assert_allclose(r1.f_int, r0.f_int, rtol=0, atol=1e-13 * np.abs(r0.f_int).max())
    np.testing.assert_allclose(r1.data, r0.data, rtol=0, atol=1e-13 * np.abs(r0.data).max())
    np.testing.assert_array_equal(sn, sn_ref)
    # two materials' assemblers on one pattern, accumulated, equal the whole
    half = np.arange(mesh.n_elem) % 2 == 0
    a1 = Assembler(mesh, PRONY, thickness=T, formulation="fbar", elements=np.flatnonzero(half), pattern=ref.pattern)
    a2 = Assembler(mesh, PRONY, thickness=T, formulation="fbar", elements=np.flatnonzero(~half), pattern=ref.pattern)
    f = np.zeros(ref.n_dof)
    data = ref.pattern.new_data()
    sn2 = ref.new_state()
    a1.assemble(u, dt=0.1, state_old=so, state_new=sn2, f=f, data=data, accumulate=True)
    a2.assemble(u, dt=0.1, state_old=so, state_new=sn2, f=f, data=data, accumulate=True)
    np.testing.assert_allclose(f, r0.f_int, atol=1e-13 * np.abs(r0.f_int).max())
    np.testing.assert_allclose(data, r0.data, atol=1e-13 * np.abs(r0.data).max())


@pytest.mark.parametrize("j0", ["linear", "centroid", "average"])
def test_a_shared_reference_gives_the_same_assembly_and_output(j0):
    """An assembler built on another's reference data (gradients, J0 tables, pattern) is the
    same assembler: identical force, tangent, stress output; a foreign reference is refused."""
    mesh = rect_mesh("CPE8", 3, 2, distort=0.2)
    u = deformed(mesh)
    own = Assembler(mesh, PRONY, thickness=T, formulation="fbar", j0=j0)
    shared = Assembler(mesh, PRONY, thickness=T, formulation="fbar", j0=j0, reference=own.reference)
    assert shared.dNdX is own.dNdX and shared.pattern is own.pattern
    so = history(own)
    r0 = own.assemble(u, dt=0.1, state_old=so, state_new=own.new_state())
    f0, k0 = r0.f_int.copy(), r0.data.copy()
    r1 = shared.assemble(u, dt=0.1, state_old=so, state_new=shared.new_state())
    np.testing.assert_array_equal(r1.f_int, f0)
    np.testing.assert_array_equal(r1.data, k0)
    for a, b in zip(own.output(u, dt=0.1, state_old=so), shared.output(u, dt=0.1, state_old=so)):
        np.testing.assert_array_equal(a, b)
    with pytest.raises(ValueError):
        Assembler(mesh, PRONY, thickness=T, formulation="standard", reference=own.reference)
    with pytest.raises(ValueError):
        Assembler(rect_mesh("CPE8", 3, 2), PRONY, thickness=T, formulation="fbar", j0=j0, reference=own.reference)
    with pytest.raises(ValueError):
        Assembler(mesh, PRONY, thickness=T, formulation="fbar", j0=j0, reference=own.reference,
                  pattern=Assembler(mesh, PRONY, thickness=T).pattern)


def test_homogeneous_output_le_and_cauchy():
    mesh = rect_mesh("CPE8", 2, 2, distort=0.25)
    a = Assembler(mesh, OGDEN, thickness=T, formulation="fbar")
    th = 0.4
    R = np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]])
    U = np.array([[1.10, 0.05], [0.05, 0.85]])
    F = R @ U
    u = (mesh.nodes @ F.T - mesh.nodes).ravel()
    le, s = a.output(u)
    B = F @ F.T
    w, v = np.linalg.eigh(B)
    lnV = v @ np.diag(0.5 * np.log(w)) @ v.T
    np.testing.assert_allclose(le[..., 0], lnV[0, 0], atol=1e-12)
    np.testing.assert_allclose(le[..., 1], lnV[1, 1], atol=1e-12)
    np.testing.assert_allclose(le[..., 2], 2 * lnV[0, 1], atol=1e-12)   # engineering shear
    np.testing.assert_array_equal(le[..., 3], 0.0)
    F3 = np.eye(3)
    F3[:2, :2] = F
    si, sv, _, _ = OGDEN.pk2(F3)
    S = si + sv
    Sm = np.array([[S[0], S[2]], [S[2], S[1]]])
    sig = F @ Sm @ F.T / np.linalg.det(F)
    np.testing.assert_allclose(s[..., 0], sig[0, 0], rtol=1e-10)
    np.testing.assert_allclose(s[..., 1], sig[1, 1], rtol=1e-10)
    np.testing.assert_allclose(s[..., 2], sig[0, 1], rtol=1e-10)
    np.testing.assert_allclose(s[..., 3], S[3] / np.linalg.det(F), rtol=1e-10)


def test_validation():
    mesh = rect_mesh("CPE6", 1, 1)
    with pytest.raises(CaseError):
        Assembler(mesh, OGDEN, thickness=0.0)
    with pytest.raises(CaseError):
        Assembler(mesh, OGDEN, thickness=T, formulation="bbar")
    with pytest.raises(CaseError):
        Assembler(mesh, "ogden", thickness=T)
    a = Assembler(mesh, PRONY, thickness=T)
    st = a.new_state()
    with pytest.raises(ValueError):
        a.assemble(np.zeros(a.n_dof), state_old=st, state_new=st)
    with pytest.raises(ValueError):
        a.assemble(np.zeros(a.n_dof), state_old=st)
    with pytest.raises(ValueError):
        a.strain_energy(np.zeros(a.n_dof))


class _Region:
    def __init__(self, material, elements):
        self.material, self.elements = material, np.asarray(elements, dtype=np.int64)


@pytest.mark.parametrize("parallel", [False, True])
def test_a_composite_of_one_is_the_single_assembler_bit_for_bit(parallel):
    mesh = rect_mesh("CPE8", 3, 3, distort=0.2)
    u = deformed(mesh)
    ref = Assembler(mesh, PRONY, thickness=T, formulation="fbar", parallel=parallel)
    one = asm.CompositeAssembler(mesh, [_Region(PRONY, np.arange(mesh.n_elem))], thickness=T, formulation="fbar",
                                 parallel=parallel)
    assert len(one.parts) == 1 and one.parts[0].elements.size == mesh.n_elem and one.viscous
    so = history(ref)
    sn0, sn1 = ref.new_state(), one.new_state()
    assert sn1.shape == sn0.shape
    r0 = ref.assemble(u, dt=0.1, state_old=so, state_new=sn0)
    r1 = one.assemble(u, dt=0.1, state_old=so, state_new=sn1)
    assert np.array_equal(r0.f_int, r1.f_int) and np.array_equal(r0.data, r1.data) and np.array_equal(sn0, sn1)
    for x, y in zip(ref.output(u, dt=0.1, state_old=so), one.output(u, dt=0.1, state_old=so)):
        assert np.array_equal(x, y)


@pytest.mark.parametrize("kind", KINDS)
def test_a_composite_sums_its_materials_on_one_pattern(kind):
    mesh = rect_mesh(kind, 3, 3, distort=0.2)
    u = deformed(mesh)
    half = np.arange(mesh.n_elem) % 2 == 0
    # the same law on two halves: the whole, to round-off (only the order of the sums differs)
    ref = Assembler(mesh, PRONY, thickness=T, formulation="fbar")
    so = history(ref)
    two = asm.CompositeAssembler(mesh, [_Region(PRONY, np.flatnonzero(half)), _Region(PRONY, np.flatnonzero(~half))],
                                 thickness=T, formulation="fbar")
    assert len(two.parts) == 2 and two.parts[1].reference is two.parts[0].reference
    r0 = ref.assemble(u, dt=0.1, state_old=so, state_new=ref.new_state())
    sn = two.new_state()
    r2 = two.assemble(u, dt=0.1, state_old=so, state_new=sn)
    np.testing.assert_allclose(r2.f_int, r0.f_int, rtol=0, atol=1e-14 * np.abs(r0.f_int).max())
    np.testing.assert_allclose(r2.data, r0.data, rtol=0, atol=1e-14 * np.abs(r0.data).max())
    assert r2.ok and r2.n_bad == 0
    le0, s0 = ref.output(u, dt=0.1, state_old=so)
    le2, s2 = two.output(u, dt=0.1, state_old=so)
    assert np.array_equal(le0, le2) and np.array_equal(s0, s2)
    # an elastic and a viscoelastic law: each part is its own assembler's, the history is the Prony's
    mixed = asm.CompositeAssembler(mesh, [_Region(OGDEN, np.flatnonzero(half)), _Region(PRONY, np.flatnonzero(~half))],
                                   thickness=T, formulation="fbar")
    e_part = Assembler(mesh, OGDEN, thickness=T, formulation="fbar", elements=np.flatnonzero(half))
    v_part = Assembler(mesh, PRONY, thickness=T, formulation="fbar", elements=np.flatnonzero(~half))
    sn = mixed.new_state()
    assert sn.shape == so.shape
    rm = mixed.assemble(u, dt=0.1, state_old=so, state_new=sn)
    sn_v = v_part.new_state()
    expect_f = e_part.assemble(u).f_int + v_part.assemble(u, dt=0.1, state_old=so, state_new=sn_v).f_int
    np.testing.assert_allclose(rm.f_int, expect_f, rtol=0, atol=1e-14 * np.abs(expect_f).max())
    assert np.array_equal(sn[~half], sn_v[~half]) and not sn[half].any()  # elastic rows untouched
    # a subset keeps each part's share of it
    sub = asm.CompositeAssembler(mesh, [_Region(OGDEN, np.flatnonzero(half)), _Region(PRONY, np.flatnonzero(~half))],
                                 thickness=T, formulation="fbar", elements=[0, 2], reference=mixed.reference)
    assert len(sub.parts) == 1 and not sub.viscous and np.array_equal(sub.elements, [0, 2])

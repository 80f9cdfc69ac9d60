"""hbr.linalg: sparse Cholesky with nested-dissection ordering, residual check, refactorisation.

Matrices: the synthetic SPD 27-point 3-DOF grid matrix of the core (the sparsity of a hex8 mesh,
cond ~ h^-6 like a stiffness matrix). Oracles: the residual ||A x - b|| / ||b||, scipy's spsolve.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla

import hbr
from hbr import _core, linalg


def grid(nx: int, ny: int, nz: int, seed: int = 0, shift: float = 0.0):
    indptr, indices, data, xyz = _core.grid_test_problem(nx, ny, nz, seed, shift)
    n = 3 * nx * ny * nz
    return sp.csc_matrix((data, indices, indptr), shape=(n, n)), xyz


def rel_res(A, x, b) -> float:
    return float(np.linalg.norm(A @ x - b) / np.linalg.norm(b))


@pytest.fixture(scope="module")
def large():
    # 36 x 24 x 16 nodes, 41 472 DOFs: a 3D case with large supernodes (the parallel path splits them).
    return grid(36, 24, 16, seed=3)


def test_residual_sequential_and_parallel_large_3d(large):
    A, xyz = large
    assert A.shape[0] == 41472
    b = np.random.default_rng(11).standard_normal((A.shape[0], 2))
    xs = []
    for parallel in (False, True):
        f = linalg.cholesky(A, node_xyz=xyz, parallel=parallel)
        assert f.symbolic.parallel is parallel
        # Two independent numeric codes: faer's sequential one, hbr's subtree-parallel one.
        assert f.numeric_path == ("tree-parallel" if parallel else "faer-sequential")
        assert f.residual <= 1e-12  # the self-check of the core
        x = f.solve(b)
        for k in range(b.shape[1]):
            assert rel_res(A, x[:, k], b[:, k]) <= 1e-10
        xs.append(x)
    assert np.linalg.norm(xs[0] - xs[1]) <= 1e-9 * np.linalg.norm(xs[0])


def test_nd_fill_below_amd_and_perm_keeps_node_dofs(large):
    A, xyz = large
    s_nd = linalg.analyse(A, ordering="nd", node_xyz=xyz)
    s_amd = linalg.analyse(A, ordering="amd")
    assert s_nd.nnz_l < 0.8 * s_amd.nnz_l
    perm = s_nd.perm
    assert np.array_equal(np.sort(perm), np.arange(A.shape[0]))
    # DOFs 3i, 3i+1, 3i+2 of node i are consecutive in the new order.
    assert np.all(perm[0::3] // 3 == perm[1::3] // 3) and np.all(perm[1::3] // 3 == perm[2::3] // 3)
    assert s_nd.memory_bytes >= 8 * s_nd.len_val >= 8 * s_nd.nnz_l


def test_matches_spsolve_on_small_case():
    A, xyz = grid(7, 5, 4, seed=1)
    b = np.random.default_rng(2).standard_normal(A.shape[0])
    x_ref = spla.spsolve(A, b)
    for ordering in ("nd", "amd", "natural", np.random.default_rng(3).permutation(A.shape[0])):
        f = linalg.cholesky(A, ordering=ordering, node_xyz=xyz, parallel=False)
        x = f.solve(b)
        assert np.linalg.norm(x - x_ref) <= 1e-9 * np.linalg.norm(x_ref)


def test_refactor_with_new_shift_reuses_symbolic():
    A, xyz = grid(12, 9, 7, seed=4)
    I = sp.identity(A.shape[0], format="csc")
    f = linalg.cholesky(A, node_xyz=xyz)
    sym = f.symbolic
    sym_id, perm = sym.id, sym.perm.copy()
    assert sym.n_factorizations == 1
    for shift in (0.5, 2.0):
        A2 = A + shift * I  # same pattern: the diagonal is stored
        f.refactor(A2)
        assert f.symbolic is sym and sym.id == sym_id and np.array_equal(sym.perm, perm)
        b = np.random.default_rng(5).standard_normal(A.shape[0])
        assert rel_res(A2, f.solve(b), b) <= 1e-10
        assert rel_res(A, f.solve(b), b) > 1e-3  # it really solves the new matrix
    assert sym.n_factorizations == 3
    # A second factor sharing the analysis.
    g = linalg.cholesky(A, symbolic=sym)
    assert g.symbolic.id == sym_id and sym.n_factorizations == 4
    # A fresh analysis is a different object.
    assert linalg.analyse(A, node_xyz=xyz).id != sym_id


def test_not_positive_definite_raises_factorization_error():
    A, xyz = grid(6, 5, 4, seed=5, shift=-3.0)  # indefinite
    for parallel in (False, True):
        with pytest.raises(hbr.FactorizationError, match="not positive definite"):
            linalg.cholesky(A, node_xyz=xyz, parallel=parallel)
    # A singular matrix (a free constant mode) fails too, by pivot or by the residual check.
    n = 50
    L = sp.diags([-np.ones(n - 1), np.r_[1.0, 2 * np.ones(n - 2), 1.0], -np.ones(n - 1)], [-1, 0, 1])
    with pytest.raises(hbr.FactorizationError):
        linalg.cholesky(L.tocsc(), ordering="natural")
    # A failed refactor leaves the factor unusable, not silently stale.
    A, xyz = grid(6, 5, 4, seed=5)
    f = linalg.cholesky(A, node_xyz=xyz)
    with pytest.raises(hbr.FactorizationError):
        f.refactor(A - 3.0 * sp.identity(A.shape[0], format="csc"))
    with pytest.raises(hbr.FactorizationError, match="not usable"):
        f.solve(np.ones(A.shape[0]))


def test_memory_refusal_names_the_numbers():
    A, xyz = grid(10, 8, 6, seed=6)
    need = linalg.analyse(A, node_xyz=xyz).memory_bytes
    with pytest.raises(MemoryError) as exc:
        linalg.cholesky(A, node_xyz=xyz, memory_limit=need // 3)
    msg = str(exc.value)
    assert "nnz(L) =" in msg and f"{need} bytes" in msg and f"{need // 3} bytes" in msg
    linalg.cholesky(A, node_xyz=xyz, memory_limit=need)


def test_bad_input_raises_value_error():
    A, xyz = grid(4, 3, 3, seed=7)
    n = A.shape[0]
    with pytest.raises(ValueError, match="scipy.sparse"):
        linalg.cholesky(A.toarray())
    with pytest.raises(ValueError, match="square"):
        linalg.cholesky(sp.csc_matrix(np.ones((3, 4))))
    asym = A.tolil()
    asym[0, 1] += 1.0
    with pytest.raises(ValueError, match="symmetric"):
        linalg.cholesky(asym.tocsc())
    bad = A.copy()
    bad.data[5] = np.nan
    with pytest.raises(ValueError, match="non-finite"):
        linalg.cholesky(bad)
    with pytest.raises(ValueError, match="real"):
        linalg.cholesky(A.astype(complex))
    with pytest.raises(ValueError, match="node_xyz"):
        linalg.cholesky(A, ordering="nd")
    with pytest.raises(ValueError, match="ordering"):
        linalg.cholesky(A, ordering="metis")
    with pytest.raises(ValueError, match="permutation"):
        linalg.cholesky(A, ordering=np.zeros(n, dtype=int))
    with pytest.raises(ValueError, match="dof_node"):
        linalg.cholesky(A, node_xyz=xyz, dof_node=np.zeros(n - 1, dtype=int))
    with pytest.raises(ValueError, match="memory_limit"):
        linalg.cholesky(A, memory_limit=-1)
    f = linalg.cholesky(A, node_xyz=xyz)
    with pytest.raises(ValueError, match="shape"):
        f.solve(np.ones(n + 1))
    with pytest.raises(ValueError, match="non-finite"):
        f.solve(np.full(n, np.inf))
    # A new pattern is not a refactorisation.
    other = A + sp.csc_matrix(([1.0, 1.0], ([0, n - 1], [n - 1, 0])), shape=(n, n))
    with pytest.raises(ValueError, match="pattern"):
        f.refactor(other)


def test_a_canonical_input_is_used_unchanged_and_any_other_is_canonicalised():
    A, xyz = grid(6, 5, 4, seed=2)
    b = np.random.default_rng(5).standard_normal(A.shape[0])
    arrays = [a.copy() for a in (A.indptr, A.indices, A.data)]
    x = linalg.cholesky(A, node_xyz=xyz).solve(b)
    # Nothing of the user's matrix is written to (it is read where it is).
    for kept, now in zip(arrays, (A.indptr, A.indices, A.data), strict=True):
        np.testing.assert_array_equal(kept, now)
    # The same matrix as shuffled COO triplets with every value split in two, as CSR, and as CSC with
    # each column's entries reversed: converted into a copy, summed and sorted, the same solution to
    # round-off (the split values sum in another order).
    C = A.tocoo()
    order = np.random.default_rng(1).permutation(C.nnz)
    rows, cols, vals = C.row[order], C.col[order], C.data[order]
    D = sp.coo_matrix(
        (np.concatenate([0.25 * vals, 0.75 * vals]), (np.tile(rows, 2), np.tile(cols, 2))), shape=A.shape
    )
    R = A.copy()
    for j in range(A.shape[1]):
        s, e = A.indptr[j], A.indptr[j + 1]
        R.indices[s:e], R.data[s:e] = A.indices[s:e][::-1], A.data[s:e][::-1]
    R.has_sorted_indices = False
    assert not R.has_canonical_format
    for M in (D, D.tocsr(), R):
        y = linalg.cholesky(M, node_xyz=xyz).solve(b)
        np.testing.assert_allclose(y, x, rtol=1e-9, atol=1e-12 * np.abs(x).max())
    assert rel_res(A, x, b) < 1e-10


def test_the_core_reads_int32_and_int64_indices_alike_and_refuses_negative_ones():
    A, xyz = grid(5, 4, 3, seed=4)
    n = A.shape[0]
    assert A.indices.dtype == np.int32  # scipy's own below 2**31 entries: passed as it is
    sym = linalg.analyse(A, node_xyz=xyz)
    perm = sym.perm
    b = np.random.default_rng(2).standard_normal(n)
    solutions = []
    for dtype in (np.int32, np.int64):
        ip, ix = A.indptr.astype(dtype), A.indices.astype(dtype)
        s = _core.analyse(ip, ix, n, "custom", perm.astype(dtype))
        f = _core.factorize(s, ip, ix, A.data)
        assert s.nnz_l == sym.nnz_l and f.residual < 1e-12
        solutions.append(f.solve_vec(b))
    # The same factor bit for bit, whatever the index type.
    np.testing.assert_array_equal(solutions[0], solutions[1])
    # Non-contiguous index arrays (a strided view) are read as well.
    ix2 = np.repeat(A.indices.astype(np.int64), 2)[::2]
    assert not ix2.flags.c_contiguous
    f = _core.factorize(sym._core, A.indptr, ix2, A.data)
    np.testing.assert_array_equal(f.solve_vec(b), solutions[0])
    # A negative index is refused with its array, position and value named.
    bad = A.indices.copy()
    bad[7] = -3
    with pytest.raises(ValueError, match=r"indices.*entry 7 is -3; indices must be non-negative"):
        _core.factorize(sym._core, A.indptr, bad, A.data)
    with pytest.raises(ValueError, match=r"indices.*entry 7 is -3"):
        _core.analyse(A.indptr, bad, n, "amd")

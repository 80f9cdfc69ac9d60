//! Tests of the ordering + Cholesky pipeline on synthetic 27-point 3-DOF grid matrices.

use faer::sparse::SparseColMat;
use faer::{Mat, Par};

use crate::error::HbrError;
use crate::sparse::cholesky::SparseCholesky;
use crate::sparse::grid::{grid_problem, random_vec, GridProblem};
use crate::sparse::ordering::{check_permutation, Ordering};

#[test]
fn residual_sequential_and_parallel_on_3d_grid_agree() {
    // 24 x 16 x 12 nodes, 13 824 DOFs: large enough for big supernodes and faer's parallel kernels.
    let p = grid_problem(24, 16, 12, 7, 0.0);
    let ord = p.nested_dissection();
    let n = p.a.nrows();
    let b = random_vec(n, 42);
    let mut sols = Vec::new();
    for (par, tree) in [
        (Par::Seq, true),
        (Par::rayon(2), true),
        (Par::rayon(2), false),
    ] {
        let mut chol = SparseCholesky::new(par);
        chol.tree_parallel = tree;
        let f = chol.factor(p.a.as_ref(), &ord).unwrap();
        let expected = match (par, tree) {
            (Par::Seq, _) => "faer-sequential",
            (_, true) => "tree-parallel",
            _ => "faer-parallel",
        };
        assert_eq!(f.numeric_path(), expected);
        assert!(f.symbolic().supernodal());
        assert!(
            f.residual() <= 1e-12,
            "self-check residual {:e}",
            f.residual()
        );
        let mut x = b.clone();
        f.solve_in_place(&mut x).unwrap();
        let res = p.relative_residual(&x, &b);
        // The matrix has cond ~1e7: the residual of a backward-stable solve is still ~1e-15.
        assert!(res <= 1e-10, "{par:?}: relative residual {res:e}");
        sols.push(x);
    }
    // The tree-parallel solve splits below the top separator; its arithmetic is thread-independent.
    let mut f = SparseCholesky::sequential()
        .factor(p.a.as_ref(), &ord)
        .unwrap();
    assert!(
        f.symbolic().solve_tasks() >= 2,
        "{} tasks",
        f.symbolic().solve_tasks()
    );
    let mut x_seq = b.clone();
    f.solve_in_place(&mut x_seq).unwrap();
    f.set_par(Par::rayon(2));
    let mut x_par = b.clone();
    f.solve_in_place(&mut x_par).unwrap();
    assert_eq!(x_seq, x_par);
    let norm: f64 = sols[0].iter().map(|a| a * a).sum::<f64>().sqrt();
    for other in &sols[1..] {
        let diff: f64 = sols[0]
            .iter()
            .zip(other)
            .map(|(a, b)| (a - b).powi(2))
            .sum::<f64>()
            .sqrt();
        assert!(
            diff / norm <= 1e-9,
            "sequential vs parallel solutions differ by {:e}",
            diff / norm
        );
    }
}

#[test]
fn solution_matches_dense_cholesky_on_small_grid() {
    let p = grid_problem(5, 4, 3, 3, 0.0);
    let n = p.a.nrows();
    let b = random_vec(n, 5);
    let mut dense = nalgebra::DMatrix::<f64>::zeros(n, n);
    let a = p.a.as_ref();
    for j in 0..n {
        for (&i, &v) in a
            .symbolic()
            .row_idx_of_col_raw(j)
            .iter()
            .zip(a.val_of_col(j))
        {
            dense[(i, j)] = v;
        }
    }
    let x_ref = dense
        .cholesky()
        .expect("SPD")
        .solve(&nalgebra::DVector::from_vec(b.clone()));
    for ord in [p.nested_dissection(), Ordering::Amd, Ordering::Natural] {
        let f = SparseCholesky::sequential()
            .factor(p.a.as_ref(), &ord)
            .unwrap();
        let mut x = b.clone();
        f.solve_in_place(&mut x).unwrap();
        let err: f64 = x
            .iter()
            .zip(x_ref.iter())
            .map(|(a, b)| (a - b).powi(2))
            .sum::<f64>()
            .sqrt();
        assert!(
            err / x_ref.norm() <= 1e-10,
            "{}: error vs dense {:e}",
            ord.name(),
            err / x_ref.norm()
        );
    }
}

#[test]
fn solve_many_equals_single_solves() {
    let p = grid_problem(8, 6, 5, 11, 0.0);
    let n = p.a.nrows();
    let f = SparseCholesky::parallel()
        .factor(p.a.as_ref(), &p.nested_dissection())
        .unwrap();
    let k = 4;
    let mut m = Mat::<f64>::zeros(n, k);
    let cols: Vec<Vec<f64>> = (0..k).map(|c| random_vec(n, 100 + c as u64)).collect();
    for (c, col) in cols.iter().enumerate() {
        for i in 0..n {
            m[(i, c)] = col[i];
        }
    }
    f.solve_many(m.as_mut()).unwrap();
    for (c, col) in cols.iter().enumerate() {
        let mut x = col.clone();
        f.solve_in_place(&mut x).unwrap();
        for i in 0..n {
            assert!((x[i] - m[(i, c)]).abs() <= 1e-12 * (1.0 + x[i].abs()));
        }
    }
    assert!(f.solve_in_place(&mut vec![0.0; n + 1]).is_err());
}

#[test]
fn packed_solve_of_many_columns_equals_faer_and_is_thread_independent() {
    // Large enough for a tree split.
    let p = grid_problem(16, 12, 10, 5, 0.0);
    let n = p.a.nrows();
    let mut f = SparseCholesky::sequential()
        .factor(p.a.as_ref(), &p.nested_dissection())
        .unwrap();
    assert!(f.symbolic().solve_tasks() >= 2);
    // The packed layout keeps the supernodes' values on and below the diagonal: nnz(L) and the zeros
    // of faer's relaxed supernodes, fewer than faer's dense blocks.
    let (sym, plan) = (f.symbolic(), f.symbolic().plan.as_ref().unwrap());
    assert!(sym.nnz_l() <= plan.packed_len() && plan.packed_len() < sym.len_val());
    // Widths 2, 4 (3 padded), 8 (6 padded), then 32 and 16 (45: a full block and 13 padded).
    for k in [2, 3, 6, 45] {
        let b = Mat::<f64>::from_fn(n, k, |i, j| {
            ((i * 7 + j * 13) % 17) as f64 - 8.0 + 0.01 * j as f64
        });
        let solve = |f: &crate::sparse::Factor| {
            let mut x = b.clone();
            f.solve_many(x.as_mut()).unwrap();
            x
        };
        f.set_par(Par::Seq);
        let x_tree = solve(&f);
        let mut x_faer = b.clone();
        f.solve_with_faer(x_faer.as_mut());
        f.set_par(Par::rayon(2));
        assert_eq!(
            solve(&f),
            x_tree,
            "k = {k}: the solve depends on the threads"
        );
        // Against faer's own supernodal solve on the factor unpacked to its layout (other kernels,
        // other orders of summation): rounding only.
        let scale = x_faer.norm_max();
        let diff = (&x_tree - &x_faer).norm_max();
        assert!(diff <= 1e-13 * scale, "k = {k}: {diff:e} from faer's solve");
        // Each column is also what its own one-column solve gives, to rounding, and solves A x = b.
        for j in [0, k / 2, k - 1] {
            let bj: Vec<f64> = (0..n).map(|i| b[(i, j)]).collect();
            let mut x = bj.clone();
            f.solve_in_place(&mut x).unwrap();
            let col: Vec<f64> = (0..n).map(|i| x_tree[(i, j)]).collect();
            let err = x
                .iter()
                .zip(&col)
                .map(|(a, c)| (a - c).abs())
                .fold(0.0, f64::max);
            assert!(err <= 1e-13 * scale, "k = {k}, column {j}: {err:e}");
            assert!(p.relative_residual(&col, &bj) <= 1e-10);
        }
    }
}

#[test]
fn nd_ordering_is_a_permutation_and_beats_amd_fill() {
    let p = grid_problem(30, 20, 12, 1, 0.0);
    let n = p.a.nrows();
    let ord = p.nested_dissection();
    check_permutation(ord.perm().unwrap(), n).unwrap();
    let chol = SparseCholesky::sequential();
    let s_nd = chol.analyse(p.a.symbolic(), &ord).unwrap();
    let s_amd = chol.analyse(p.a.symbolic(), &Ordering::Amd).unwrap();
    assert_eq!(s_nd.perm(), ord.perm().unwrap());
    check_permutation(&s_amd.perm(), n).unwrap();
    let ratio = s_nd.nnz_l() as f64 / s_amd.nnz_l() as f64;
    println!(
        "30x20x12 grid, n = {n}: nnz(L) ND {} AMD {} ratio {ratio:.3}",
        s_nd.nnz_l(),
        s_amd.nnz_l()
    );
    assert!(
        ratio < 0.9,
        "ND fill {} not below AMD fill {}",
        s_nd.nnz_l(),
        s_amd.nnz_l()
    );
    assert!(s_nd.len_val() >= s_nd.nnz_l());
    assert!(s_nd.memory_bytes() >= 8 * s_nd.len_val());
}

#[test]
fn nnz_l_counts_diagonal_and_fill_exactly() {
    // Arrow matrix (dense last row/col): natural order fills nothing, reversed order fills everything.
    let n = 6;
    let mut trip = Vec::new();
    for i in 0..n {
        trip.push(faer::sparse::Triplet::new(i, i, 10.0));
        if i + 1 < n {
            trip.push(faer::sparse::Triplet::new(i, n - 1, 1.0));
            trip.push(faer::sparse::Triplet::new(n - 1, i, 1.0));
        }
    }
    let a = SparseColMat::<usize, f64>::try_new_from_triplets(n, n, &trip).unwrap();
    let chol = SparseCholesky::sequential();
    let s = chol.analyse(a.symbolic(), &Ordering::Natural).unwrap();
    assert_eq!(s.nnz_l(), n + (n - 1));
    let rev: Vec<usize> = (0..n).rev().collect();
    let s = chol.analyse(a.symbolic(), &Ordering::Custom(rev)).unwrap();
    assert_eq!(s.nnz_l(), n * (n + 1) / 2);
    let f = chol.factorize(&s, a.as_ref()).unwrap();
    assert!(f.residual() < 1e-14);
}

#[test]
fn refactor_with_new_shift_reuses_symbolic() {
    let p = grid_problem(12, 8, 6, 2, 0.0);
    let q = grid_problem(12, 8, 6, 2, 5.0); // K + shift·I on the same pattern
    let chol = SparseCholesky::parallel();
    let s = chol
        .analyse(p.a.symbolic(), &p.nested_dissection())
        .unwrap();
    let mut f = chol.factorize(&s, p.a.as_ref()).unwrap();
    assert_eq!(s.n_factorizations(), 1);
    f.refactor(q.a.as_ref()).unwrap();
    assert_eq!(s.n_factorizations(), 2);
    assert_eq!(f.symbolic().id(), s.id());
    assert!(std::sync::Arc::ptr_eq(f.symbolic(), &s));
    let b = random_vec(q.a.nrows(), 9);
    let mut x = b.clone();
    f.solve_in_place(&mut x).unwrap();
    assert!(q.relative_residual(&x, &b) < 1e-10);
    // The old matrix is not what it now solves.
    assert!(p.relative_residual(&x, &b) > 1e-3);
    // A second factor from the same symbolic part.
    let g = chol.factorize(&s, p.a.as_ref()).unwrap();
    assert_eq!(s.n_factorizations(), 3);
    assert!(g.residual() < 1e-10);
    // A different pattern is refused.
    let other = grid_problem(12, 8, 5, 2, 0.0);
    let err = chol.factorize(&s, other.a.as_ref()).unwrap_err();
    assert!(matches!(err, HbrError::InvalidParameter { .. }), "{err}");
}

#[test]
fn a_matrix_with_column_lengths_factors_as_its_compact_self() {
    // The same matrix stored with a gap after each column (faer's per-column lengths; the gaps hold
    // an out-of-pattern row and NaN, never read): its pattern is recognised as the analysed one and
    // its values give the compact matrix's factor bit for bit.
    use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};
    let p = grid_problem(10, 6, 5, 3, 0.0);
    let n = p.a.nrows();
    let (mut cp, mut nnz, mut ri, mut val) = (vec![0usize], vec![], vec![], vec![]);
    for j in 0..n {
        let rows = p.a.symbolic().row_idx_of_col_raw(j);
        ri.extend_from_slice(rows);
        val.extend_from_slice(p.a.val_of_col(j));
        nnz.push(rows.len());
        ri.push(0);
        val.push(f64::NAN);
        cp.push(ri.len());
    }
    let gappy = SparseColMatRef::new(
        SymbolicSparseColMatRef::new_checked(n, n, &cp, Some(&nnz), &ri),
        &val,
    );
    let chol = SparseCholesky::parallel();
    let s = chol
        .analyse(p.a.symbolic(), &p.nested_dissection())
        .unwrap();
    let f = chol.factorize(&s, p.a.as_ref()).unwrap();
    let g = chol.factorize(&s, gappy).unwrap();
    let b = random_vec(n, 4);
    let (mut x, mut y) = (b.clone(), b.clone());
    f.solve_in_place(&mut x).unwrap();
    g.solve_in_place(&mut y).unwrap();
    assert_eq!(x, y);
    assert!(p.relative_residual(&x, &b) < 1e-10);
}

#[test]
fn memory_refusal_before_numeric_work() {
    let p = grid_problem(16, 10, 8, 4, 0.0);
    let ord = p.nested_dissection();
    let s = SparseCholesky::sequential()
        .analyse(p.a.symbolic(), &ord)
        .unwrap();
    let need = s.memory_bytes();
    let small = SparseCholesky::sequential().with_memory_limit(need / 2);
    let err = small.analyse(p.a.symbolic(), &ord).unwrap_err();
    match &err {
        HbrError::Memory(msg) => {
            assert!(msg.contains(&format!("nnz(L) = {}", s.nnz_l())), "{msg}");
            assert!(msg.contains(&format!("{need} bytes")), "{msg}");
            assert!(msg.contains(&format!("{} bytes", need / 2)), "{msg}");
        }
        other => panic!("expected a memory error, got {other}"),
    }
    assert!(SparseCholesky::sequential()
        .with_memory_limit(need)
        .analyse(p.a.symbolic(), &ord)
        .is_ok());
    assert!(crate::memory::available_bytes().unwrap() > 0);
}

#[test]
fn indefinite_matrix_fails_loudly() {
    // A - 3·I with the smallest eigenvalues of A far below 3: indefinite.
    let p = grid_problem(6, 5, 4, 8, -3.0);
    for par in [Par::Seq, Par::rayon(2)] {
        let err = SparseCholesky::new(par)
            .factor(p.a.as_ref(), &p.nested_dissection())
            .unwrap_err();
        assert!(matches!(err, HbrError::Factorization(_)), "{err}");
        assert!(err.to_string().contains("not positive definite"), "{err}");
    }
}

#[test]
fn invalid_permutation_is_rejected() {
    let p = grid_problem(3, 3, 3, 8, 0.0);
    let n = p.a.nrows();
    let mut perm: Vec<usize> = (0..n).collect();
    perm[0] = 1;
    let err = SparseCholesky::sequential()
        .analyse(p.a.symbolic(), &Ordering::Custom(perm))
        .unwrap_err();
    assert!(matches!(err, HbrError::InvalidParameter { .. }));
}

/// Pattern of a structured hex20 mesh (corner + mid-edge nodes, 3 DOFs each), diagonally dominant
/// values (SPD), with the node coordinates.
fn hex20_problem(ex: usize, ey: usize, ez: usize) -> crate::sparse::grid::GridProblem {
    use std::collections::BTreeSet;
    let (nx, ny, nz) = (2 * ex + 1, 2 * ey + 1, 2 * ez + 1);
    let mut id = vec![usize::MAX; nx * ny * nz];
    let mut node_xyz = Vec::new();
    for k in 0..nz {
        for j in 0..ny {
            for i in 0..nx {
                if (i % 2) + (j % 2) + (k % 2) <= 1 {
                    id[i + nx * (j + ny * k)] = node_xyz.len();
                    node_xyz.push([0.5 * i as f64, 0.5 * j as f64, 0.5 * k as f64]);
                }
            }
        }
    }
    let mut pairs = BTreeSet::new();
    for c in 0..ez {
        for b in 0..ey {
            for a in 0..ex {
                let mut el = Vec::with_capacity(20);
                for k in 2 * c..=2 * c + 2 {
                    for j in 2 * b..=2 * b + 2 {
                        for i in 2 * a..=2 * a + 2 {
                            let nd = id[i + nx * (j + ny * k)];
                            if nd != usize::MAX {
                                el.push(nd);
                            }
                        }
                    }
                }
                assert_eq!(el.len(), 20);
                for &p in &el {
                    for &q in &el {
                        pairs.insert((q, p));
                    }
                }
            }
        }
    }
    let n_nodes = node_xyz.len();
    let mut deg = vec![0usize; n_nodes];
    for &(_, p) in &pairs {
        deg[p] += 1;
    }
    let mut trip = Vec::new();
    for &(q, p) in &pairs {
        for a in 0..3 {
            for b in 0..3 {
                let v = if p == q && a == b {
                    3.0 * deg[p] as f64
                } else {
                    -0.1
                };
                trip.push(faer::sparse::Triplet::new(3 * q + a, 3 * p + b, v));
            }
        }
    }
    let n = 3 * n_nodes;
    let a = SparseColMat::<usize, f64>::try_new_from_triplets(n, n, &trip).unwrap();
    GridProblem {
        a,
        node_xyz,
        dof_node: (0..n).map(|d| d / 3).collect(),
    }
}

#[test]
fn nd_on_hex20_pattern_beats_amd_and_factors() {
    let p = hex20_problem(16, 10, 6);
    let chol = SparseCholesky::sequential();
    let s_nd = chol
        .analyse(p.a.symbolic(), &p.nested_dissection())
        .unwrap();
    let s_amd = chol.analyse(p.a.symbolic(), &Ordering::Amd).unwrap();
    let ratio = s_nd.nnz_l() as f64 / s_amd.nnz_l() as f64;
    println!(
        "hex20 16x10x6, n = {}: nnz(L) ND {} AMD {} ratio {ratio:.3}",
        p.a.nrows(),
        s_nd.nnz_l(),
        s_amd.nnz_l()
    );
    assert!(ratio < 0.9, "ND {} vs AMD {}", s_nd.nnz_l(), s_amd.nnz_l());
    // Diagonally dominant with a positive diagonal: SPD.
    let f = SparseCholesky::parallel()
        .factorize(&s_nd, p.a.as_ref())
        .unwrap();
    assert!(f.residual() < 1e-12);
}

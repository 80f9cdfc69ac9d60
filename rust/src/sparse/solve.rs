//! Triangular solves `L Y = B`, `Lᵀ X = Y` on faer's supernodal factor, parallel over the subtrees of
//! the elimination tree, for one or several right-hand sides.
//!
//! A solve reads the factor twice and does two flops per value read and right-hand side: it is
//! memory-bound. faer's own solve parallelises inside each supernode's dense kernels, which does not
//! help a memory-bound operation. Here the supernodal elimination tree is split below its top chain
//! (the separator that nested dissection numbers last): the subtrees under it are independent, so each
//! is solved on its own thread (reading its own part of L, several cores' worth of bandwidth), and only
//! the top chain runs alone. The forward solve of a subtree accumulates its updates of the top rows in
//! a private buffer (summed afterwards); the backward solve of a subtree only reads the top rows.
//! Several right-hand sides are solved in one pass over L (the k values of a row stored together, so a
//! supernode's rows are one contiguous block): a coupled step's free response with the influence
//! columns of newly loaded nodes costs about one solve, not one per column.
//! The arithmetic does not depend on the thread count: sequential and parallel give identical bits.

use faer::linalg::matmul::matmul;
use faer::linalg::triangular_solve::{
    solve_lower_triangular_in_place, solve_upper_triangular_in_place,
};
use faer::prelude::{Reborrow, ReborrowMut};
use faer::sparse::linalg::cholesky::supernodal::SymbolicSupernodalCholesky;
use faer::{Accum, MatMut, MatRef, Par};
use rayon::prelude::*;

/// The split of the supernodes into independent subtrees and the top chain.
#[derive(Debug, Clone)]
pub struct SolvePlan {
    /// Subtrees: (first supernode, end supernode, first column, end column); they tile the columns
    /// `0..top_col` in order.
    tasks: Vec<[usize; 4]>,
    /// The top chain: supernodes `top_sn..n_supernodes`, columns `top_col..n`.
    top_sn: usize,
    top_col: usize,
}

impl SolvePlan {
    /// Subtrees: (first supernode, end supernode, first column, end column).
    pub(crate) fn tasks(&self) -> &[[usize; 4]] {
        &self.tasks
    }
    /// First column of the top chain.
    pub(crate) fn top_col(&self) -> usize {
        self.top_col
    }
    /// First supernode of the top chain.
    pub(crate) fn top_sn(&self) -> usize {
        self.top_sn
    }

    /// Number of independent subtrees (1: the solve is sequential whatever the parallelism).
    pub fn n_tasks(&self) -> usize {
        self.tasks.len()
    }

    pub(crate) fn new(sym: &SymbolicSupernodalCholesky<usize>) -> Self {
        let ns = sym.n_supernodes();
        let n = sym.nrows();
        let begin = sym.supernode_begin();
        let end = sym.supernode_end();
        let sequential = SolvePlan {
            tasks: vec![[0, ns, 0, n]],
            top_sn: ns,
            top_col: n,
        };
        if ns < 3 {
            return sequential;
        }
        let mut col_sn = vec![0usize; n];
        for s in 0..ns {
            col_sn[begin[s]..end[s]].fill(s);
        }
        let none = usize::MAX;
        let mut parent = vec![none; ns];
        let mut n_children = vec![0usize; ns];
        let mut first_child = vec![none; ns];
        for s in 0..ns {
            if let Some(&r) = sym.supernode(s).pattern().first() {
                let p = col_sn[r];
                parent[s] = p;
                n_children[p] += 1;
                first_child[p] = first_child[p].min(s);
            }
        }
        let roots: Vec<usize> = (0..ns).filter(|&s| parent[s] == none).collect();
        // Task roots: the trees of a forest, or the children of the first branching node of one tree.
        let mut is_top = vec![false; ns];
        let task_roots: Vec<usize> = if roots.len() > 1 {
            roots
        } else {
            let mut s = roots[0];
            is_top[s] = true;
            while n_children[s] == 1 {
                s = first_child[s];
                is_top[s] = true;
            }
            (0..ns).filter(|&c| parent[c] == s).collect()
        };
        if task_roots.len() < 2 {
            return sequential;
        }
        // Label every supernode with its task (parents have larger indices than children).
        let mut label = vec![none; ns];
        for (k, &r) in task_roots.iter().enumerate() {
            label[r] = k;
        }
        for s in (0..ns).rev() {
            if label[s] == none && !is_top[s] {
                let p = parent[s];
                if p == none || is_top[p] {
                    return sequential; // a tree the split did not reach: keep it simple
                }
                label[s] = label[p];
            }
        }
        // Each task must be a contiguous run of supernodes, the runs in order, then the top chain.
        let mut tasks: Vec<[usize; 4]> = Vec::new();
        let mut s = 0;
        while s < ns && !is_top[s] {
            let k = label[s];
            let s0 = s;
            while s < ns && !is_top[s] && label[s] == k {
                s += 1;
            }
            if tasks.iter().any(|t| label[t[0]] == k) {
                return sequential; // the task's supernodes are not contiguous
            }
            tasks.push([s0, s, begin[s0], end[s - 1]]);
        }
        if (s..ns).any(|t| !is_top[t]) {
            return sequential;
        }
        let top_col = if s < ns { begin[s] } else { n };
        SolvePlan {
            tasks,
            top_sn: s,
            top_col,
        }
    }

    /// Solve `L Lᵀ X = B` in place on the permuted right-hand sides `x`: `k` of them, stored row-major
    /// (`x[i * k + j]` is row `i` of right-hand side `j`).
    pub(crate) fn solve(
        &self,
        sym: &SymbolicSupernodalCholesky<usize>,
        values: &[f64],
        x: &mut [f64],
        k: usize,
        parallel: bool,
    ) {
        let n = sym.nrows();
        debug_assert_eq!(x.len(), n * k);
        let n_top = n - self.top_col;
        let (lower, top) = x.split_at_mut(self.top_col * k);
        // Disjoint row blocks of the tasks.
        let mut parts: Vec<(&[usize; 4], &mut [f64])> = Vec::with_capacity(self.tasks.len());
        let mut rest = lower;
        for t in &self.tasks {
            let (a, b) = rest.split_at_mut((t[3] - t[2]) * k);
            parts.push((t, a));
            rest = b;
        }
        let top_col = self.top_col;
        let forward = |(t, xs): &mut (&[usize; 4], &mut [f64])| -> Vec<f64> {
            let mut acc = vec![0.0; n_top * k];
            for s in t[0]..t[1] {
                Supernode::new(sym, values, s, k).forward(xs, t[2], &mut acc, top_col);
            }
            acc
        };
        let accs: Vec<Vec<f64>> = if parallel {
            parts.par_iter_mut().map(forward).collect()
        } else {
            parts.iter_mut().map(forward).collect()
        };
        for acc in &accs {
            for (xi, a) in top.iter_mut().zip(acc) {
                *xi -= a;
            }
        }
        let ns = sym.n_supernodes();
        let mut empty: [f64; 0] = [];
        for s in self.top_sn..ns {
            Supernode::new(sym, values, s, k).forward(top, top_col, &mut empty, n);
        }
        for s in (self.top_sn..ns).rev() {
            Supernode::new(sym, values, s, k).backward(top, top_col, &[], n);
        }
        let top: &[f64] = top;
        let backward = |(t, xs): &mut (&[usize; 4], &mut [f64])| {
            for s in (t[0]..t[1]).rev() {
                Supernode::new(sym, values, s, k).backward(xs, t[2], top, top_col);
            }
        };
        if parallel {
            parts.par_iter_mut().for_each(backward);
        } else {
            parts.iter_mut().for_each(backward);
        }
    }
}

/// `rows` rows of `k` right-hand sides stored row-major, as a matrix (one right-hand side: a column).
#[inline]
fn rows_of(x: &[f64], rows: usize, k: usize) -> MatRef<'_, f64> {
    if k == 1 {
        MatRef::from_column_major_slice(x, rows, 1)
    } else {
        MatRef::from_row_major_slice(x, rows, k)
    }
}

#[inline]
fn rows_of_mut(x: &mut [f64], rows: usize, k: usize) -> MatMut<'_, f64> {
    if k == 1 {
        MatMut::from_column_major_slice_mut(x, rows, 1)
    } else {
        MatMut::from_row_major_slice_mut(x, rows, k)
    }
}

/// Supernode `s` of the factor: its first column, its columns' count, the rows of its pattern below
/// them, and its values split into the dense diagonal block L_ss and the rows below it L_rs; `k`: the
/// number of right-hand sides the solve carries.
struct Supernode<'a> {
    c0: usize,
    ncols: usize,
    k: usize,
    pattern: &'a [usize],
    diag: MatRef<'a, f64>,
    below: MatRef<'a, f64>,
}

impl<'a> Supernode<'a> {
    #[inline]
    fn new(
        sym: &'a SymbolicSupernodalCholesky<usize>,
        values: &'a [f64],
        s: usize,
        k: usize,
    ) -> Self {
        let c0 = sym.supernode_begin()[s];
        let ncols = sym.supernode_end()[s] - c0;
        let pattern = sym.supernode(s).pattern();
        let cp = sym.col_ptr_for_val();
        let l = &values[cp[s]..cp[s + 1]];
        let ls = MatRef::from_column_major_slice(l, ncols + pattern.len(), ncols);
        let (diag, below) = ls.split_at_row(ncols);
        Supernode {
            c0,
            ncols,
            k,
            pattern,
            diag,
            below,
        }
    }

    /// The supernode's own rows of `xs` (whose first row is row `off`).
    #[inline]
    fn own_rows<'x>(&self, xs: &'x mut [f64], off: usize) -> MatMut<'x, f64> {
        let k = self.k;
        let rows = &mut xs[(self.c0 - off) * k..(self.c0 - off + self.ncols) * k];
        rows_of_mut(rows, self.ncols, k)
    }

    /// `y_s = L_ss⁻¹ x_s`, then `x_r -= L_rs y_s` for the rows `r` of the pattern: rows below `top_col`
    /// are in `xs` (offset `off`), rows from `top_col` on are accumulated into `acc`. Dense kernels:
    /// faer's (SIMD-dispatched), sequential.
    #[inline]
    fn forward(&self, xs: &mut [f64], off: usize, acc: &mut [f64], top_col: usize) {
        let (npat, k) = (self.pattern.len(), self.k);
        let mut t = vec![0.0; npat * k];
        {
            let mut y = self.own_rows(xs, off);
            solve_lower_triangular_in_place(self.diag, y.rb_mut(), Par::Seq);
            if npat > 0 {
                let tm = rows_of_mut(&mut t, npat, k);
                matmul(tm, Accum::Replace, self.below, y.rb(), 1.0, Par::Seq);
            }
        }
        for (&r, tv) in self.pattern.iter().zip(t.chunks_exact(k)) {
            if r < top_col {
                let d = &mut xs[(r - off) * k..][..k];
                d.iter_mut().zip(tv).for_each(|(d, v)| *d -= v);
            } else {
                let d = &mut acc[(r - top_col) * k..][..k];
                d.iter_mut().zip(tv).for_each(|(d, v)| *d += v);
            }
        }
    }

    /// `x_s = L_ssᵀ⁻¹ (x_s − L_rsᵀ x_r)`: rows below `top_col` read from `xs` (offset `off`), rows from
    /// `top_col` on from `top`.
    #[inline]
    fn backward(&self, xs: &mut [f64], off: usize, top: &[f64], top_col: usize) {
        let (npat, k) = (self.pattern.len(), self.k);
        let mut xp: Vec<f64> = Vec::with_capacity(npat * k);
        for &r in self.pattern {
            xp.extend_from_slice(if r < top_col {
                &xs[(r - off) * k..][..k]
            } else {
                &top[(r - top_col) * k..][..k]
            });
        }
        let mut y = self.own_rows(xs, off);
        if npat > 0 {
            matmul(
                y.rb_mut(),
                Accum::Add,
                self.below.transpose(),
                rows_of(&xp, npat, k),
                -1.0,
                Par::Seq,
            );
        }
        solve_upper_triangular_in_place(self.diag.transpose(), y, Par::Seq);
    }
}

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
//!
//! The solves read the factor in a layout of their own ([`SolvePlan::pack`], done once after each
//! factorisation): faer stores a supernode of w columns and r rows below them as one dense (w + r) × w
//! block, whose diagonal block's upper triangle holds zeros (13 % of the stored values on the test
//! grid of 112 716 DOFs), and the hardware reads those zeros even where a kernel skips them. Packed, a
//! supernode is its r × w block below the diagonal (column-major, for faer's matrix products) followed
//! by its lower triangle, column j from the diagonal down (for the triangular solves here).
//! The arithmetic does not depend on the thread count: sequential and parallel give identical bits.

use faer::linalg::matmul::matmul;
use faer::sparse::linalg::cholesky::supernodal::SymbolicSupernodalCholesky;
use faer::{Accum, MatMut, MatRef, Par};
use rayon::prelude::*;

/// Right-hand sides one solve carries in one pass over the factor (more go in blocks of this many).
pub(crate) const MAX_COLUMNS: usize = 32;

/// The split of the supernodes into independent subtrees and the top chain.
#[derive(Debug, Clone)]
pub struct SolvePlan {
    /// Subtrees: (first supernode, end supernode, first column, end column); they tile the columns
    /// `0..top_col` in order.
    tasks: Vec<[usize; 4]>,
    /// The top chain: supernodes `top_sn..n_supernodes`, columns `top_col..n`.
    top_sn: usize,
    top_col: usize,
    /// Start of each supernode's values in the packed layout (`n_supernodes + 1` entries).
    packed: Vec<usize>,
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
        let mut packed = Vec::with_capacity(sym.n_supernodes() + 1);
        packed.push(0);
        for s in 0..sym.n_supernodes() {
            let (w, r) = shape(sym, s);
            packed.push(packed[s] + w * r + w * (w + 1) / 2);
        }
        SolvePlan {
            packed,
            ..Self::split(sym)
        }
    }

    /// The packed values' count: nnz(L) and the zeros of faer's relaxed supernodes.
    #[cfg(test)]
    pub(crate) fn packed_len(&self) -> usize {
        *self.packed.last().expect("n_supernodes + 1 offsets")
    }

    /// Rewrite faer's supernodal values (as its numeric phase leaves them) in place into the packed
    /// layout of the solves. A supernode is copied out first: its packed values end no later than its
    /// faer values did, so writing them overwrites only supernodes already rewritten. Values past the
    /// packed length are left over (the next factorisation overwrites the whole buffer).
    pub(crate) fn pack(&self, sym: &SymbolicSupernodalCholesky<usize>, values: &mut [f64]) {
        let cp = sym.col_ptr_for_val();
        let mut block = Vec::new();
        for s in 0..sym.n_supernodes() {
            let (w, r) = shape(sym, s);
            let m = w + r;
            block.clear();
            block.extend_from_slice(&values[cp[s]..cp[s] + w * m]);
            let (below, tri) = values[self.packed[s]..self.packed[s + 1]].split_at_mut(w * r);
            let mut p = 0;
            for j in 0..w {
                below[j * r..(j + 1) * r].copy_from_slice(&block[j * m + w..(j + 1) * m]);
                tri[p..p + w - j].copy_from_slice(&block[j * m + j..j * m + w]);
                p += w - j;
            }
        }
    }

    /// faer's layout of packed values (zeros above the diagonal): the inverse of [`SolvePlan::pack`].
    #[cfg(test)]
    pub(crate) fn unpack(
        &self,
        sym: &SymbolicSupernodalCholesky<usize>,
        packed: &[f64],
    ) -> Vec<f64> {
        let cp = sym.col_ptr_for_val();
        let mut out = vec![0.0; sym.len_val()];
        for s in 0..sym.n_supernodes() {
            let (w, r) = shape(sym, s);
            let m = w + r;
            let (below, tri) = packed[self.packed[s]..self.packed[s + 1]].split_at(w * r);
            let mut p = 0;
            for j in 0..w {
                let col = &mut out[cp[s] + j * m..cp[s] + (j + 1) * m];
                col[w..].copy_from_slice(&below[j * r..(j + 1) * r]);
                col[j..w].copy_from_slice(&tri[p..p + w - j]);
                p += w - j;
            }
        }
        out
    }

    /// The split of the supernodes into tasks and the top chain (`packed` left empty).
    fn split(sym: &SymbolicSupernodalCholesky<usize>) -> Self {
        let ns = sym.n_supernodes();
        let n = sym.nrows();
        let begin = sym.supernode_begin();
        let end = sym.supernode_end();
        let sequential = SolvePlan {
            tasks: vec![[0, ns, 0, n]],
            top_sn: ns,
            top_col: n,
            packed: Vec::new(),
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
            packed: Vec::new(),
        }
    }

    /// Solve `L Lᵀ X = B` in place on the permuted right-hand sides `x`: `k` (1, 2, 4, ...,
    /// [`MAX_COLUMNS`]) of them, stored row-major (`x[i * k + j]` is row `i` of right-hand side `j`),
    /// with `values` packed by [`SolvePlan::pack`].
    pub(crate) fn solve(
        &self,
        sym: &SymbolicSupernodalCholesky<usize>,
        values: &[f64],
        x: &mut [f64],
        k: usize,
        parallel: bool,
    ) {
        let n = sym.nrows();
        assert!(k.is_power_of_two() && k <= MAX_COLUMNS && x.len() == n * k);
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
                Supernode::new(sym, values, &self.packed, s, k)
                    .forward(xs, t[2], &mut acc, top_col);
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
            Supernode::new(sym, values, &self.packed, s, k).forward(top, top_col, &mut empty, n);
        }
        for s in (self.top_sn..ns).rev() {
            Supernode::new(sym, values, &self.packed, s, k).backward(top, top_col, &[], n);
        }
        let top: &[f64] = top;
        let backward = |(t, xs): &mut (&[usize; 4], &mut [f64])| {
            for s in (t[0]..t[1]).rev() {
                Supernode::new(sym, values, &self.packed, s, k).backward(xs, t[2], top, top_col);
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

/// (columns, rows below them) of supernode `s`.
#[inline]
fn shape(sym: &SymbolicSupernodalCholesky<usize>, s: usize) -> (usize, usize) {
    let w = sym.supernode_end()[s] - sym.supernode_begin()[s];
    (w, sym.supernode(s).pattern().len())
}

/// Supernode `s` of the packed factor: its first column, its columns' count, the rows of its pattern
/// below them, its rows below the diagonal block L_rs and its packed lower triangle L_ss; `k`: the
/// number of right-hand sides the solve carries.
struct Supernode<'a> {
    c0: usize,
    ncols: usize,
    k: usize,
    pattern: &'a [usize],
    tri: &'a [f64],
    below: MatRef<'a, f64>,
}

impl<'a> Supernode<'a> {
    #[inline]
    fn new(
        sym: &'a SymbolicSupernodalCholesky<usize>,
        values: &'a [f64],
        packed: &[usize],
        s: usize,
        k: usize,
    ) -> Self {
        let c0 = sym.supernode_begin()[s];
        let (w, r) = shape(sym, s);
        let (below, tri) = values[packed[s]..packed[s + 1]].split_at(w * r);
        Supernode {
            c0,
            ncols: w,
            k,
            pattern: sym.supernode(s).pattern(),
            tri,
            below: MatRef::from_column_major_slice(below, r, w),
        }
    }

    /// The supernode's own rows of `xs` (whose first row is row `off`).
    #[inline]
    fn own_rows<'x>(&self, xs: &'x mut [f64], off: usize) -> &'x mut [f64] {
        let k = self.k;
        &mut xs[(self.c0 - off) * k..(self.c0 - off + self.ncols) * k]
    }

    /// `y_s = L_ss⁻¹ x_s`, then `x_r -= L_rs y_s` for the rows `r` of the pattern: rows below `top_col`
    /// are in `xs` (offset `off`), rows from `top_col` on are accumulated into `acc`. The product is
    /// faer's (SIMD-dispatched), sequential.
    #[inline]
    fn forward(&self, xs: &mut [f64], off: usize, acc: &mut [f64], top_col: usize) {
        let (npat, k) = (self.pattern.len(), self.k);
        let mut t = vec![0.0; npat * k];
        {
            let y = self.own_rows(xs, off);
            tri_forward(self.tri, self.ncols, k, y);
            let y = rows_of(y, self.ncols, k);
            if npat > 0 {
                let tm = rows_of_mut(&mut t, npat, k);
                matmul(tm, Accum::Replace, self.below, y, 1.0, Par::Seq);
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
        let (w, tri) = (self.ncols, self.tri);
        let y = self.own_rows(xs, off);
        if npat > 0 {
            matmul(
                rows_of_mut(y, w, k),
                Accum::Add,
                self.below.transpose(),
                rows_of(&xp, npat, k),
                -1.0,
                Par::Seq,
            );
        }
        tri_backward(tri, w, k, self.own_rows(xs, off));
    }
}

/// `Y = T⁻¹ Y` for the packed lower triangle `tri` (w columns, column j from its diagonal down) and
/// the w rows of `y` (k values a row, k a power of two).
#[inline]
fn tri_forward(tri: &[f64], w: usize, k: usize, y: &mut [f64]) {
    match k {
        1 => {
            let mut p = 0;
            for j in 0..w {
                let col = &tri[p..p + w - j];
                p += w - j;
                let (head, below) = y.split_at_mut(j + 1);
                let yj = head[j] / col[0];
                head[j] = yj;
                below
                    .iter_mut()
                    .zip(&col[1..])
                    .for_each(|(b, &l)| *b -= l * yj);
            }
        }
        2 => forward_columns::<2>(tri, w, y),
        4 => forward_columns::<4>(tri, w, y),
        8 => forward_columns::<8>(tri, w, y),
        16 => forward_columns::<16>(tri, w, y),
        32 => forward_columns::<32>(tri, w, y),
        _ => unreachable!("k is a power of two <= MAX_COLUMNS"),
    }
}

/// `Y = T⁻ᵀ Y` for the packed lower triangle `tri` and the w rows of `y`, as [`tri_forward`].
#[inline]
fn tri_backward(tri: &[f64], w: usize, k: usize, y: &mut [f64]) {
    match k {
        1 => {
            let mut p = tri.len();
            for j in (0..w).rev() {
                p -= w - j;
                let col = &tri[p..p + w - j];
                let (head, below) = y.split_at_mut(j + 1);
                head[j] = (head[j] - dot(&col[1..], below)) / col[0];
            }
        }
        2 => backward_columns::<2>(tri, w, y),
        4 => backward_columns::<4>(tri, w, y),
        8 => backward_columns::<8>(tri, w, y),
        16 => backward_columns::<16>(tri, w, y),
        32 => backward_columns::<32>(tri, w, y),
        _ => unreachable!("k is a power of two <= MAX_COLUMNS"),
    }
}

/// Columns j..j+4 of the packed lower triangle `l` of `w` columns, column j starting at `p`, each from
/// its diagonal.
#[inline(always)]
fn four_columns(l: &[f64], p: usize, w: usize, j: usize) -> [&[f64]; 4] {
    let (c0, rest) = l[p..].split_at(w - j);
    let (c1, rest) = rest.split_at(w - j - 1);
    let (c2, rest) = rest.split_at(w - j - 2);
    [c0, c1, c2, &rest[..w - j - 3]]
}

/// `Z = T⁻¹ Z` for the packed lower triangle `l` of `w` columns and the w rows of `z` (K values a
/// row): four columns of T at a time, so a row below them is loaded and stored once per four columns
/// (with K right-hand sides the sweep is bound by these row updates, not by reading L).
#[inline(always)]
fn forward_columns<const K: usize>(l: &[f64], w: usize, z: &mut [f64]) {
    let (mut p, mut j) = (0, 0);
    while j + 4 <= w {
        let c = four_columns(l, p, w, j);
        let (head, below) = z.split_at_mut((j + 4) * K);
        let blk = &mut head[j * K..];
        let mut y = [[0.0f64; K]; 4];
        for q in 0..4 {
            for r in 0..K {
                y[q][r] = blk[q * K + r] / c[q][0];
            }
            for q2 in q + 1..4 {
                for r in 0..K {
                    blk[q2 * K + r] -= c[q][q2 - q] * y[q][r];
                }
            }
        }
        for (q, yq) in y.iter().enumerate() {
            blk[q * K..(q + 1) * K].copy_from_slice(yq);
        }
        let below_of = |q: usize| c[q][4 - q..].iter();
        let ls = below_of(0)
            .zip(below_of(1))
            .zip(below_of(2))
            .zip(below_of(3));
        for (row, (((&a, &b), &e), &d)) in below.chunks_exact_mut(K).zip(ls) {
            let row: &mut [f64; K] = row.try_into().expect("K values");
            for r in 0..K {
                row[r] -= a * y[0][r] + b * y[1][r] + e * y[2][r] + d * y[3][r];
            }
        }
        p += 4 * (w - j) - 6;
        j += 4;
    }
    while j < w {
        let col = &l[p..p + w - j];
        p += w - j;
        let (head, below) = z.split_at_mut((j + 1) * K);
        let mut y = [0.0f64; K];
        for (yr, &x) in y.iter_mut().zip(&head[j * K..]) {
            *yr = x / col[0];
        }
        head[j * K..].copy_from_slice(&y);
        for (row, &li) in below.chunks_exact_mut(K).zip(&col[1..]) {
            let row: &mut [f64; K] = row.try_into().expect("K values");
            for r in 0..K {
                row[r] -= li * y[r];
            }
        }
        j += 1;
    }
}

/// `Z = T⁻ᵀ Z` for the packed lower triangle `l` of `w` columns and the w rows of `z` (K values a
/// row): the last `w % 4` columns one by one, then four columns at a time, so that each row below
/// them is loaded once per four columns.
#[inline(always)]
fn backward_columns<const K: usize>(l: &[f64], w: usize, z: &mut [f64]) {
    let (mut p, mut j) = (l.len(), w);
    while j % 4 != 0 {
        j -= 1;
        p -= w - j;
        let col = &l[p..p + w - j];
        let (head, below) = z.split_at_mut((j + 1) * K);
        let mut s = [0.0f64; K];
        for (row, &li) in below.chunks_exact(K).zip(&col[1..]) {
            let row: &[f64; K] = row.try_into().expect("K values");
            for r in 0..K {
                s[r] += li * row[r];
            }
        }
        for (x, sr) in head[j * K..].iter_mut().zip(s) {
            *x = (*x - sr) / col[0];
        }
    }
    while j > 0 {
        j -= 4;
        p -= 4 * (w - j) - 6;
        let c = four_columns(l, p, w, j);
        let (head, below) = z.split_at_mut((j + 4) * K);
        let mut s = [[0.0f64; K]; 4];
        let below_of = |q: usize| c[q][4 - q..].iter();
        let ls = below_of(0)
            .zip(below_of(1))
            .zip(below_of(2))
            .zip(below_of(3));
        for (row, (((&a, &b), &e), &d)) in below.chunks_exact(K).zip(ls) {
            let row: &[f64; K] = row.try_into().expect("K values");
            for r in 0..K {
                s[0][r] += a * row[r];
                s[1][r] += b * row[r];
                s[2][r] += e * row[r];
                s[3][r] += d * row[r];
            }
        }
        let blk = &mut head[j * K..];
        for q in (0..4).rev() {
            for q2 in q + 1..4 {
                for r in 0..K {
                    s[q][r] += c[q][q2 - q] * blk[q2 * K + r];
                }
            }
            for r in 0..K {
                blk[q * K + r] = (blk[q * K + r] - s[q][r]) / c[q][0];
            }
        }
    }
}

/// Σ a_i b_i in eight interleaved partial sums (a fixed order: the same bits on every thread).
#[inline]
fn dot(a: &[f64], b: &[f64]) -> f64 {
    let (ca, cb) = (a.chunks_exact(8), b.chunks_exact(8));
    let tail: f64 = ca
        .remainder()
        .iter()
        .zip(cb.remainder())
        .map(|(x, y)| x * y)
        .sum();
    let mut acc = [0.0f64; 8];
    for (x, y) in ca.zip(cb) {
        for i in 0..8 {
            acc[i] += x[i] * y[i];
        }
    }
    ((acc[0] + acc[4]) + (acc[1] + acc[5])) + ((acc[2] + acc[6]) + (acc[3] + acc[7])) + tail
}

//! Tree-parallel supernodal numeric LLᵀ on faer's symbolic structure (the parallel path).
//!
//! faer's supernodal factorisation visits the supernodes one after the other and parallelises inside
//! each supernode's dense kernels; on a few cores that fine-grained parallelism costs more than it
//! gains at road-model sizes (docs/linalg.md). Here the independent subtrees below the top chain of the
//! elimination tree (see [`crate::sparse::solve::SolvePlan`]) are factorised concurrently, each on one
//! thread with sequential dense kernels, and the top chain (the large separators numbered last) is
//! factorised afterwards with faer's parallel dense kernels.
//!
//! Per supernode `s` (left-looking, as faer): gather the columns of `P A Pᵀ` into the dense block
//! `L_s` (diagonal block over the rows of the pattern), subtract the updates `L_d,mid·L_d,midᵀ` of every
//! descendant `d` whose pattern meets the columns of `s`, factor the diagonal block (dense LLᵀ) and
//! solve the rows below against it. The values are written in faer's layout (which the solves then
//! pack: `solve::SolvePlan::pack`).

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::llt::factor::{
    cholesky_in_place, cholesky_in_place_scratch, LltError, LltRegularization,
};
use faer::linalg::matmul::matmul;
use faer::linalg::matmul::triangular::{self as tri, BlockStructure};
use faer::linalg::triangular_solve::solve_lower_triangular_in_place;
use faer::prelude::{Reborrow, ReborrowMut};
use faer::sparse::linalg::cholesky::supernodal::SymbolicSupernodalCholesky;
use faer::{Accum, MatMut, MatRef, Par};
use rayon::prelude::*;

use crate::sparse::solve::SolvePlan;

/// Which descendants update each supernode (CSR over supernodes), built once per symbolic analysis.
#[derive(Debug, Clone)]
pub(crate) struct UpdateLists {
    ptr: Vec<usize>,
    desc: Vec<usize>,
}

impl UpdateLists {
    pub(crate) fn new(sym: &SymbolicSupernodalCholesky<usize>) -> Self {
        let ns = sym.n_supernodes();
        let n = sym.nrows();
        let (begin, end) = (sym.supernode_begin(), sym.supernode_end());
        let mut col_sn = vec![0usize; n];
        for s in 0..ns {
            col_sn[begin[s]..end[s]].fill(s);
        }
        // (target, descendant) pairs, each once: the pattern is sorted, so rows of one target are a run.
        let mut count = vec![0usize; ns + 1];
        let mut pairs = Vec::new();
        for d in 0..ns {
            let mut last = usize::MAX;
            for &r in sym.supernode(d).pattern() {
                let s = col_sn[r];
                if s != last {
                    pairs.push((s, d));
                    count[s + 1] += 1;
                    last = s;
                }
            }
        }
        for s in 0..ns {
            count[s + 1] += count[s];
        }
        let mut next = count.clone();
        let mut desc = vec![0usize; pairs.len()];
        for (s, d) in pairs {
            desc[next[s]] = d;
            next[s] += 1;
        }
        UpdateLists { ptr: count, desc }
    }
}

/// Lower triangle of `P A Pᵀ` in CSC (rows unsorted), from the full matrix and `inv[old] = new`.
pub(crate) struct PermutedLower {
    col_ptr: Vec<usize>,
    row: Vec<usize>,
    val: Vec<f64>,
}

impl PermutedLower {
    pub(crate) fn new(
        n: usize,
        col_ptr: &[usize],
        row_idx: &[usize],
        vals: &[f64],
        inv: &[usize],
    ) -> Self {
        let mut cnt = vec![0usize; n + 1];
        for j in 0..n {
            for &i in &row_idx[col_ptr[j]..col_ptr[j + 1]] {
                if i >= j {
                    cnt[inv[i].min(inv[j]) + 1] += 1;
                }
            }
        }
        for k in 0..n {
            cnt[k + 1] += cnt[k];
        }
        let mut next = cnt.clone();
        let mut row = vec![0usize; cnt[n]];
        let mut val = vec![0.0; cnt[n]];
        for j in 0..n {
            for k in col_ptr[j]..col_ptr[j + 1] {
                let i = row_idx[k];
                if i >= j {
                    let (r, c) = (inv[i].max(inv[j]), inv[i].min(inv[j]));
                    row[next[c]] = r;
                    val[next[c]] = vals[k];
                    next[c] += 1;
                }
            }
        }
        PermutedLower {
            col_ptr: cnt,
            row,
            val,
        }
    }
}

/// Sum over the subtree tasks of `L_d,top · L_d,topᵀ` (the updates of the top-chain block from the
/// subtrees), dense column-major `n_top × n_top`, lower triangle. Accumulated inside the parallel tasks
/// (right-looking for the top block), so the top chain only applies it.
struct Schur {
    val: Vec<f64>,
    top_col: usize,
    n_top: usize,
    top_sn: usize,
}

/// Accumulate the update of the top block from the finished supernode `s` (values `ls`) into `u`.
fn add_top_update(
    sym: &SymbolicSupernodalCholesky<usize>,
    s: usize,
    ls: &[f64],
    u: &mut [f64],
    top_col: usize,
    n_top: usize,
    w: &mut Vec<f64>,
) {
    let ncols = sym.supernode_end()[s] - sym.supernode_begin()[s];
    let pattern = sym.supernode(s).pattern();
    let start = pattern.partition_point(|&r| r < top_col);
    let rows = &pattern[start..];
    let m = rows.len();
    if m == 0 {
        return;
    }
    let l = MatRef::from_column_major_slice(ls, ncols + pattern.len(), ncols);
    let lt = l.subrows(ncols + start, m);
    if w.len() < m * m {
        w.resize(m * m, 0.0);
    }
    let mut wm = MatMut::from_column_major_slice_mut(&mut w[..m * m], m, m);
    tri::matmul(
        wm.rb_mut(),
        BlockStructure::TriangularLower,
        Accum::Replace,
        lt,
        BlockStructure::Rectangular,
        lt.transpose(),
        BlockStructure::Rectangular,
        1.0,
        Par::Seq,
    );
    for jj in 0..m {
        let c = rows[jj] - top_col;
        let ucol = &mut u[c * n_top..(c + 1) * n_top];
        let wcol = wm.rb().col(jj).try_as_col_major().unwrap().as_slice();
        for ii in jj..m {
            ucol[rows[ii] - top_col] += wcol[ii];
        }
    }
}

/// Largest top block (doubles per task) for which the updates are summed inside the tasks.
pub(crate) const MAX_SCHUR_VALUES: usize = 1 << 25;

/// Per-thread work arrays.
struct Work {
    g2l: Vec<usize>,
    w: Vec<f64>,
    chol: MemBuffer,
}

impl Work {
    fn new(n: usize, max_cols: usize, par: Par) -> Self {
        Work {
            g2l: vec![usize::MAX; n],
            w: Vec::new(),
            chol: MemBuffer::new(cholesky_in_place_scratch::<f64>(
                max_cols,
                par,
                Default::default(),
            )),
        }
    }
}

/// Factorise supernode `s` into `ls` (its values); `lookup(d)` returns the values of descendant `d`.
#[allow(clippy::too_many_arguments)]
fn factor_supernode<'a>(
    sym: &SymbolicSupernodalCholesky<usize>,
    up: &UpdateLists,
    a: &PermutedLower,
    s: usize,
    ls: &mut [f64],
    lookup: impl Fn(usize) -> &'a [f64],
    work: &mut Work,
    par: Par,
    schur: Option<&Schur>,
) -> Result<(), usize> {
    let s0 = sym.supernode_begin()[s];
    let s1 = sym.supernode_end()[s];
    let ncols = s1 - s0;
    let pattern = sym.supernode(s).pattern();
    let nrows = ncols + pattern.len();
    for (k, &r) in pattern.iter().enumerate() {
        work.g2l[r] = ncols + k;
    }
    let local = |g2l: &[usize], r: usize| if r < s1 { r - s0 } else { g2l[r] };
    ls.fill(0.0);
    for j in s0..s1 {
        let col = &mut ls[(j - s0) * nrows..(j - s0 + 1) * nrows];
        for k in a.col_ptr[j]..a.col_ptr[j + 1] {
            col[local(&work.g2l, a.row[k])] += a.val[k];
        }
    }
    // Updates already summed by the subtree tasks (see `Schur`).
    let skip_below = if let Some(u) = schur {
        for j in s0..s1 {
            let col = &mut ls[(j - s0) * nrows..(j - s0 + 1) * nrows];
            let ucol = &u.val[(j - u.top_col) * u.n_top..(j - u.top_col + 1) * u.n_top];
            for r in j..s1 {
                col[r - s0] -= ucol[r - u.top_col];
            }
            for (k, &r) in pattern.iter().enumerate() {
                col[ncols + k] -= ucol[r - u.top_col];
            }
        }
        u.top_sn
    } else {
        0
    };
    for &d in &up.desc[up.ptr[s]..up.ptr[s + 1]] {
        if d < skip_below {
            continue;
        }
        let d0 = sym.supernode_begin()[d];
        let d_ncols = sym.supernode_end()[d] - d0;
        let dpat = sym.supernode(d).pattern();
        let d_nrows = d_ncols + dpat.len();
        let ld = MatRef::from_column_major_slice(lookup(d), d_nrows, d_ncols);
        let start = dpat.partition_point(|&r| r < s0);
        let mid = dpat[start..].partition_point(|&r| r < s1);
        let rows = &dpat[start..];
        let m = rows.len();
        let l_mid_bot = ld.subrows(d_ncols + start, m);
        let l_mid = ld.subrows(d_ncols + start, mid);
        if work.w.len() < m * mid {
            work.w.resize(m * mid, 0.0);
        }
        let mut w = MatMut::from_column_major_slice_mut(&mut work.w[..m * mid], m, mid);
        {
            // Only the lower triangle of the square part is needed (and read below).
            let (w_mid, w_bot) = w.rb_mut().split_at_row_mut(mid);
            tri::matmul(
                w_mid,
                BlockStructure::TriangularLower,
                Accum::Replace,
                l_mid,
                BlockStructure::Rectangular,
                l_mid.transpose(),
                BlockStructure::Rectangular,
                1.0,
                Par::Seq,
            );
            matmul(
                w_bot,
                Accum::Replace,
                l_mid_bot.subrows(mid, m - mid),
                l_mid.transpose(),
                1.0,
                Par::Seq,
            );
        }
        for jj in 0..mid {
            let lc = rows[jj] - s0;
            let col = &mut ls[lc * nrows..(lc + 1) * nrows];
            let wcol = w.rb().col(jj).try_as_col_major().unwrap().as_slice();
            for ii in jj..m {
                col[local(&work.g2l, rows[ii])] -= wcol[ii];
            }
        }
    }
    for &r in pattern {
        work.g2l[r] = usize::MAX;
    }
    let lsm = MatMut::from_column_major_slice_mut(ls, nrows, ncols);
    let (mut top, mut bot) = lsm.split_at_row_mut(ncols);
    match cholesky_in_place(
        top.rb_mut(),
        LltRegularization::default(),
        par,
        MemStack::new(&mut work.chol),
        Default::default(),
    ) {
        Ok(_) => {}
        Err(LltError::NonPositivePivot { index }) => return Err(s0 + index),
    }
    solve_lower_triangular_in_place(top.rb().conjugate(), bot.rb_mut().transpose_mut(), par);
    Ok(())
}

/// Numeric factorisation into `values` (faer's layout); `Err(pivot)` when not positive definite.
pub(crate) fn factorize_tree_parallel(
    sym: &SymbolicSupernodalCholesky<usize>,
    plan: &SolvePlan,
    up: &UpdateLists,
    a: &PermutedLower,
    values: &mut [f64],
    par: Par,
) -> Result<(), usize> {
    let n = sym.nrows();
    let ns = sym.n_supernodes();
    let cp = sym.col_ptr_for_val();
    let width = |r: std::ops::Range<usize>| {
        r.map(|s| sym.supernode_end()[s] - sym.supernode_begin()[s])
            .max()
            .unwrap_or(1)
    };
    let (top_sn, tasks) = (plan.top_sn(), plan.tasks());
    let top_col = if top_sn < ns {
        sym.supernode_begin()[top_sn]
    } else {
        n
    };
    let n_top = n - top_col;
    let use_schur = n_top > 0 && n_top * n_top <= MAX_SCHUR_VALUES;
    let mut schur: Option<Schur> = None;
    let (lower, top) = values.split_at_mut(cp[top_sn]);
    {
        // Disjoint value ranges of the subtrees, factorised concurrently.
        let mut parts: Vec<(&[usize; 4], &mut [f64])> = Vec::with_capacity(tasks.len());
        let mut rest: &mut [f64] = &mut *lower;
        for t in tasks {
            let (p, r) = rest.split_at_mut(cp[t[1]] - cp[t[0]]);
            parts.push((t, p));
            rest = r;
        }
        let run_task = |(t, vals): &mut (&[usize; 4], &mut [f64])| -> Result<Vec<f64>, usize> {
            let off = cp[t[0]];
            let mut work = Work::new(n, width(t[0]..t[1]), Par::Seq);
            let mut u = if use_schur {
                vec![0.0; n_top * n_top]
            } else {
                Vec::new()
            };
            for s in t[0]..t[1] {
                let (head, tail) = vals.split_at_mut(cp[s] - off);
                let head: &[f64] = head;
                let ls = &mut tail[..cp[s + 1] - cp[s]];
                let lookup = |d: usize| &head[cp[d] - off..cp[d + 1] - off];
                factor_supernode(sym, up, a, s, ls, lookup, &mut work, Par::Seq, None)?;
                if use_schur {
                    add_top_update(sym, s, ls, &mut u, top_col, n_top, &mut work.w);
                }
            }
            Ok(u)
        };
        let results: Vec<Result<Vec<f64>, usize>> = parts.par_iter_mut().map(run_task).collect();
        for r in results {
            let u = r?;
            if use_schur {
                match &mut schur {
                    None => {
                        schur = Some(Schur {
                            val: u,
                            top_col,
                            n_top,
                            top_sn,
                        })
                    }
                    Some(acc) => acc.val.iter_mut().zip(&u).for_each(|(a, b)| *a += b),
                }
            }
        }
    }
    // The top chain, with faer's parallel dense kernels.
    let lower: &[f64] = lower;
    let off = cp[top_sn];
    let mut work = Work::new(n, width(top_sn..ns), par);
    for s in top_sn..ns {
        let (head, tail) = top.split_at_mut(cp[s] - off);
        let head: &[f64] = head;
        let ls = &mut tail[..cp[s + 1] - cp[s]];
        let lookup = |d: usize| {
            if d < top_sn {
                &lower[cp[d]..cp[d + 1]]
            } else {
                &head[cp[d] - off..cp[d + 1] - off]
            }
        };
        factor_supernode(sym, up, a, s, ls, lookup, &mut work, par, schur.as_ref())?;
    }
    Ok(())
}

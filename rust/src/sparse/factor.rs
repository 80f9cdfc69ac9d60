//! The numeric Cholesky factor `P A Pᵀ = L Lᵀ` on a [`Symbolic`] analysis (phases 2 and 3 of
//! [`crate::sparse::cholesky`]): faer's supernodal or simplicial LLᵀ, or the tree-parallel numeric phase
//! ([`crate::sparse::numeric`]); the residual self-check after every factorisation; the solves.

use std::borrow::Cow;
use std::sync::atomic::Ordering as AtomicOrdering;
use std::sync::Arc;
use std::time::Instant;

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::llt::factor::{LltError, LltRegularization};
use faer::prelude::Reborrow;
use faer::sparse::linalg::cholesky::{LltRef, SymbolicCholeskyRaw};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};
use faer::{Conj, MatMut, Par, Side};

use crate::buffer::Buffer;
use crate::error::{HbrError, Result};
use crate::sparse::cholesky::{SparseCholesky, Symbolic};
use crate::sparse::grid::SplitMix64;
use crate::sparse::numeric::{factorize_tree_parallel, PermutedLower};
use crate::sparse::solve::MAX_COLUMNS;

/// A numeric Cholesky factor, ready to solve.
#[derive(Debug)]
pub struct Factor {
    symbolic: Arc<Symbolic>,
    /// L's values (huge-page backed when large: a fresh factor's 0.6 GB are faulted in 2 MB at a time).
    values: Buffer,
    settings: SparseCholesky,
    residual: f64,
    factor_seconds: f64,
    valid: bool,
    path: &'static str,
}

impl Factor {
    /// A factor of `symbolic` holding `values` (sized for L) not yet factorised: [`Factor::refactor`]
    /// makes it usable.
    pub(super) fn unfactored(
        symbolic: Arc<Symbolic>,
        values: Buffer,
        settings: SparseCholesky,
    ) -> Self {
        Factor {
            symbolic,
            values,
            settings,
            residual: f64::NAN,
            factor_seconds: 0.0,
            valid: false,
            path: "",
        }
    }

    pub fn symbolic(&self) -> &Arc<Symbolic> {
        &self.symbolic
    }
    /// Relative residual ‖A x − b‖ / ‖b‖ of the self-check after the last factorisation.
    pub fn residual(&self) -> f64 {
        self.residual
    }
    /// Code path of the last numeric factorisation: "faer-sequential", "faer-parallel" (faer's
    /// parallel dense kernels) or "tree-parallel" ([`crate::sparse::numeric`]).
    pub fn numeric_path(&self) -> &'static str {
        self.path
    }
    /// Wall time of the last numeric factorisation (without the self-check), s.
    pub fn factor_seconds(&self) -> f64 {
        self.factor_seconds
    }
    pub fn settings(&self) -> SparseCholesky {
        self.settings
    }
    /// Parallelism of later solves and refactorisations.
    pub fn set_par(&mut self, par: Par) {
        self.settings.par = par;
    }

    /// New values on the analysed pattern: numeric factorisation reusing the symbolic part, then the
    /// residual self-check. On failure the factor is unusable until a successful refactor.
    pub fn refactor(&mut self, a: SparseColMatRef<'_, usize, f64>) -> Result<()> {
        let sym = Arc::clone(&self.symbolic);
        // Input errors leave the current factor usable; numeric failures below do not.
        sym.check_pattern(a.symbolic())?;
        // Values in compact storage (a may carry column lengths; faer's numeric phase wants compact).
        let vals = compact_values(a);
        if let Some(k) = vals.iter().position(|v| !v.is_finite()) {
            return Err(HbrError::invalid(
                "A",
                format!("stored value {k} is {}; values must be finite", vals[k]),
            ));
        }
        self.valid = false;
        let (cp, ri) = (&sym.col_ptr, &sym.row_idx);
        let a = SparseColMatRef::new(
            SymbolicSparseColMatRef::new_checked(sym.n, sym.n, cp, None, ri),
            &vals,
        );
        let par = self.settings.par;
        let tree = match (&sym.updates, &sym.plan, sym.inner.raw(), sym.inner.perm()) {
            (Some(up), Some(plan), SymbolicCholeskyRaw::Supernodal(sn), Some(perm))
                if self.settings.tree_parallel
                    && !matches!(par, Par::Seq)
                    && plan.n_tasks() >= 2 =>
            {
                Some((up, plan, sn, perm.arrays().1))
            }
            _ => None,
        };
        let t0 = Instant::now();
        let res: std::result::Result<(), usize> = if let Some((up, plan, sn, inv)) = tree {
            self.path = "tree-parallel";
            let pl = PermutedLower::new(sym.n, cp, ri, &vals, inv);
            factorize_tree_parallel(sn, plan, up, &pl, self.values.as_mut_slice(), par)
        } else {
            self.path = if matches!(par, Par::Seq) {
                "faer-sequential"
            } else {
                "faer-parallel"
            };
            let req = sym
                .inner
                .factorize_numeric_llt_scratch::<f64>(par, Default::default());
            let mut mem = MemBuffer::try_new(req).map_err(|_| {
                HbrError::Memory(format!(
                    "could not allocate {} bytes of factorisation workspace",
                    req.unaligned_bytes_required()
                ))
            })?;
            sym.inner
                .factorize_numeric_llt(
                    self.values.as_mut_slice(),
                    a,
                    Side::Lower,
                    LltRegularization::default(),
                    par,
                    MemStack::new(&mut mem),
                    Default::default(),
                )
                .map(|_| ())
                .map_err(|LltError::NonPositivePivot { index }| index)
        };
        if res.is_ok() {
            if let (Some(plan), SymbolicCholeskyRaw::Supernodal(sn)) = (&sym.plan, sym.inner.raw())
            {
                plan.pack(sn, self.values.as_mut_slice());
            }
        }
        self.factor_seconds = t0.elapsed().as_secs_f64();
        sym.n_factorizations.fetch_add(1, AtomicOrdering::Relaxed);
        if let Err(index) = res {
            return Err(HbrError::Factorization(format!(
                "the matrix is not positive definite: pivot {index} of {} (ordering {}, {} path) is not \
                 positive; check the boundary conditions (a free rigid-body mode) and the material parameters",
                sym.n, sym.ordering, self.path
            )));
        }
        self.valid = true;
        let residual = self.self_check(a);
        self.residual = residual;
        if residual.is_nan() || residual > self.settings.residual_tol {
            self.valid = false;
            return Err(HbrError::Factorization(format!(
                "residual self-check failed: ||A x - b|| / ||b|| = {residual:.3e} > {:.1e} on a random right-hand \
                 side ({} path, {} x {}, ordering {}); the factor is wrong or the matrix is numerically singular",
                self.settings.residual_tol,
                self.path,
                sym.n,
                sym.n,
                sym.ordering
            )));
        }
        Ok(())
    }

    /// `b = A x0` with `x0` uniform in [-1, 1] (fixed seed), `x = solve(b)`: returns ‖A x − b‖ / ‖b‖.
    fn self_check(&self, a: SparseColMatRef<'_, usize, f64>) -> f64 {
        let n = self.symbolic.n;
        let mut rng = SplitMix64(0x5EED_0000 ^ self.symbolic.id);
        let x0: Vec<f64> = (0..n).map(|_| 2.0 * rng.uniform() - 1.0).collect();
        let b = sym_matvec(a, &x0);
        let mut x = b.clone();
        self.solve_unchecked(MatMut::from_column_major_slice_mut(&mut x, n, 1));
        let ax = sym_matvec(a, &x);
        let rn: f64 = ax
            .iter()
            .zip(&b)
            .map(|(p, q)| (p - q) * (p - q))
            .sum::<f64>()
            .sqrt();
        let bn: f64 = b.iter().map(|v| v * v).sum::<f64>().sqrt();
        if bn == 0.0 {
            // Only possible for n == 0 (A x0 = 0 with A SPD means x0 = 0).
            return if rn == 0.0 { 0.0 } else { f64::INFINITY };
        }
        if rn.is_nan() {
            return f64::INFINITY;
        }
        rn / bn
    }

    fn check_valid(&self) -> Result<()> {
        if !self.valid {
            return Err(HbrError::Factorization(
                "this factor is not usable: its last factorisation failed; refactor with valid values".into(),
            ));
        }
        Ok(())
    }

    /// The supernodal solves of [`crate::sparse::solve`] on the packed factor, right-hand sides in
    /// blocks of [`MAX_COLUMNS`]; faer's solve for a simplicial factor.
    fn solve_unchecked(&self, mut rhs: MatMut<'_, f64>) {
        let par = self.settings.par;
        let sym = &self.symbolic;
        if let (Some(plan), SymbolicCholeskyRaw::Supernodal(sn), Some(perm)) =
            (&sym.plan, sym.inner.raw(), sym.inner.perm())
        {
            let (fwd, inv) = perm.arrays();
            let parallel = !matches!(par, Par::Seq);
            let mut x: Vec<f64> = Vec::new();
            let mut c0 = 0;
            while c0 < rhs.ncols() {
                let k = MAX_COLUMNS.min(rhs.ncols() - c0);
                // Permuted rows, the block's values of a row together, padded with zero columns to a
                // power of two (the kernels are compiled for those widths; padding costs flops, not
                // reads of L).
                let kp = k.next_power_of_two();
                let b = rhs.rb();
                x.clear();
                x.extend(fwd.iter().flat_map(|&old| {
                    (c0..c0 + kp).map(move |j| if j < c0 + k { b[(old, j)] } else { 0.0 })
                }));
                plan.solve(sn, self.values.as_slice(), &mut x, kp, parallel);
                for (i, &new) in inv.iter().enumerate() {
                    for j in 0..k {
                        rhs[(i, c0 + j)] = x[new * kp + j];
                    }
                }
                c0 += k;
            }
            return;
        }
        let req = sym.inner.solve_in_place_scratch::<f64>(rhs.ncols(), par);
        let mut mem = MemBuffer::new(req);
        LltRef::new(&sym.inner, self.values.as_slice()).solve_in_place_with_conj(
            Conj::No,
            rhs,
            par,
            MemStack::new(&mut mem),
        );
    }

    /// faer's own supernodal solve on the factor unpacked back into faer's layout: an independent
    /// oracle for the tests of the packed solves.
    #[cfg(test)]
    pub(crate) fn solve_with_faer(&self, rhs: MatMut<'_, f64>) {
        let sym = &self.symbolic;
        let (Some(plan), SymbolicCholeskyRaw::Supernodal(sn)) = (&sym.plan, sym.inner.raw()) else {
            panic!("not a supernodal factor");
        };
        let faer_values = plan.unpack(sn, self.values.as_slice());
        let req = sym
            .inner
            .solve_in_place_scratch::<f64>(rhs.ncols(), Par::Seq);
        let mut mem = MemBuffer::new(req);
        LltRef::new(&sym.inner, &faer_values).solve_in_place_with_conj(
            Conj::No,
            rhs,
            Par::Seq,
            MemStack::new(&mut mem),
        );
    }

    /// Solve `A x = b` in place (`rhs` holds `b` on entry, `x` on exit).
    pub fn solve_in_place(&self, rhs: &mut [f64]) -> Result<()> {
        self.check_valid()?;
        let n = self.symbolic.n;
        if rhs.len() != n {
            return Err(HbrError::shape(
                "b",
                format!("length {n}"),
                format!("length {}", rhs.len()),
            ));
        }
        self.solve_unchecked(MatMut::from_column_major_slice_mut(rhs, n, 1));
        Ok(())
    }

    /// Solve for several right-hand sides at once (the columns of `rhs`, overwritten by the solutions).
    pub fn solve_many(&self, rhs: MatMut<'_, f64>) -> Result<()> {
        self.check_valid()?;
        let n = self.symbolic.n;
        if rhs.nrows() != n {
            return Err(HbrError::shape(
                "b",
                format!("{n} rows"),
                format!("{} rows", rhs.nrows()),
            ));
        }
        self.solve_unchecked(rhs);
        Ok(())
    }
}

fn compact_values<'a>(a: SparseColMatRef<'a, usize, f64>) -> Cow<'a, [f64]> {
    let cp = a.symbolic().col_ptr();
    if a.symbolic().col_nnz().is_none() {
        return Cow::Borrowed(&a.val()[cp[0]..cp[a.ncols()]]);
    }
    let mut v = Vec::with_capacity(a.compute_nnz());
    for j in 0..a.ncols() {
        v.extend_from_slice(a.val_of_col(j));
    }
    Cow::Owned(v)
}

/// `y = A x` for a matrix stored with both triangles.
fn sym_matvec(a: SparseColMatRef<'_, usize, f64>, x: &[f64]) -> Vec<f64> {
    let mut y = vec![0.0; a.nrows()];
    for (j, &xj) in x.iter().enumerate() {
        for (&i, &v) in a
            .symbolic()
            .row_idx_of_col_raw(j)
            .iter()
            .zip(a.val_of_col(j))
        {
            y[i] += v * xj;
        }
    }
    y
}

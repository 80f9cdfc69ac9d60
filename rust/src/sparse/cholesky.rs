//! Sparse Cholesky factorisation `P A Pᵀ = L Lᵀ` of a symmetric positive definite matrix, on faer.
//!
//! Three phases:
//! 1. [`SparseCholesky::analyse`]: fill-reducing ordering (a custom permutation such as
//!    [`crate::sparse::ordering::geometric_nested_dissection`], or faer's AMD), elimination tree, exact
//!    column counts of `L` (nnz(L), flop count) and faer's supernodal symbolic structure. The memory
//!    the numeric phase needs is computed here and a factor that would not fit in the available memory
//!    (`MemAvailable` of /proc/meminfo) is refused with [`HbrError::Memory`] before any numeric work.
//! 2. [`SparseCholesky::factorize`]: faer's supernodal (or, for very sparse factors, simplicial) LLᵀ on
//!    the stored symbolic structure. Every factorisation is followed by a residual self-check:
//!    `x0` random, `b = A x0`, `x = solve(b)`, and `‖A x − b‖₂ / ‖b‖₂ ≤ 1e-10` or
//!    [`HbrError::Factorization`]. The check costs one solve and two products with `A`, small next to
//!    the factorisation; it catches a wrong factor from any code path (sequential or parallel).
//! 3. [`Factor::solve_in_place`] / [`Factor::solve_many`]; [`Factor::refactor`] puts new values on the
//!    same pattern (Newmark's `K + a0 M + a1 C` for a new time step) reusing the symbolic part.
//!
//! Matrices are `SparseColMat<usize, f64>` holding the FULL symmetric matrix (both triangles, sorted
//! row indices, no duplicates). The factorisation reads the lower triangle; the residual check uses
//! the whole matrix.

use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering as AtomicOrdering};
use std::sync::Arc;
use std::time::Instant;

use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::perm::PermRef;
use faer::sparse::linalg::cholesky::simplicial::prefactorize_symbolic_cholesky;
use faer::sparse::linalg::cholesky::{
    factorize_symbolic_cholesky, CholeskySymbolicParams, SymbolicCholesky, SymbolicCholeskyRaw,
    SymmetricOrdering,
};
use faer::sparse::linalg::SymbolicSupernodalParams;
use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};
use faer::{Par, Side};

use crate::buffer::Buffer;
use crate::error::{HbrError, Result};
use crate::memory::Budget;
use crate::sparse::numeric::{UpdateLists, MAX_SCHUR_VALUES};
use crate::sparse::ordering::{check_permutation, Ordering};
use crate::sparse::solve::SolvePlan;

pub use crate::sparse::factor::Factor;

/// Default bound on the relative residual of the self-check.
pub const RESIDUAL_TOL: f64 = 1e-10;

static NEXT_SYMBOLIC_ID: AtomicU64 = AtomicU64::new(1);

/// Settings of the factorisation: parallelism, memory limit, residual tolerance.
#[derive(Clone, Copy, Debug)]
pub struct SparseCholesky {
    /// `Par::Seq` or `Par::rayon(n)` (0: all rayon threads); used by analyse, factorize and solves.
    pub par: Par,
    /// Bytes the numeric phase may use; `None`: `MemAvailable` from /proc/meminfo at analysis time.
    pub memory_limit: Option<usize>,
    /// Largest accepted relative residual of the self-check.
    pub residual_tol: f64,
    /// Supernode amalgamation: merge two supernodes with `n` columns in total when the merged one has a
    /// fraction of explicit zeros below `z`, for the first `(n_max, z)` with `n <= n_max`.
    pub relax: &'static [(usize, f64)],
    /// With `par` parallel: factorise independent subtrees concurrently ([`crate::sparse::numeric`]);
    /// `false`: faer's own parallel path (parallel dense kernels inside each supernode).
    pub tree_parallel: bool,
}

/// faer's default amalgamation.
pub const FAER_RELAX: &[(usize, f64)] = &[(4, 1.0), (16, 0.8), (48, 0.1), (usize::MAX, 0.05)];
/// The default here (see docs/linalg.md for the measurements behind it).
pub const DEFAULT_RELAX: &[(usize, f64)] = FAER_RELAX;

impl SparseCholesky {
    pub fn new(par: Par) -> Self {
        SparseCholesky {
            par,
            memory_limit: None,
            residual_tol: RESIDUAL_TOL,
            relax: DEFAULT_RELAX,
            tree_parallel: true,
        }
    }
    pub fn sequential() -> Self {
        Self::new(Par::Seq)
    }
    pub fn parallel() -> Self {
        Self::new(Par::rayon(0))
    }
    /// Pretend only `bytes` are available (tests of the refusal, or a user-imposed budget).
    pub fn with_memory_limit(mut self, bytes: usize) -> Self {
        self.memory_limit = Some(bytes);
        self
    }

    /// Symbolic analysis of the pattern of `a` (full symmetric pattern) with the given ordering.
    pub fn analyse(
        &self,
        a: SymbolicSparseColMatRef<'_, usize>,
        ordering: &Ordering,
    ) -> Result<Arc<Symbolic>> {
        let t0 = Instant::now();
        let n = a.nrows();
        if a.ncols() != n {
            return Err(HbrError::shape(
                "A",
                format!("a square matrix ({n} x {n})"),
                format!("{} x {}", n, a.ncols()),
            ));
        }
        let (col_ptr, row_idx) = compact_pattern(a);
        let a = SymbolicSparseColMatRef::new_checked(n, n, &col_ptr, None, &row_idx);
        // Natural order goes through faer's permuted path too (an identity permutation): that path
        // extracts the triangle faer reads, whereas the unpermuted path takes the matrix as given.
        let identity: Vec<usize>;
        let perm = match ordering {
            Ordering::Natural => {
                identity = (0..n).collect();
                Some(identity.as_slice())
            }
            _ => ordering.perm(),
        };
        let mut inv = Vec::new();
        if let Some(p) = perm {
            check_permutation(p, n)?;
            inv = vec![0usize; n];
            for (new, &old) in p.iter().enumerate() {
                inv[old] = new;
            }
        }
        let ord = match perm {
            None => SymmetricOrdering::Amd,
            Some(p) => SymmetricOrdering::Custom(PermRef::new_checked(p, &inv, n)),
        };
        let params = CholeskySymbolicParams {
            supernodal_params: SymbolicSupernodalParams {
                relax: Some(self.relax),
            },
            ..Default::default()
        };
        let inner = factorize_symbolic_cholesky(a, Side::Lower, ord, params).map_err(|e| {
            HbrError::Memory(format!(
                "symbolic analysis of a {n} x {n} matrix failed: {e:?}"
            ))
        })?;
        // The permutation actually used (AMD's is only known now).
        if let Some(p) = inner.perm() {
            inv = p.arrays().1.to_vec();
        } else {
            inv = (0..n).collect();
        }
        let counts = column_counts(a, &inv);
        let nnz_l: usize = counts.iter().sum();
        let flops: f64 = counts.iter().map(|&c| (c as f64) * (c as f64)).sum();
        let len_val = inner.len_val();
        let (supernodal, n_supernodes, plan) = match inner.raw() {
            SymbolicCholeskyRaw::Supernodal(s) => (true, s.n_supernodes(), Some(SolvePlan::new(s))),
            SymbolicCholeskyRaw::Simplicial(_) => (false, n, None),
        };
        let updates = match (inner.raw(), &plan) {
            (SymbolicCholeskyRaw::Supernodal(sn), Some(p)) if p.n_tasks() >= 2 => {
                Some(UpdateLists::new(sn))
            }
            _ => None,
        };
        let factor_scratch =
            inner.factorize_numeric_llt_scratch::<f64>(self.par, Default::default());
        // The tree-parallel path: permuted lower A (value + row index), per thread a row map and the
        // update block of the largest supernode.
        let tree_scratch = match (inner.raw(), &updates) {
            (SymbolicCholeskyRaw::Supernodal(sn), Some(_)) => {
                let max_block = (0..sn.n_supernodes())
                    .map(|s| {
                        let c = sn.supernode_end()[s] - sn.supernode_begin()[s];
                        c * (c + sn.supernode(s).pattern().len())
                    })
                    .max()
                    .unwrap_or(0);
                let threads = rayon::current_num_threads().max(1);
                // Per task, the dense update block of the top chain (when it is summed in the tasks).
                let n_top = plan.as_ref().map_or(0, |p| n - p.top_col());
                let schur = if n_top * n_top <= MAX_SCHUR_VALUES {
                    plan.as_ref().map_or(0, |p| p.n_tasks()) * 8 * n_top * n_top
                } else {
                    0
                };
                16 * (row_idx.len() / 2 + n) + threads * 8 * (n + max_block) + schur
            }
            _ => 0,
        };
        let solve_scratch = inner.solve_in_place_scratch::<f64>(1, self.par);
        let memory_bytes = 8 * len_val
            + StackReq::or(factor_scratch, solve_scratch)
                .unaligned_bytes_required()
                .max(tree_scratch);
        if let Some(budget) = Budget::new(self.memory_limit) {
            budget.check(
                &format!(
                    "the Cholesky factor of this {n} x {n} matrix (nnz(L) = {nnz_l}, {len_val} stored \
                     values of 8 bytes plus workspace)"
                ),
                memory_bytes,
                "use a coarser mesh or free memory",
            )?;
        }
        Ok(Arc::new(Symbolic {
            inner,
            n,
            col_ptr,
            row_idx,
            nnz_l,
            len_val,
            flops,
            memory_bytes,
            supernodal,
            n_supernodes,
            plan,
            updates,
            ordering: ordering.name(),
            id: NEXT_SYMBOLIC_ID.fetch_add(1, AtomicOrdering::Relaxed),
            n_factorizations: AtomicUsize::new(0),
            analyse_seconds: t0.elapsed().as_secs_f64(),
        }))
    }

    /// Numeric factorisation of `a` (same pattern as analysed), followed by the residual self-check.
    pub fn factorize(
        &self,
        symbolic: &Arc<Symbolic>,
        a: SparseColMatRef<'_, usize, f64>,
    ) -> Result<Factor> {
        let values = Buffer::try_zeroed(symbolic.len_val).ok_or_else(|| {
            HbrError::Memory(format!(
                "could not allocate {} values ({:.3} GB) for the Cholesky factor",
                symbolic.len_val,
                8.0 * symbolic.len_val as f64 / 1e9
            ))
        })?;
        let mut f = Factor::unfactored(Arc::clone(symbolic), values, *self);
        f.refactor(a)?;
        Ok(f)
    }

    /// Analyse and factorise in one call.
    pub fn factor(
        &self,
        a: SparseColMatRef<'_, usize, f64>,
        ordering: &Ordering,
    ) -> Result<Factor> {
        let s = self.analyse(a.symbolic(), ordering)?;
        self.factorize(&s, a)
    }
}

/// The symbolic part of the factorisation: ordering, structure of `L` and the estimates.
#[derive(Debug)]
pub struct Symbolic {
    pub(super) inner: SymbolicCholesky<usize>,
    pub(super) n: usize,
    pub(super) col_ptr: Vec<usize>,
    pub(super) row_idx: Vec<usize>,
    nnz_l: usize,
    len_val: usize,
    flops: f64,
    memory_bytes: usize,
    supernodal: bool,
    n_supernodes: usize,
    /// Tree-parallel single-rhs solve on the supernodal factor (None: simplicial factor).
    pub(super) plan: Option<SolvePlan>,
    /// Descendant lists of the tree-parallel numeric phase (None: simplicial or a single subtree).
    pub(super) updates: Option<UpdateLists>,
    pub(super) ordering: &'static str,
    pub(super) id: u64,
    pub(super) n_factorizations: AtomicUsize,
    analyse_seconds: f64,
}

impl Symbolic {
    /// Matrix dimension.
    pub fn n(&self) -> usize {
        self.n
    }
    /// Exact number of nonzeros of `L` (lower triangle with diagonal), from the column counts.
    pub fn nnz_l(&self) -> usize {
        self.nnz_l
    }
    /// Values faer stores for `L` (≥ nnz(L): supernode amalgamation stores some explicit zeros).
    pub fn len_val(&self) -> usize {
        self.len_val
    }
    /// Floating-point operations of the factorisation, Σ_j c_j² with c_j the count of column j.
    pub fn flops(&self) -> f64 {
        self.flops
    }
    /// Bytes the numeric phase needs: factor values plus faer's workspace.
    pub fn memory_bytes(&self) -> usize {
        self.memory_bytes
    }
    pub fn supernodal(&self) -> bool {
        self.supernodal
    }
    pub fn n_supernodes(&self) -> usize {
        self.n_supernodes
    }
    /// Independent subtrees of the single-rhs solve (0 for a simplicial factor).
    pub fn solve_tasks(&self) -> usize {
        self.plan.as_ref().map_or(0, |p| p.n_tasks())
    }
    /// "amd", "natural", "nd" or "custom".
    pub fn ordering(&self) -> &'static str {
        self.ordering
    }
    /// Unique id of this analysis (refactorisations keep it).
    pub fn id(&self) -> u64 {
        self.id
    }
    /// How many numeric factorisations have used this symbolic part.
    pub fn n_factorizations(&self) -> usize {
        self.n_factorizations.load(AtomicOrdering::Relaxed)
    }
    pub fn analyse_seconds(&self) -> f64 {
        self.analyse_seconds
    }
    /// The fill-reducing permutation used, `perm[new] = old`.
    pub fn perm(&self) -> Vec<usize> {
        match self.inner.perm() {
            Some(p) => p.arrays().0.to_vec(),
            None => (0..self.n).collect(),
        }
    }
    pub(super) fn check_pattern(&self, a: SymbolicSparseColMatRef<'_, usize>) -> Result<()> {
        // A compact pattern (no column lengths, the usual input) is compared where it is.
        let same = a.nrows() == self.n
            && a.ncols() == self.n
            && match a.col_nnz() {
                None => {
                    a.col_ptr() == self.col_ptr.as_slice() && a.row_idx() == self.row_idx.as_slice()
                }
                Some(_) => {
                    let (cp, ri) = compact_pattern(a);
                    cp == self.col_ptr && ri == self.row_idx
                }
            };
        if !same {
            return Err(HbrError::invalid(
                "A",
                format!(
                    "the sparsity pattern differs from the analysed one ({} x {}, {} entries); refactorisation \
                     needs the same pattern (analyse again for a new pattern)",
                    self.n,
                    self.n,
                    self.row_idx.len()
                ),
            ));
        }
        Ok(())
    }
}

/// Column pointers and row indices without gaps (faer matrices may carry per-column lengths).
fn compact_pattern(a: SymbolicSparseColMatRef<'_, usize>) -> (Vec<usize>, Vec<usize>) {
    let n = a.ncols();
    let mut cp = Vec::with_capacity(n + 1);
    let mut ri = Vec::with_capacity(a.compute_nnz());
    cp.push(0);
    for j in 0..n {
        ri.extend_from_slice(a.row_idx_of_col_raw(j));
        cp.push(ri.len());
    }
    (cp, ri)
}

/// Exact column counts of `L` for `P A Pᵀ` (`inv[old] = new`), diagonal included.
fn column_counts(a: SymbolicSparseColMatRef<'_, usize>, inv: &[usize]) -> Vec<usize> {
    let n = a.ncols();
    // Upper triangle of the permuted pattern, column by column, rows sorted.
    let mut cnt = vec![0usize; n + 1];
    for j in 0..n {
        for &i in a.row_idx_of_col_raw(j) {
            if i >= j {
                cnt[inv[i].max(inv[j]) + 1] += 1;
            }
        }
    }
    for k in 0..n {
        cnt[k + 1] += cnt[k];
    }
    let mut next = cnt.clone();
    let mut rows = vec![0usize; cnt[n]];
    for j in 0..n {
        for &i in a.row_idx_of_col_raw(j) {
            if i >= j {
                let (r, c) = (inv[i].min(inv[j]), inv[i].max(inv[j]));
                rows[next[c]] = r;
                next[c] += 1;
            }
        }
    }
    for c in 0..n {
        rows[cnt[c]..cnt[c + 1]].sort_unstable();
    }
    let upper = SymbolicSparseColMatRef::new_checked(n, n, &cnt, None, &rows);
    let mut etree = vec![0isize; n];
    let mut counts = vec![0usize; n];
    let mut mem = MemBuffer::new(StackReq::new::<usize>(n));
    prefactorize_symbolic_cholesky(&mut etree, &mut counts, upper, MemStack::new(&mut mem));
    counts
}

//! Sparse linear algebra of the road model: fill-reducing orderings and the Cholesky factorisation.
//!
//! - [`ordering`]: geometric nested dissection of a mesh (and the [`ordering::Ordering`] choice).
//! - [`cholesky`]: [`cholesky::SparseCholesky`] (settings, analyse, factorize; the symbolic analysis with
//!   a memory estimate and refusal); `factor`: the numeric [`Factor`] (refactor with a residual
//!   self-check after every factorisation, solves).
//! - [`linear_combination`]: Σ s_i·A_i on the union pattern (Newmark's K + a0 M + a1 C).
//! - [`pattern`]: the check of a CSC pattern as it arrives (canonical, int32 or int64 indices).
//! - [`symmetry`]: max|A|, max|A − Aᵀ| and the non-finite values of a matrix meant to be symmetric.
//! - [`grid`]: synthetic SPD matrices with the pattern of a structured hex mesh, for tests and benches.

pub mod cholesky;
mod factor;
pub mod grid;
mod numeric;
pub mod ordering;
pub mod pattern;
mod solve;
pub mod symmetry;

#[cfg(test)]
mod tests;

pub use cholesky::{SparseCholesky, Symbolic};
pub use factor::Factor;
pub use ordering::{geometric_nested_dissection, Ordering};

use faer::sparse::{SparseColMat, Triplet};

use crate::error::{HbrError, Result};

/// Σ s_i·A_i of n × n sparse matrices on the union of their patterns (entries summed in the order of
/// `terms`); `what` names the sum in the error (e.g. "K + a0 M + a1 C", Newmark's effective matrix).
pub fn linear_combination(
    terms: &[(&SparseColMat<usize, f64>, f64)],
    what: &str,
) -> Result<SparseColMat<usize, f64>> {
    let n = terms.first().map_or(0, |(a, _)| a.nrows());
    let nnz: usize = terms.iter().map(|(a, _)| a.val().len()).sum();
    let mut trip = Vec::with_capacity(nnz);
    for &(mat, s) in terms {
        let r = mat.as_ref();
        let (cp, ri, val) = (r.symbolic().col_ptr(), r.symbolic().row_idx(), r.val());
        for j in 0..n {
            for p in cp[j]..cp[j + 1] {
                trip.push(Triplet::new(ri[p], j, s * val[p]));
            }
        }
    }
    SparseColMat::try_new_from_triplets(n, n, &trip)
        .map_err(|e| HbrError::invalid("road matrices", format!("cannot form {what}: {e:?}")))
}

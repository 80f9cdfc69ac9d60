//! The dense linear algebra of the reduced basis's build: sparse × dense block products, the symmetric
//! eigen-decomposition (scaled, see [`eigen`]), and the M-orthonormalisation of a Krylov block with its
//! check.

use faer::sparse::SparseColMat;
use faer::{Mat, MatRef, Side};

use crate::error::{HbrError, Result};

/// y = A·X for a sparse A stored whole (both triangles) and a dense column-major X (n × b), in
/// parallel over the columns of X.
pub(super) fn sparse_times(a: &SparseColMat<usize, f64>, x: MatRef<'_, f64>, y: &mut Mat<f64>) {
    use rayon::prelude::*;
    let n = a.nrows();
    let s = a.as_ref().symbolic();
    let (cp, ri, val) = (s.col_ptr(), s.row_idx(), a.val());
    *y = Mat::zeros(n, x.ncols());
    y.par_col_iter_mut().enumerate().for_each(|(j, mut yj)| {
        let xj = x.col(j);
        for p in 0..n {
            let xp = xj[p];
            if xp != 0.0 {
                for k in cp[p]..cp[p + 1] {
                    yj[ri[k]] += val[k] * xp;
                }
            }
        }
    });
}

/// Eigenvalues (ascending) and eigenvectors of a symmetric matrix (its lower triangle); `what` names
/// the matrix in errors.
///
/// The matrix is scaled to a largest entry of 1 first: faer's dense symmetric eigen-solver (0.24)
/// works to an absolute tolerance, so on a matrix with small entries — the M-Gram matrix of a Krylov
/// block is ~1e-11 (kg·m² per unit load²) on the `default` mesh — it returns eigenvalues and
/// eigenvectors wrong by ~1e-16 absolute, i.e. relatively by 1e-4 and worse (measured in the tests:
/// 5e-4 of the largest entry at 1e-11). The blocks built on such vectors were not M-orthonormal,
/// and the reduced K showed spurious Ritz values near zero.
pub(super) fn eigen(a: MatRef<'_, f64>, what: &str) -> Result<(Vec<f64>, Mat<f64>)> {
    let n = a.nrows();
    let scale = (0..n)
        .flat_map(|j| (j..n).map(move |i| (i, j)))
        .map(|(i, j)| a[(i, j)].abs())
        .fold(0.0f64, f64::max);
    if !scale.is_finite() {
        return Err(HbrError::invalid(what, "contains NaN or inf"));
    }
    if scale == 0.0 {
        return Ok((vec![0.0; n], Mat::identity(n, n)));
    }
    let scaled = Mat::from_fn(n, n, |i, j| a[(i, j)] / scale);
    let evd = scaled
        .self_adjoint_eigen(Side::Lower)
        .map_err(|e| HbrError::invalid(what, format!("eigen-decomposition failed: {e:?}")))?;
    let s = evd.S().column_vector();
    Ok(((0..n).map(|i| s[i] * scale).collect(), evd.U().to_owned()))
}

/// Largest entry of |XᵀY − I| (X = Y: `identity`) or |XᵀY| (X ≠ Y) for the M-orthogonality check,
/// with Y = M·X or M·(another block).
pub(super) fn gram_deviation(x: MatRef<'_, f64>, y: MatRef<'_, f64>, identity: bool) -> f64 {
    let g = x.transpose() * y;
    let mut worst = 0.0f64;
    for j in 0..g.ncols() {
        for i in 0..g.nrows() {
            let target = if identity && i == j { 1.0 } else { 0.0 };
            worst = worst.max((g[(i, j)] - target).abs());
        }
    }
    worst
}

/// M-orthonormalise the columns of `r` (with `mr` = M·r) among themselves: the eigen-decomposition of
/// their M-Gram matrix, directions below `drop` of `reference` (an M-norm² of the block before it was
/// orthogonalised against the earlier blocks) dropped. Returns the new block and M times it (empty when
/// nothing is left).
pub(super) fn orthonormalise_block(
    r: MatRef<'_, f64>,
    mr: MatRef<'_, f64>,
    reference: f64,
) -> Result<(Mat<f64>, Mat<f64>)> {
    let g = r.transpose() * mr;
    let (d, q) = eigen(g.as_ref(), "the M-Gram matrix of a Krylov block")?;
    let keep: Vec<usize> = (0..d.len()).filter(|&i| d[i] > 1e-10 * reference).collect();
    let scale = Mat::from_fn(q.nrows(), keep.len(), |i, j| {
        q[(i, keep[j])] / d[keep[j]].sqrt()
    });
    Ok((r * scale.as_ref(), mr * scale.as_ref()))
}

//! The checks a matrix meant to be symmetric gets before it is factorised: its largest |a_ij|, its
//! largest |a_ij − a_ji| and its non-finite values, in one pass over canonical CSC arrays (the full
//! matrix, both triangles), without forming Aᵀ.
//!
//! Columns are visited in order; each strictly lower entry (i, j) finds its mirror (j, i) in column
//! i through a cursor over that column's strictly upper entries, which the visits reach in the order
//! of their rows. An entry whose mirror is not stored counts against 0, as in max|A − Aᵀ| of the two
//! matrices.

use crate::error::{HbrError, Result};
use crate::sparse::pattern::{check_csc, Index};

/// What [`symmetry_report`] found.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SymmetryReport {
    /// max |a_ij| over the stored values (finite ones).
    pub max_abs: f64,
    /// max |a_ij − a_ji| over the stored entries, a missing mirror counting as 0.
    pub max_asym: f64,
    /// How many stored values are NaN or ±∞.
    pub non_finite: usize,
}

/// The report of the n × n CSC matrix (`col_ptr`, `row_idx`, `values`: canonical, i.e. row indices
/// strictly increasing within each column). Any other pattern is an error naming what is wrong.
pub fn symmetry_report<I: Index, J: Index>(
    n: usize,
    col_ptr: &[I],
    row_idx: &[J],
    values: &[f64],
) -> Result<SymmetryReport> {
    if col_ptr.len() != n + 1 || row_idx.len() != values.len() {
        return Err(HbrError::shape(
            "indptr / indices / data",
            format!("{} pointers and as many indices as values", n + 1),
            format!(
                "{} pointers, {} indices, {} values",
                col_ptr.len(),
                row_idx.len(),
                values.len()
            ),
        ));
    }
    let nnz = row_idx.len();
    let cp: Vec<usize> = col_ptr
        .iter()
        .map(|&v| usize::try_from(v.wide()).unwrap_or(usize::MAX))
        .collect();
    // The pattern first, so that the scan below can read every index as it is.
    check_csc(n, &cp, row_idx)?;
    // Two halves of the mirror columns, one a thread (each has its own cursors; maxima and counts
    // do not depend on the split). The split balances the entries below the diagonal.
    let mid = if nnz >= 1 << 16 {
        cp.partition_point(|&p| p < nnz / 2).min(n)
    } else {
        n
    };
    let (lo, hi) = cursor_halves(&cp, mid);
    let scan =
        |(first, mut cur): (usize, Vec<usize>)| mirror_scan(first, &mut cur, &cp, row_idx, values);
    let (a, b) = if mid < n {
        rayon::join(|| scan(lo), || scan(hi))
    } else {
        (scan(lo), (0.0, 0.0, 0))
    };
    let (max_abs, mut max_asym, non_finite) = (a.0.max(b.0), a.1.max(b.1), a.2 + b.2);
    // A non-finite mirror leaves |a − b| non-finite: such matrices are refused for that anyway.
    if max_asym.is_nan() {
        max_asym = f64::INFINITY;
    }
    Ok(SymmetryReport {
        max_abs,
        max_asym,
        non_finite,
    })
}

/// The cursors of mirror columns 0..mid and mid..n (each column's first entry), with their first
/// column.
fn cursor_halves(cp: &[usize], mid: usize) -> ((usize, Vec<usize>), (usize, Vec<usize>)) {
    let n = cp.len() - 1;
    ((0, cp[..mid].to_vec()), (mid, cp[mid..n].to_vec()))
}

/// For the mirror columns first..first + cursor.len(): max|a| and the non-finite count over their own
/// values, and max|a_ij − a_ji| over their entries off the diagonal (each lower entry (i, j) of any
/// column j met with its mirror (j, i) in column i through `cursor[i − first]`, then the upper entries
/// no lower entry reached). The pattern is canonical (checked by the caller).
fn mirror_scan<J: Index>(
    first: usize,
    cursor: &mut [usize],
    cp: &[usize],
    row_idx: &[J],
    values: &[f64],
) -> (f64, f64, usize) {
    let end = first + cursor.len();
    let row = |p: usize| row_idx[p].wide() as usize;
    let (mut max_abs, mut max_asym, mut non_finite) = (0.0f64, 0.0f64, 0usize);
    for v in &values[cp[first]..cp[end]] {
        if v.is_finite() {
            max_abs = max_abs.max(v.abs());
        } else {
            non_finite += 1;
        }
    }
    // Lower entries (i, j) with i in first..end lie in columns j < end.
    for j in 0..end {
        for p in cp[j]..cp[j + 1] {
            let i = row(p);
            if i <= j || i < first {
                continue; // the diagonal, an upper entry (met from its mirror's column), another half's
            }
            if i >= end {
                break; // rows increase: the rest of the column is beyond this half
            }
            let v = values[p];
            // Its mirror (j, i) is column i's next upper entry.
            loop {
                let c = cursor[i - first];
                let r = if c < cp[i + 1] { row(c) } else { usize::MAX };
                if r < j {
                    // An upper entry (r, i) whose mirror (i, r) column r did not have.
                    max_asym = max_asym.max((values[c]).abs());
                    cursor[i - first] += 1;
                } else if r == j {
                    max_asym = max_asym.max((v - values[c]).abs());
                    cursor[i - first] += 1;
                    break;
                } else {
                    max_asym = max_asym.max(v.abs()); // no mirror stored
                    break;
                }
            }
        }
    }
    // Upper entries no lower entry reached: their mirrors are not stored.
    for i in first..end {
        for c in cursor[i - first]..cp[i + 1] {
            if row(c) >= i {
                break;
            }
            max_asym = max_asym.max(values[c].abs());
        }
    }
    (max_abs, max_asym, non_finite)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Dense n × n as canonical CSC (zeros not stored).
    fn csc(n: usize, a: &[f64]) -> (Vec<usize>, Vec<usize>, Vec<f64>) {
        let (mut cp, mut ri, mut v) = (vec![0], Vec::new(), Vec::new());
        for j in 0..n {
            for i in 0..n {
                if a[i * n + j] != 0.0 {
                    ri.push(i);
                    v.push(a[i * n + j]);
                }
            }
            cp.push(ri.len());
        }
        (cp, ri, v)
    }

    /// Against max|A − Aᵀ| and max|A| formed densely, on random patterns: symmetric, symmetric
    /// values perturbed, entries with no mirror above and below the diagonal.
    #[test]
    fn report_equals_the_dense_differences() {
        let mut next = crate::test_util::uniform(3);
        let mut asymmetric = 0;
        for case in 0..60 {
            let n = 1 + case % 9;
            let mut a = vec![0.0; n * n];
            for i in 0..n {
                for j in 0..=i {
                    if i == j || next() > 0.0 {
                        let v = 10.0 * next();
                        a[i * n + j] = v;
                        a[j * n + i] = v;
                    }
                }
            }
            if case % 3 == 1 {
                let k = (case * 7) % (n * n);
                a[k] += 1e-3 * (1.0 + next().abs());
            }
            if case % 3 == 2 {
                let k = (case * 5) % (n * n);
                let (i, j) = (k / n, k % n);
                if i != j {
                    a[i * n + j] = 0.0; // its mirror stays: one entry without a partner
                }
            }
            let (cp, ri, v) = csc(n, &a);
            let got = symmetry_report(n, &cp, &ri, &v).unwrap();
            let (mut asym, mut big) = (0.0f64, 0.0f64);
            for i in 0..n {
                for j in 0..n {
                    asym = asym.max((a[i * n + j] - a[j * n + i]).abs());
                    big = big.max(a[i * n + j].abs());
                }
            }
            assert_eq!(got.max_asym, asym, "case {case}");
            asymmetric += usize::from(asym > 0.0);
            assert_eq!(got.max_abs, big, "case {case}");
            assert_eq!(got.non_finite, 0);
        }
        // Both kinds were met: symmetric matrices and asymmetric ones.
        assert!(
            (15..=45).contains(&asymmetric),
            "{asymmetric} of 60 asymmetric"
        );
    }

    /// A grid matrix large enough for the two-thread scan (both halves meet entries of the other's
    /// columns): symmetric as made, then one value changed in each half, one mirror dropped, and
    /// with int32 indices; against max|A − Aᵀ| found entry by entry with a binary search.
    #[test]
    fn two_halves_give_the_whole_matrix_report() {
        let g = crate::sparse::grid::grid_problem(12, 10, 8, 5, 0.0);
        let a = g.a.as_ref();
        let n = a.ncols();
        let cp: Vec<usize> = a.symbolic().col_ptr().to_vec();
        let mut ri: Vec<usize> = a.symbolic().row_idx().to_vec();
        let mut v: Vec<f64> = a.val().to_vec();
        assert!(
            ri.len() >= 1 << 16,
            "{} entries: the scan would not split",
            ri.len()
        );
        let oracle = |ri: &[usize], v: &[f64]| {
            let mut m = 0.0f64;
            for j in 0..n {
                for p in cp[j]..cp[j + 1] {
                    let i = ri[p];
                    let col = &ri[cp[i]..cp[i + 1]];
                    let w = col.binary_search(&j).map_or(0.0, |k| v[cp[i] + k]);
                    m = m.max((v[p] - w).abs());
                }
            }
            m
        };
        let r = symmetry_report(n, &cp, &ri, &v).unwrap();
        assert_eq!(r.max_asym, oracle(&ri, &v));
        assert!(r.max_asym <= 1e-12 * r.max_abs);
        // Off-diagonal entries in an early and a late column perturbed, and one set to an explicit
        // zero (its mirror keeps its value).
        for (col, k, dv) in [(3usize, 1usize, 0.25), (n - 5, 0, -0.5)] {
            let p = cp[col] + k;
            assert_ne!(ri[p], col);
            v[p] += dv;
        }
        let p = cp[n / 2] + 2;
        v[p] = 0.0;
        let r = symmetry_report(n, &cp, &ri, &v).unwrap();
        assert_eq!(r.max_asym, oracle(&ri, &v));
        assert!(r.max_asym >= 0.5);
        let ri32: Vec<i32> = ri.iter().map(|&x| x as i32).collect();
        assert_eq!(symmetry_report(n, &cp, &ri32, &v).unwrap(), r);
        // A pattern asymmetric in structure: the last column's first entry moved one row up (still
        // sorted: it is the column's first), so it and its former mirror have no partner.
        let p = cp[n - 1];
        assert!(ri[p] > 0);
        ri[p] -= 1;
        let r = symmetry_report(n, &cp, &ri, &v).unwrap();
        assert_eq!(r.max_asym, oracle(&ri, &v));
        assert!(r.max_asym >= v[p].abs());
    }

    #[test]
    fn non_finite_values_and_bad_patterns_are_reported() {
        let (cp, ri, mut v) = csc(2, &[4.0, 1.0, 1.0, 3.0]);
        v[1] = f64::NAN;
        let r = symmetry_report(2, &cp, &ri, &v).unwrap();
        assert_eq!((r.non_finite, r.max_abs), (1, 4.0));
        // Unsorted rows in a column, an index out of range, a decreasing indptr, a negative index.
        let e = symmetry_report(2, &[0usize, 2, 3], &[1usize, 0, 1], &[1.0; 3]).unwrap_err();
        assert!(e.to_string().contains("column 0"), "{e}");
        let e = symmetry_report(2, &[0usize, 1, 2], &[0usize, 2], &[1.0; 2]).unwrap_err();
        assert!(e.to_string().contains("out of 0..2"), "{e}");
        assert!(symmetry_report(2, &[0usize, 2, 1], &[0usize, 1], &[1.0; 2]).is_err());
        assert!(symmetry_report(1, &[0i64, 1], &[-1i64], &[1.0]).is_err());
    }
}

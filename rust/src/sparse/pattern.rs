//! The check of a CSC pattern as it arrives (from Python, scipy's int32 or int64 indices): canonical
//! (column pointers rising from 0 to nnz, row indices in range and strictly increasing within each
//! column), since faer panics on a malformed one and the scans over it index without checks.

use crate::error::{HbrError, Result};

/// An index type of CSC arrays as they arrive (scipy's int32, int64, usize).
pub trait Index: Copy + Send + Sync {
    /// The value as i64 (exact for every index type here; a usize beyond i64 reads as i64::MAX).
    fn wide(self) -> i64;
}
impl Index for i32 {
    fn wide(self) -> i64 {
        self.into()
    }
}
impl Index for i64 {
    fn wide(self) -> i64 {
        self
    }
}
impl Index for usize {
    fn wide(self) -> i64 {
        i64::try_from(self).unwrap_or(i64::MAX)
    }
}

/// Err naming the array and what is wrong unless (`indptr`, `indices`) is a canonical n × n pattern.
/// The pointers are checked whole before any column is read.
pub fn check_csc<J: Index>(n: usize, indptr: &[usize], indices: &[J]) -> Result<()> {
    if indptr.len() != n + 1 {
        return Err(HbrError::shape(
            "indptr",
            format!("length {}", n + 1),
            format!("length {}", indptr.len()),
        ));
    }
    if indptr[0] != 0 || indptr[n] != indices.len() {
        return Err(HbrError::invalid(
            "indptr",
            format!(
                "must start at 0 and end at nnz = {} (got {} .. {})",
                indices.len(),
                indptr[0],
                indptr[n]
            ),
        ));
    }
    if let Some(j) = (0..n).find(|&j| indptr[j + 1] < indptr[j]) {
        return Err(HbrError::invalid(
            "indptr",
            format!("decreases at column {j}; it must be non-decreasing"),
        ));
    }
    for j in 0..n {
        let mut prev = -1i64;
        for i in indices[indptr[j]..indptr[j + 1]].iter().map(|i| i.wide()) {
            if i <= prev || i >= n as i64 {
                return Err(HbrError::invalid(
                    "indices",
                    format!("column {j} has row indices that are out of 0..{n} or not strictly increasing"),
                ));
            }
            prev = i;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Each malformed pattern is refused with what is wrong, for usize and int32 indices, and a
    /// pointer that jumps past nnz before it decreases is refused, not read beyond the indices.
    #[test]
    fn malformed_patterns_are_refused() {
        assert!(check_csc(2, &[0, 1, 2], &[0usize, 1]).is_ok());
        assert!(check_csc(2, &[0, 1, 2], &[0i32, 1]).is_ok());
        for (ip, ix, what) in [
            (vec![0, 1], vec![0usize], "length 3"),
            (vec![1, 1, 2], vec![0, 1], "must start at 0"),
            (vec![0, 9, 2], vec![0, 1], "decreases at column 1"),
            (vec![0, 1, 2], vec![0, 2], "out of 0..2"),
            (vec![0, 2, 2], vec![1, 0], "column 0"),
            (vec![0, 2, 2], vec![1, 1], "column 0"),
        ] {
            let e = check_csc(2, &ip, &ix).unwrap_err().to_string();
            assert!(e.contains(what), "{e}");
        }
        let e = check_csc(1, &[0, 1], &[-1i32]).unwrap_err().to_string();
        assert!(e.contains("out of 0..1"), "{e}");
    }
}

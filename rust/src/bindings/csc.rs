//! The one reader of sparse matrices that arrive from Python as CSC arrays (indptr, indices, data):
//! indices converted and the pattern checked to be canonical (`sparse::pattern::check_csc`) before
//! faer sees it, since faer panics on a malformed one.

use faer::sparse::{SparseColMat, SparseColMatRef, SymbolicSparseColMat, SymbolicSparseColMatRef};
use numpy::ndarray::ArrayView1;
use numpy::{PyReadonlyArray1, PyUntypedArrayMethods};
use pyo3::prelude::*;

use crate::buffer::{Buffer, IndexBuffer};
use crate::error::{HbrError, Result};
use crate::sparse::pattern::check_csc;

/// An index array from numpy, int64 or int32 (scipy's sparse matrices keep int32 indices below 2³¹
/// entries: taken as they are, without a converted copy in Python).
#[derive(FromPyObject)]
pub(crate) enum IndexArray<'py> {
    I64(PyReadonlyArray1<'py, i64>),
    I32(PyReadonlyArray1<'py, i32>),
}

impl IndexArray<'_> {
    pub(crate) fn len(&self) -> usize {
        match self {
            IndexArray::I64(a) => a.len(),
            IndexArray::I32(a) => a.len(),
        }
    }

    /// The indices as usize into `out` (of the array's length); an error naming `name` and the first
    /// negative entry if there is one.
    pub(crate) fn convert(&self, name: &str, out: &mut [usize]) -> Result<()> {
        fn body<T: Copy + Into<i64>>(
            name: &str,
            a: ArrayView1<'_, T>,
            out: &mut [usize],
        ) -> Result<()> {
            // One pass that converts and keeps the smallest value (no branch a value), then the
            // first negative entry looked up only when there is one.
            let mut least = 0i64;
            let mut put = |(o, v): (&mut usize, i64)| {
                least = least.min(v);
                *o = v as usize;
            };
            match a.as_slice() {
                Some(s) => out
                    .iter_mut()
                    .zip(s.iter().map(|&v| v.into()))
                    .for_each(&mut put),
                None => out
                    .iter_mut()
                    .zip(a.iter().map(|&v| v.into()))
                    .for_each(&mut put),
            }
            if least < 0 {
                let (k, v) = a
                    .iter()
                    .map(|&v| v.into())
                    .enumerate()
                    .find(|&(_, v)| v < 0)
                    .expect("a negative entry was seen");
                return Err(HbrError::invalid(
                    name,
                    format!("entry {k} is {v}; indices must be non-negative"),
                ));
            }
            Ok(())
        }
        match self {
            IndexArray::I64(a) => body(name, a.as_array(), out),
            IndexArray::I32(a) => body(name, a.as_array(), out),
        }
    }

    /// A large index array (a pattern's row indices) as usize in a huge-page buffer
    /// ([`IndexArray::convert`]).
    pub(crate) fn to_buffer(&self, name: &str) -> Result<IndexBuffer> {
        let mut out = IndexBuffer::for_overwrite(self.len());
        self.convert(name, out.as_mut_slice())?;
        Ok(out)
    }
}

/// A small index array (an indptr, a permutation) as usize ([`IndexArray::convert`]).
pub(crate) fn to_usize(name: &str, a: &IndexArray<'_>) -> Result<Vec<usize>> {
    let mut out = vec![0; a.len()];
    a.convert(name, &mut out)?;
    Ok(out)
}

/// CSC arrays read from numpy: indices converted to usize, values copied (with the GIL; the checks and
/// what uses them can run without it), the large ones into huge-page buffers.
pub(crate) struct CscArrays {
    pub(crate) indptr: Vec<usize>,
    pub(crate) indices: IndexBuffer,
    pub(crate) data: Buffer,
}

impl CscArrays {
    /// `prefix` names the arrays in errors ("" → "indptr", "K." → "K.indptr").
    pub(crate) fn read(
        prefix: &str,
        indptr: &IndexArray<'_>,
        indices: &IndexArray<'_>,
        data: &PyReadonlyArray1<'_, f64>,
    ) -> Result<Self> {
        let ix = indices.to_buffer(&format!("{prefix}indices"))?;
        let mut values = Buffer::for_overwrite(data.len());
        let (to, from) = (values.as_mut_slice(), data.as_array());
        match from.as_slice() {
            Some(s) => to.copy_from_slice(s),
            None => to.iter_mut().zip(from.iter()).for_each(|(t, &f)| *t = f),
        }
        Ok(CscArrays {
            indptr: to_usize(&format!("{prefix}indptr"), indptr)?,
            indices: ix,
            data: values,
        })
    }

    /// One value per stored entry (`prefix` as in [`CscArrays::read`]).
    pub(crate) fn check_values(&self, prefix: &str) -> Result<()> {
        let (nv, ni) = (self.data.as_slice().len(), self.indices.as_slice().len());
        if nv != ni {
            return Err(HbrError::shape(
                format!("{prefix}data"),
                format!("length {ni}"),
                format!("length {nv}"),
            ));
        }
        Ok(())
    }

    /// The n × n matrix, its pattern and values checked ([`check_csc`], [`CscArrays::check_values`]).
    pub(crate) fn matrix(&self, n: usize) -> Result<SparseColMatRef<'_, usize, f64>> {
        let indices = self.indices.as_slice();
        check_csc(n, &self.indptr, indices)?;
        self.check_values("")?;
        let sym = SymbolicSparseColMatRef::new_checked(n, n, &self.indptr, None, indices);
        Ok(SparseColMatRef::new(sym, self.data.as_slice()))
    }
}

/// An n × n matrix from CSC arrays, checked (`name` is what the error messages call it), owned (the
/// flexible road keeps its matrices).
pub(crate) fn csc_matrix(
    name: &str,
    n: usize,
    indptr: &IndexArray<'_>,
    indices: &IndexArray<'_>,
    data: &PyReadonlyArray1<'_, f64>,
) -> Result<SparseColMat<usize, f64>> {
    let prefix = format!("{name}.");
    let a = CscArrays::read(&prefix, indptr, indices, data)?;
    check_csc(n, &a.indptr, a.indices.as_slice())
        .map_err(|e| HbrError::invalid(name, e.to_string()))?;
    a.check_values(&prefix)?;
    let sym =
        SymbolicSparseColMat::new_checked(n, n, a.indptr, None, a.indices.as_slice().to_vec());
    Ok(SparseColMat::new(sym, a.data.as_slice().to_vec()))
}

//! Bindings of [`crate::sparse`]: geometric nested dissection, symbolic analysis, numeric factor.
//! Matrices arrive as CSC arrays (indptr, indices, data) of the full symmetric matrix, checked here
//! (canonical CSC: sorted, no duplicates); python/hbr/linalg.py checks symmetry and values.

use std::sync::Arc;

use faer::sparse::SymbolicSparseColMatRef;
use faer::{MatMut, Par};
use numpy::ndarray::Array2;
use numpy::{
    IntoPyArray, PyArray1, PyArray2, PyReadonlyArray1, PyReadonlyArray2, PyUntypedArrayMethods,
};
use pyo3::prelude::*;

use super::csc::{to_usize, CscArrays, IndexArray};
use super::to_py;
use crate::error::HbrError;
use crate::sparse::cholesky::{Factor, SparseCholesky, Symbolic};
use crate::sparse::ordering::{geometric_nested_dissection_checked, Ordering};
use crate::sparse::pattern::check_csc;

/// The solver settings every binding uses: rayon's threads or one, and an optional memory budget.
pub(crate) fn settings(parallel: bool, memory_limit: Option<usize>) -> SparseCholesky {
    let mut s = SparseCholesky::new(if parallel { Par::rayon(0) } else { Par::Seq });
    s.memory_limit = memory_limit;
    s
}

/// nested_dissection(node_xyz (N, 3) float64, dof_node (n,) int64) -> perm (n,) int64, perm[new] = old.
#[pyfunction]
fn nested_dissection<'py>(
    py: Python<'py>,
    node_xyz: PyReadonlyArray2<'py, f64>,
    dof_node: IndexArray<'py>,
) -> PyResult<Bound<'py, PyArray1<i64>>> {
    let shape = node_xyz.shape();
    if shape[1] != 3 {
        return Err(to_py(HbrError::shape(
            "node_xyz",
            "(N, 3)",
            format!("({}, {})", shape[0], shape[1]),
        )));
    }
    let xyz: Vec<[f64; 3]> = node_xyz
        .as_array()
        .rows()
        .into_iter()
        .map(|r| [r[0], r[1], r[2]])
        .collect();
    let dn = to_usize("dof_node", &dof_node).map_err(to_py)?;
    let perm = py
        .detach(|| geometric_nested_dissection_checked(&xyz, &dn))
        .map_err(to_py)?;
    Ok(PyArray1::from_vec(
        py,
        perm.into_iter().map(|p| p as i64).collect(),
    ))
}

/// The symbolic analysis of a sparsity pattern (ordering, structure of L, estimates): what it found, as
/// read-only attributes fixed when it was made (`n_factorizations` counts on).
#[pyclass(module = "hbr._core", frozen)]
struct SparseSymbolic {
    #[pyo3(get)]
    n: usize,
    #[pyo3(get)]
    nnz_l: usize,
    #[pyo3(get)]
    len_val: usize,
    #[pyo3(get)]
    flops: f64,
    #[pyo3(get)]
    memory_bytes: usize,
    #[pyo3(get)]
    supernodal: bool,
    #[pyo3(get)]
    n_supernodes: usize,
    #[pyo3(get)]
    ordering: &'static str,
    #[pyo3(get)]
    id: u64,
    #[pyo3(get)]
    analyse_s: f64,
    #[pyo3(get)]
    parallel: bool,
    inner: Arc<Symbolic>,
    settings: SparseCholesky,
}

impl SparseSymbolic {
    fn new(inner: Arc<Symbolic>, settings: SparseCholesky) -> Self {
        SparseSymbolic {
            n: inner.n(),
            nnz_l: inner.nnz_l(),
            len_val: inner.len_val(),
            flops: inner.flops(),
            memory_bytes: inner.memory_bytes(),
            supernodal: inner.supernodal(),
            n_supernodes: inner.n_supernodes(),
            ordering: inner.ordering(),
            id: inner.id(),
            analyse_s: inner.analyse_seconds(),
            parallel: !matches!(settings.par, Par::Seq),
            inner,
            settings,
        }
    }
}

#[pymethods]
impl SparseSymbolic {
    #[getter]
    fn n_factorizations(&self) -> usize {
        self.inner.n_factorizations()
    }
    #[getter]
    fn perm<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<i64>> {
        PyArray1::from_vec(
            py,
            self.inner.perm().into_iter().map(|p| p as i64).collect(),
        )
    }
}

/// analyse(indptr, indices, n, ordering, perm, parallel, memory_limit) -> SparseSymbolic.
/// ordering: "amd" | "natural" | "nd" | "custom" ("nd"/"custom" need perm).
#[pyfunction]
#[pyo3(signature = (indptr, indices, n, ordering, perm=None, parallel=true, memory_limit=None))]
#[allow(clippy::too_many_arguments)]
fn analyse<'py>(
    py: Python<'py>,
    indptr: IndexArray<'py>,
    indices: IndexArray<'py>,
    n: usize,
    ordering: &str,
    perm: Option<IndexArray<'py>>,
    parallel: bool,
    memory_limit: Option<usize>,
) -> PyResult<SparseSymbolic> {
    let ip = to_usize("indptr", &indptr).map_err(to_py)?;
    let ix = indices.to_buffer("indices").map_err(to_py)?;
    let ix = ix.as_slice();
    check_csc(n, &ip, ix).map_err(to_py)?;
    let perm = match &perm {
        Some(p) => Some(to_usize("perm", p).map_err(to_py)?),
        None => None,
    };
    let ord = match (ordering, perm) {
        ("amd", None) => Ordering::Amd,
        ("natural", None) => Ordering::Natural,
        ("nd", Some(p)) => Ordering::NestedDissection(p),
        ("custom", Some(p)) => Ordering::Custom(p),
        (o, p) => {
            return Err(to_py(HbrError::invalid(
                "ordering",
                format!(
                "{o:?} with{} a permutation; allowed: 'amd' or 'natural' without, 'nd' or 'custom' with one",
                if p.is_some() { "" } else { "out" }
            ),
            )))
        }
    };
    let s = settings(parallel, memory_limit);
    let inner = py
        .detach(|| {
            let pat = SymbolicSparseColMatRef::new_checked(n, n, &ip, None, ix);
            s.analyse(pat, &ord)
        })
        .map_err(to_py)?;
    Ok(SparseSymbolic::new(inner, s))
}

/// symmetry_report(n, indptr, indices, data) -> (max|a_ij|, max|a_ij − a_ji|, non-finite count) of a
/// canonical n × n CSC matrix (both triangles), read where it is (the GIL held).
#[pyfunction]
fn symmetry_report<'py>(
    n: usize,
    indptr: IndexArray<'py>,
    indices: IndexArray<'py>,
    data: PyReadonlyArray1<'py, f64>,
) -> PyResult<(f64, f64, usize)> {
    let ip = to_usize("indptr", &indptr).map_err(to_py)?;
    let copied: Vec<f64>;
    let values = match data.as_slice() {
        Ok(v) => v,
        Err(_) => {
            copied = data.as_array().to_vec();
            &copied
        }
    };
    let r = match &indices {
        IndexArray::I32(a) if a.as_slice().is_ok() => {
            crate::sparse::symmetry::symmetry_report(n, &ip, a.as_slice()?, values)
        }
        IndexArray::I64(a) if a.as_slice().is_ok() => {
            crate::sparse::symmetry::symmetry_report(n, &ip, a.as_slice()?, values)
        }
        other => {
            let ix = to_usize("indices", other).map_err(to_py)?;
            crate::sparse::symmetry::symmetry_report(n, &ip, &ix, values)
        }
    }
    .map_err(to_py)?;
    Ok((r.max_abs, r.max_asym, r.non_finite))
}

/// A numeric Cholesky factor.
#[pyclass(module = "hbr._core")]
struct CholeskyFactor {
    inner: Factor,
}

/// factorize(symbolic, indptr, indices, data) -> CholeskyFactor (numeric phase + residual check).
#[pyfunction]
fn factorize<'py>(
    py: Python<'py>,
    symbolic: &SparseSymbolic,
    indptr: IndexArray<'py>,
    indices: IndexArray<'py>,
    data: PyReadonlyArray1<'py, f64>,
) -> PyResult<CholeskyFactor> {
    let sym = Arc::clone(&symbolic.inner);
    let s = symbolic.settings;
    // Conversions hold the GIL (they read numpy arrays); the factorisation does not.
    let a = CscArrays::read("", &indptr, &indices, &data).map_err(to_py)?;
    let inner = py
        .detach(|| s.factorize(&sym, a.matrix(sym.n())?))
        .map_err(to_py)?;
    Ok(CholeskyFactor { inner })
}

#[pymethods]
impl CholeskyFactor {
    /// refactor(indptr, indices, data): new values on the analysed pattern, symbolic part reused.
    fn refactor<'py>(
        &mut self,
        py: Python<'py>,
        indptr: IndexArray<'py>,
        indices: IndexArray<'py>,
        data: PyReadonlyArray1<'py, f64>,
    ) -> PyResult<()> {
        let n = self.inner.symbolic().n();
        let inner = &mut self.inner;
        let a = CscArrays::read("", &indptr, &indices, &data).map_err(to_py)?;
        py.detach(|| inner.refactor(a.matrix(n)?)).map_err(to_py)
    }

    /// solve_vec(b) -> x for one right-hand side b of shape (n,); `solve_mat` takes (n, k).
    fn solve_vec<'py>(
        &self,
        py: Python<'py>,
        b: PyReadonlyArray1<'py, f64>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let mut x: Vec<f64> = b.as_array().iter().copied().collect();
        let f = &self.inner;
        py.detach(|| f.solve_in_place(&mut x)).map_err(to_py)?;
        Ok(PyArray1::from_vec(py, x))
    }

    fn solve_mat<'py>(
        &self,
        py: Python<'py>,
        b: PyReadonlyArray2<'py, f64>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let (n, k) = (b.shape()[0], b.shape()[1]);
        // Column-major copy for faer.
        let bv = b.as_array();
        let mut x = vec![0.0; n * k];
        for c in 0..k {
            for i in 0..n {
                x[c * n + i] = bv[(i, c)];
            }
        }
        let f = &self.inner;
        py.detach(|| f.solve_many(MatMut::from_column_major_slice_mut(&mut x, n, k)))
            .map_err(to_py)?;
        let mut out = Array2::<f64>::zeros((n, k));
        for c in 0..k {
            for i in 0..n {
                out[(i, c)] = x[c * n + i];
            }
        }
        Ok(out.into_pyarray(py))
    }

    #[getter]
    fn residual(&self) -> f64 {
        self.inner.residual()
    }
    #[getter]
    fn factor_s(&self) -> f64 {
        self.inner.factor_seconds()
    }
    /// "faer-sequential", "faer-parallel" or "tree-parallel".
    #[getter]
    fn numeric_path(&self) -> &'static str {
        self.inner.numeric_path()
    }
    #[getter]
    fn symbolic(&self) -> SparseSymbolic {
        SparseSymbolic::new(Arc::clone(self.inner.symbolic()), self.inner.settings())
    }
}

/// grid_test_problem(nx, ny, nz, seed, shift) -> (indptr, indices, data, node_xyz): the synthetic SPD
/// 27-point 3-DOF matrix of crate::sparse::grid (node spacing 1 m, DOF 3 * node + component).
#[pyfunction]
#[pyo3(signature = (nx, ny, nz, seed=0, shift=0.0))]
#[allow(clippy::type_complexity)]
fn grid_test_problem<'py>(
    py: Python<'py>,
    nx: usize,
    ny: usize,
    nz: usize,
    seed: u64,
    shift: f64,
) -> PyResult<(
    Bound<'py, PyArray1<i64>>,
    Bound<'py, PyArray1<i64>>,
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray2<f64>>,
)> {
    if nx == 0 || ny == 0 || nz == 0 {
        return Err(to_py(HbrError::invalid(
            "nx, ny, nz",
            format!("must be >= 1; got {nx}, {ny}, {nz}"),
        )));
    }
    let p = py.detach(|| crate::sparse::grid::grid_problem(nx, ny, nz, seed, shift));
    let a = p.a.as_ref();
    let ip: Vec<i64> = a.symbolic().col_ptr().iter().map(|&v| v as i64).collect();
    let ix: Vec<i64> = a.symbolic().row_idx().iter().map(|&v| v as i64).collect();
    let data = a.val().to_vec();
    let xyz = Array2::from_shape_fn((p.node_xyz.len(), 3), |(i, c)| p.node_xyz[i][c]);
    Ok((
        PyArray1::from_vec(py, ip),
        PyArray1::from_vec(py, ix),
        PyArray1::from_vec(py, data),
        xyz.into_pyarray(py),
    ))
}

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<SparseSymbolic>()?;
    m.add_class::<CholeskyFactor>()?;
    m.add_function(wrap_pyfunction!(nested_dissection, m)?)?;
    m.add_function(wrap_pyfunction!(analyse, m)?)?;
    m.add_function(wrap_pyfunction!(factorize, m)?)?;
    m.add_function(wrap_pyfunction!(symmetry_report, m)?)?;
    m.add_function(wrap_pyfunction!(grid_test_problem, m)?)?;
    Ok(())
}

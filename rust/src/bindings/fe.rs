//! Bindings of the FE road model (`hbr._core.FeModel`). Thin: arrays in and out, GIL released around
//! assembly. Its matrices are factorised through the one factor class of `bindings/sparse.rs`
//! (`hbr.linalg.cholesky`).

use numpy::{PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

use super::to_py;
use crate::fe::assembly::NONE;
use crate::fe::model::assembly_memory_estimate;
use crate::fe::{rayleigh_coefficients, ElementKind, FeModel, Material, ModelSpec, Patch, Which};
use crate::memory::available_bytes;

fn kind_of(s: &str) -> PyResult<ElementKind> {
    match s {
        "hex8" => Ok(ElementKind::Hex8),
        "hex20" => Ok(ElementKind::Hex20),
        _ => Err(PyValueError::new_err(format!(
            "element: expected 'hex8' or 'hex20', got {s:?}"
        ))),
    }
}

fn as_i64(v: usize) -> i64 {
    if v == NONE {
        -1
    } else {
        v as i64
    }
}

fn mat2<'py, T: numpy::Element + Copy>(
    py: Python<'py>,
    v: Vec<T>,
    cols: usize,
) -> PyResult<Bound<'py, PyArray2<T>>> {
    let rows = v.len().checked_div(cols).unwrap_or(0);
    PyArray1::from_vec(py, v).reshape([rows, cols])
}

/// The assembled road model on a structured grid (see rust/src/fe/model.rs).
#[pyclass(name = "FeModel", module = "hbr._core", frozen)]
pub struct PyFeModel {
    pub(crate) inner: FeModel,
}

#[pymethods]
impl PyFeModel {
    /// FeModel(element, x_lines, y_lines, z_lines, cell_layer, materials, interfaces, constraints, absorbing)
    ///
    /// materials: (n_layers, 5) array of E (Pa), nu, rho (kg/m³), a0 (1/s), a1 (s);
    /// interfaces: list of (z-plane index, k_s in N/m³); constraints: (6, 3) bool; absorbing: (6,) bool.
    #[new]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        element: &str,
        x_lines: PyReadonlyArray1<'_, f64>,
        y_lines: PyReadonlyArray1<'_, f64>,
        z_lines: PyReadonlyArray1<'_, f64>,
        cell_layer: Vec<usize>,
        materials: PyReadonlyArray2<'_, f64>,
        interfaces: Vec<(usize, f64)>,
        constraints: PyReadonlyArray2<'_, bool>,
        absorbing: Vec<bool>,
    ) -> PyResult<Self> {
        let kind = kind_of(element)?;
        let m = materials.as_array();
        if m.ncols() != 5 {
            return Err(PyValueError::new_err(
                "materials: expected shape (n_layers, 5)",
            ));
        }
        let materials: Vec<Material> = m
            .rows()
            .into_iter()
            .map(|r| Material {
                e: r[0],
                nu: r[1],
                rho: r[2],
                a0: r[3],
                a1: r[4],
            })
            .collect();
        let c = constraints.as_array();
        if c.shape() != [6, 3] || absorbing.len() != 6 {
            return Err(PyValueError::new_err(
                "constraints: expected (6, 3) bools; absorbing: 6 bools",
            ));
        }
        let mut cons = [[false; 3]; 6];
        for f in 0..6 {
            for d in 0..3 {
                cons[f][d] = c[[f, d]];
            }
        }
        let mut abs = [false; 6];
        abs.copy_from_slice(&absorbing);
        let spec = ModelSpec {
            kind,
            xs: x_lines.as_slice()?.to_vec(),
            ys: y_lines.as_slice()?.to_vec(),
            zs: z_lines.as_slice()?.to_vec(),
            cell_layer,
            materials,
            interfaces,
            constraints: cons,
            absorbing: abs,
        };
        let inner = py.detach(|| FeModel::new(spec)).map_err(to_py)?;
        Ok(PyFeModel { inner })
    }

    #[getter]
    fn n_free(&self) -> usize {
        self.inner.n_free()
    }
    #[getter]
    fn nnz(&self) -> usize {
        self.inner.pattern().nnz()
    }
    /// (N, 3) node coordinates, m.
    fn nodes<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        mat2(
            py,
            self.inner.node_xyz().iter().flatten().copied().collect(),
            3,
        )
    }
    /// (E, 8|20) connectivity (VTK node order).
    fn elements<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<i64>>> {
        let m = &self.inner.mesh;
        mat2(py, m.elements.iter().map(|&n| n as i64).collect(), m.npe())
    }
    /// (E,) layer index of each element.
    fn element_layer<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<i64>> {
        let n = self.inner.mesh.n_elements();
        PyArray1::from_vec(
            py,
            (0..n).map(|e| self.inner.element_layer(e) as i64).collect(),
        )
    }
    /// (N, 3) free DOF of each node component, -1 where constrained.
    fn dof_map<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<i64>>> {
        mat2(
            py,
            self.inner
                .dof_map()
                .iter()
                .flatten()
                .map(|&d| as_i64(d))
                .collect(),
            3,
        )
    }
    /// (n_free,) node of each free DOF.
    fn dof_node<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<i64>> {
        PyArray1::from_vec(
            py,
            self.inner
                .free_dof_node()
                .into_iter()
                .map(|n| n as i64)
                .collect(),
        )
    }
    /// (N,) lower node an interface copy is tied to, -1 for ordinary nodes.
    fn partner<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<i64>> {
        PyArray1::from_vec(
            py,
            self.inner.mesh.partner.iter().map(|&n| as_i64(n)).collect(),
        )
    }
    /// (indptr, indices) of the CSC pattern shared by K, M and C.
    fn pattern<'py>(
        &self,
        py: Python<'py>,
    ) -> (Bound<'py, PyArray1<i64>>, Bound<'py, PyArray1<i32>>) {
        let p = self.inner.pattern();
        let ip = PyArray1::from_vec(py, p.col_ptr.iter().map(|&v| v as i64).collect());
        let ix = PyArray1::from_vec(py, p.row_idx.iter().map(|&v| v as i32).collect());
        (ip, ix)
    }
    /// Values of "stiffness" | "mass" | "damping" on the pattern.
    fn assemble<'py>(&self, py: Python<'py>, which: &str) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let w = match which {
            "stiffness" => Which::Stiffness,
            "mass" => Which::Mass,
            "damping" => Which::Damping,
            _ => {
                return Err(PyValueError::new_err(format!(
                    "which: expected stiffness|mass|damping, got {which:?}"
                )))
            }
        };
        let v = py.detach(|| self.inner.assemble_values(w)).map_err(to_py)?;
        Ok(PyArray1::from_vec(py, v))
    }
    /// Consistent loads of uniform pressures: rects (n, 5) = x, y, hx, hy, q; circles (n, 4) = x, y, r, q.
    fn pressure_load<'py>(
        &self,
        py: Python<'py>,
        rects: PyReadonlyArray2<'_, f64>,
        circles: PyReadonlyArray2<'_, f64>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let (ra, ca) = (rects.as_array(), circles.as_array());
        if ra.ncols() != 5 || ca.ncols() != 4 {
            return Err(PyValueError::new_err(format!(
                "rects must have shape (n, 5) and circles (n, 4), got ({}, {}) and ({}, {})",
                ra.nrows(),
                ra.ncols(),
                ca.nrows(),
                ca.ncols()
            )));
        }
        let mut patches = Vec::with_capacity(ra.nrows() + ca.nrows());
        for row in ra.rows() {
            let [x, y, hx, hy, q] = [0, 1, 2, 3, 4].map(|i| row[i]);
            patches.push(Patch::Rect { x, y, hx, hy, q });
        }
        for row in ca.rows() {
            let [x, y, r, q] = [0, 1, 2, 3].map(|i| row[i]);
            patches.push(Patch::Circle { x, y, r, q });
        }
        let f = py
            .detach(|| self.inner.pressure_load(&patches))
            .map_err(to_py)?;
        Ok(PyArray1::from_vec(py, f))
    }
    /// Self-weight loads for gravity g (m/s², acting in -z).
    fn gravity_load<'py>(&self, py: Python<'py>, g: f64) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_vec(py, py.detach(|| self.inner.gravity_load(g)))
    }
    /// evaluate(u, points (n, 3), layers (n,) with -1 = any) -> (u (n,3), strain (n,6), stress (n,6), element (n,))
    #[allow(clippy::type_complexity)]
    fn evaluate<'py>(
        &self,
        py: Python<'py>,
        u: PyReadonlyArray1<'_, f64>,
        points: PyReadonlyArray2<'_, f64>,
        layers: Vec<i64>,
    ) -> PyResult<(
        Bound<'py, PyArray2<f64>>,
        Bound<'py, PyArray2<f64>>,
        Bound<'py, PyArray2<f64>>,
        Bound<'py, PyArray1<i64>>,
    )> {
        let pa = points.as_array();
        if pa.ncols() != 3 {
            return Err(PyValueError::new_err(format!(
                "points must have shape (n, 3) (x, y, z in m), got shape ({}, {})",
                pa.nrows(),
                pa.ncols()
            )));
        }
        if layers.len() != pa.nrows() {
            return Err(PyValueError::new_err(format!(
                "layers must give one entry per point ({}), got {}",
                pa.nrows(),
                layers.len()
            )));
        }
        let pts: Vec<[f64; 3]> = pa.rows().into_iter().map(|r| [r[0], r[1], r[2]]).collect();
        let lay: Vec<Option<usize>> = layers
            .iter()
            .map(|&l| if l < 0 { None } else { Some(l as usize) })
            .collect();
        let us = u.as_slice()?;
        let res = self.inner.evaluate(us, &pts, &lay).map_err(to_py)?;
        let uu = res.iter().flat_map(|r| r.u).collect();
        let ee = res.iter().flat_map(|r| r.strain).collect();
        let ss = res.iter().flat_map(|r| r.stress).collect();
        let el = res.iter().map(|r| r.element as i64).collect();
        Ok((
            mat2(py, uu, 3)?,
            mat2(py, ee, 6)?,
            mat2(py, ss, 6)?,
            PyArray1::from_vec(py, el),
        ))
    }
    /// surface_cells() -> (nx·ny cells, 4|8) int64: per top-surface cell (row-major, y then x) the free
    /// u_z DOFs of its face nodes (-1 if fixed), in the face-node order of rust/src/fe/surface.rs.
    fn surface_cells<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<i64>>> {
        let s = self.inner.surface();
        let v: Vec<i64> = s.cells.iter().map(|d| d.map_or(-1, |d| d as i64)).collect();
        mat2(py, v, s.npc)
    }
    /// surface_weights(points (n, 2)) -> (dofs (n, 4|8), weights (n, 4|8)): free u_z DOFs (-1 if fixed)
    /// of the surface face under each (x, y) and the shape-function values there.
    #[allow(clippy::type_complexity)]
    fn surface_weights<'py>(
        &self,
        py: Python<'py>,
        points: PyReadonlyArray2<'_, f64>,
    ) -> PyResult<(Bound<'py, PyArray2<i64>>, Bound<'py, PyArray2<f64>>)> {
        let pa = points.as_array();
        if pa.ncols() != 2 {
            return Err(PyValueError::new_err(format!(
                "points must have shape (n, 2) (x, y in m), got shape ({}, {})",
                pa.nrows(),
                pa.ncols()
            )));
        }
        let mut dofs = Vec::new();
        let mut w = Vec::new();
        let mut per = 0;
        for r in pa.rows() {
            let sw = self.inner.surface_weights(r[0], r[1]).map_err(to_py)?;
            per = sw.len();
            for (d, v) in sw {
                dofs.push(as_i64(d));
                w.push(v);
            }
        }
        Ok((mat2(py, dofs, per.max(1))?, mat2(py, w, per.max(1))?))
    }
}

/// rayleigh_coefficients(zeta, f1, f2) -> (a0, a1): damping ratio zeta exactly at f1 and f2 (Hz).
#[pyfunction]
fn fe_rayleigh_coefficients(zeta: f64, f1: f64, f2: f64) -> (f64, f64) {
    rayleigh_coefficients(zeta, f1, f2)
}

/// fe_memory_estimate(element, nx, ny, nz, n_interfaces) -> (nodes, dofs, bytes, available bytes or None):
/// the sizes of a mesh before building it (FeModel refuses one that would not fit by the same estimate).
#[pyfunction]
fn fe_memory_estimate(
    element: &str,
    nx: usize,
    ny: usize,
    nz: usize,
    n_interfaces: usize,
) -> PyResult<(usize, usize, f64, Option<f64>)> {
    let (n, d, b) = assembly_memory_estimate(kind_of(element)?, nx, ny, nz, n_interfaces);
    Ok((n, d, b, available_bytes().map(|v| v as f64)))
}

/// fe_wave_speeds(E, nu, rho) -> (Vp, Vs) in m/s of a linear elastic material (the same the Lysmer
/// dashpots use).
#[pyfunction]
fn fe_wave_speeds(e: f64, nu: f64, rho: f64) -> PyResult<(f64, f64)> {
    if !(e > 0.0 && e.is_finite() && rho > 0.0 && rho.is_finite() && nu > -1.0 && nu < 0.5) {
        return Err(PyValueError::new_err(format!(
            "wave speeds need E > 0 Pa, rho > 0 kg/m3 and -1 < nu < 0.5, got E = {e}, nu = {nu}, rho = {rho}"
        )));
    }
    let mat = Material {
        e,
        nu,
        rho,
        a0: 0.0,
        a1: 0.0,
    };
    Ok(mat.wave_speeds())
}

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyFeModel>()?;
    m.add_function(wrap_pyfunction!(fe_rayleigh_coefficients, m)?)?;
    m.add_function(wrap_pyfunction!(fe_memory_estimate, m)?)?;
    m.add_function(wrap_pyfunction!(fe_wave_speeds, m)?)?;
    Ok(())
}

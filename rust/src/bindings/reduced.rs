//! Bindings of the reduced road: its build (GIL released, progress and Ctrl-C between blocks) and the
//! conversion between a [`ReducedBasis`] and plain arrays (what the Python cache stores).

use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyReadonlyArray1, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::sync::{Arc, Mutex};

use crate::dynamics::{Footprint, PassOptions};
use crate::reduced::{
    build_basis, BasisOptions, BuildReport, ReducedBasis, ReducedDamping, ReducedRoad, WheelPath,
    MODEL_VERSION,
};
use crate::sparse::Ordering;

use super::dynamics::run_watched;
use super::road_input::{linear_road_input, surface_of};

fn get<'py>(d: &Bound<'py, PyDict>, key: &str) -> PyResult<Bound<'py, PyAny>> {
    d.get_item(key)?
        .ok_or_else(|| PyValueError::new_err(format!("reduced road data: missing key '{key}'")))
}

/// Wheel paths from an (n, 5) array of rows (y, length, width, count, spacing), m.
fn paths_of(a: &PyReadonlyArray2<'_, f64>) -> PyResult<Vec<WheelPath>> {
    let a = a.as_array();
    if a.ncols() != 5 {
        return Err(PyValueError::new_err(format!(
            "wheel paths must be (n, 5) rows of (y, length, width, count, spacing), got {:?}",
            a.shape()
        )));
    }
    Ok(a.rows()
        .into_iter()
        .map(|r| WheelPath {
            y: r[0],
            footprint: Footprint {
                length: r[1],
                width: r[2],
                count: r[3].round().max(0.0) as usize,
                spacing: r[4],
            },
        })
        .collect())
}

fn paths_array(paths: &[WheelPath]) -> Array2<f64> {
    Array2::from_shape_fn((paths.len(), 5), |(i, j)| {
        let p = &paths[i];
        [
            p.y,
            p.footprint.length,
            p.footprint.width,
            p.footprint.count as f64,
            p.footprint.spacing,
        ][j]
    })
}

fn report_dict<'py>(py: Python<'py>, r: &BuildReport) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("n_dof", r.n_dof)?;
    d.set_item("n_basis", r.n_basis)?;
    d.set_item("block_sizes", r.block_sizes.clone())?;
    d.set_item("estimates", r.estimates.clone())?;
    d.set_item("estimate", r.estimate)?;
    d.set_item("static_error", r.static_error)?;
    d.set_item("orthogonality_error", r.orthogonality_error)?;
    d.set_item("build_s", r.build_s)?;
    d.set_item("factor_s", r.factor_s)?;
    d.set_item("n_solves", r.n_solves)?;
    d.set_item("nnz_l", r.nnz_l)?;
    d.set_item("peak_bytes", r.peak_bytes)?;
    Ok(d)
}

/// reduced_model_version() -> int: bumped whenever the basis method changes (cache keys use it).
#[pyfunction]
fn reduced_model_version() -> u32 {
    MODEL_VERSION
}

/// build_reduced_road(road_data, paths, tol=0.005, max_blocks=8, probe_speed=30.0, probe_dt=1e-3,
///                    shift=0.0, memory_limit=None, progress=None) -> dict
///
/// Builds the reduced basis of the flexible road `road_data` (the dict of `simulate_pass(road="linear")`)
/// for tyres on `paths` ((n, 5): y, length, width, count, spacing in m). Returns plain arrays
/// ("omega2", "damping" (n_b,) or (n_b, n_b), "psi" (n_s, n_b), "surface_x", "surface_y",
/// "surface_cells" (by basis row), "surface_dofs", "paths") and "report" (a dict). `progress(blocks
/// done, max_blocks)` is called while it runs; Ctrl-C stops it between blocks.
#[pyfunction]
#[pyo3(signature = (road_data, paths, tol=0.005, max_blocks=8, probe_speed=30.0, probe_dt=1e-3, shift=0.0, memory_limit=None, progress=None))]
#[allow(clippy::too_many_arguments)]
fn build_reduced_road<'py>(
    py: Python<'py>,
    road_data: Bound<'py, PyDict>,
    paths: PyReadonlyArray2<'py, f64>,
    tol: f64,
    max_blocks: usize,
    probe_speed: f64,
    probe_dt: f64,
    shift: f64,
    memory_limit: Option<usize>,
    progress: Option<Py<PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    let input = linear_road_input(&road_data)?;
    let paths = paths_of(&paths)?;
    let opts = BasisOptions {
        tol,
        max_blocks,
        probe_speed,
        probe_dt,
        shift,
        memory_limit,
        parallel: input.parallel,
    };
    opts.validate().map_err(super::to_py)?;
    let watch = PassOptions {
        n_steps: max_blocks,
        ..Default::default()
    };
    let basis = run_watched(py, &watch, progress, move |o| {
        let ordering = match &input.nodes {
            Some((xyz, dn)) => Ordering::nested_dissection(xyz, dn)?,
            None => Ordering::Amd,
        };
        build_basis(
            &input.m,
            &input.c,
            &input.k,
            &input.surface,
            &paths,
            &ordering,
            &opts,
            o.progress.clone(),
            o.cancel.clone(),
        )
    })?
    .map_err(super::to_py)?;
    basis_dict(py, &basis)
}

fn basis_dict<'py>(py: Python<'py>, b: &ReducedBasis) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let (nb, ns) = (b.n_basis(), b.surface_dofs.len());
    d.set_item("omega2", b.omega2.clone().into_pyarray(py))?;
    match &b.damping {
        ReducedDamping::Diagonal(c) => d.set_item("damping", c.clone().into_pyarray(py))?,
        ReducedDamping::Dense(c) => d.set_item(
            "damping",
            Array2::from_shape_vec((nb, nb), c.clone())
                .map_err(|e| PyValueError::new_err(e.to_string()))?
                .into_pyarray(py),
        )?,
    }
    d.set_item(
        "psi",
        Array2::from_shape_vec((ns, nb), b.psi.clone())
            .map_err(|e| PyValueError::new_err(e.to_string()))?
            .into_pyarray(py),
    )?;
    d.set_item("surface_x", b.surface.xs.clone().into_pyarray(py))?;
    d.set_item("surface_y", b.surface.ys.clone().into_pyarray(py))?;
    let npc = b.surface.npc;
    let cells: Vec<i64> = b
        .surface
        .cells
        .iter()
        .map(|c| c.map_or(-1, |v| v as i64))
        .collect();
    d.set_item(
        "surface_cells",
        Array2::from_shape_vec((cells.len() / npc, npc), cells)
            .map_err(|e| PyValueError::new_err(e.to_string()))?
            .into_pyarray(py),
    )?;
    let dofs: Vec<i64> = b.surface_dofs.iter().map(|&v| v as i64).collect();
    d.set_item("surface_dofs", dofs.into_pyarray(py))?;
    d.set_item("paths", paths_array(&b.paths).into_pyarray(py))?;
    d.set_item("report", report_dict(py, &b.report)?)?;
    Ok(d)
}

/// The basis from its arrays (as [`basis_dict`] writes them), checked.
fn basis_of(d: &Bound<'_, PyDict>) -> PyResult<ReducedBasis> {
    let omega2: Vec<f64> = get(d, "omega2")?
        .extract::<PyReadonlyArray1<f64>>()?
        .as_array()
        .to_vec();
    let nb = omega2.len();
    let damping_any = get(d, "damping")?;
    let damping = if let Ok(c) = damping_any.extract::<PyReadonlyArray1<f64>>() {
        ReducedDamping::Diagonal(c.as_array().to_vec())
    } else {
        let c: PyReadonlyArray2<f64> = damping_any.extract()?;
        if c.shape() != [nb, nb] {
            return Err(PyValueError::new_err(format!(
                "reduced road data: damping must be ({nb},) or ({nb}, {nb}), got {:?}",
                c.shape()
            )));
        }
        ReducedDamping::Dense(c.as_array().iter().copied().collect())
    };
    let psi: PyReadonlyArray2<f64> = get(d, "psi")?.extract()?;
    if psi.shape()[1] != nb {
        return Err(PyValueError::new_err(format!(
            "reduced road data: psi has {} columns for {nb} coordinates",
            psi.shape()[1]
        )));
    }
    let psi_v: Vec<f64> = psi.as_array().iter().copied().collect();
    let surface = surface_of(
        get(d, "surface_x")?.extract()?,
        get(d, "surface_y")?.extract()?,
        get(d, "surface_cells")?.extract()?,
    )?;
    let dofs: Vec<i64> = get(d, "surface_dofs")?
        .extract::<PyReadonlyArray1<i64>>()?
        .as_array()
        .to_vec();
    let paths = paths_of(&get(d, "paths")?.extract()?)?;
    let b = ReducedBasis {
        omega2,
        damping,
        surface,
        surface_dofs: dofs.iter().map(|&v| v.max(0) as usize).collect(),
        psi: psi_v,
        paths,
        report: BuildReport::default(),
    };
    b.validate().map_err(super::to_py)?;
    Ok(b)
}

/// The arrays of a basis dict, in [`basis_of`]'s order.
const BASIS_KEYS: [&str; 8] = [
    "omega2",
    "damping",
    "psi",
    "surface_x",
    "surface_y",
    "surface_cells",
    "surface_dofs",
    "paths",
];

/// A basis converted in this process, with the Python arrays it was converted from (held, so they
/// stay alive and their identity cannot pass to other arrays).
struct Converted {
    arrays: Vec<Py<PyAny>>,
    basis: Arc<ReducedBasis>,
}

/// The most recent conversions. A campaign runs many passes on one basis (the Python cache hands each
/// the same read-only arrays): converting and checking it once instead of per pass saves copying the
/// basis (~70 MB on the default mesh, tens of ms) from every pass.
static CONVERTED: Mutex<Vec<Converted>> = Mutex::new(Vec::new());
const CONVERTED_KEPT: usize = 2;

/// The basis of a pass's dict: the one converted earlier from the very same arrays when they are
/// read-only (they cannot have changed since), else converted (and checked) now.
fn basis_for_pass(d: &Bound<'_, PyDict>) -> PyResult<Arc<ReducedBasis>> {
    let arrays = BASIS_KEYS
        .iter()
        .map(|k| get(d, k))
        .collect::<PyResult<Vec<_>>>()?;
    let mut frozen = true;
    for a in &arrays {
        let writeable = a
            .getattr("flags")
            .and_then(|f| f.getattr("writeable"))
            .and_then(|w| w.extract::<bool>());
        frozen &= matches!(writeable, Ok(false));
    }
    if !frozen {
        return Ok(Arc::new(basis_of(d)?));
    }
    let mut memo = CONVERTED.lock().unwrap_or_else(|e| e.into_inner());
    if let Some(c) = memo.iter().find(|c| {
        c.arrays
            .iter()
            .zip(&arrays)
            .all(|(held, a)| held.bind(a.py()).is(a))
    }) {
        return Ok(c.basis.clone());
    }
    let basis = Arc::new(basis_of(d)?);
    memo.push(Converted {
        arrays: arrays.into_iter().map(Bound::unbind).collect(),
        basis: basis.clone(),
    });
    if memo.len() > CONVERTED_KEPT {
        memo.remove(0);
    }
    Ok(basis)
}

/// The reduced road of a pass from its dict: the basis arrays plus optional "record" (basis rows kept
/// over time) and "q0" (initial coordinates: the static preload).
pub(crate) fn reduced_road(d: &Bound<'_, PyDict>) -> PyResult<ReducedRoad> {
    let (basis, q0) = reduced_lanes_parts(d)?;
    let record: Vec<usize> = match d.get_item("record")? {
        Some(r) => r.extract()?,
        None => Vec::new(),
    };
    // `basis_of` validated the basis when it converted it (a memoised one cannot have changed since).
    let mut road = ReducedRoad::of_validated(basis, record).map_err(super::to_py)?;
    if let Some(q0) = q0 {
        road.set_initial_coordinates(q0).map_err(super::to_py)?;
    }
    Ok(road)
}

/// The basis and the optional initial coordinates ("q0") of a reduced road's dict: a pass's road
/// ([`reduced_road`]) and a lockstep batch's (which keeps no pavement points: "record" is not used).
pub(crate) fn reduced_lanes_parts(
    d: &Bound<'_, PyDict>,
) -> PyResult<(Arc<ReducedBasis>, Option<Vec<f64>>)> {
    let basis = basis_for_pass(d)?;
    let q0 = match d.get_item("q0")? {
        Some(q0) => Some(q0.extract::<PyReadonlyArray1<f64>>()?.as_array().to_vec()),
        None => None,
    };
    Ok((basis, q0))
}

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(build_reduced_road, m)?)?;
    m.add_function(wrap_pyfunction!(reduced_model_version, m)?)?;
    Ok(())
}

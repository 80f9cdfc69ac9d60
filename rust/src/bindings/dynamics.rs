//! Bindings of the time-stepping core: one call runs a whole pass with the GIL released (its vehicle and
//! road dicts read by `vehicle_input` and `road_input`), the profile sampler, the vehicle with its tyres,
//! footprint weights.

use numpy::ndarray::{Array2, ArrayView2};
use numpy::{IntoPyArray, PyArray2, PyReadonlyArray2};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use super::road_input::{linear_road_input, surface_of};
use super::vehicle_input::vehicle_run;
use crate::buffer::Buffer;
use crate::dynamics::{
    footprint_weights, simulate_pass, Contact, Coupling, Footprint, Newmark, PassOptions,
    RigidRoad, Road, RoughnessProfile, VehicleModel, VehicleOutput, VEHICLE_HISTORIES,
};

fn to_2d(py: Python<'_>, data: Vec<f64>, rows: usize, cols: usize) -> PyResult<Bound<'_, PyAny>> {
    let a = Array2::from_shape_vec((rows, cols), data)
        .map_err(|e| PyValueError::new_err(e.to_string()))?;
    Ok(a.into_pyarray(py).into_any())
}

/// simulate_pass(vehicles, profile_x0, profile_dx, profile_tracks, dt, beta, gamma, n_steps,
///               road="rigid", divergence_limit=1e3, road_data=None, coupling="monolithic",
///               eps=0.01, max_iter=50, contact_loss=False)
///
/// Runs one pass of all vehicles over the road in the core and returns (vehicles, info): per vehicle a
/// dict of (n_samples, n_dof) arrays "q", "v", "a" and (n_samples, n_contacts) arrays "contact_force",
/// "road_deflection", "roughness", "contact_x"; info has "iterations" (n_samples,) and, for
/// road="linear", "road_history" (n_samples, n_record), "n_solves", "nnz_l", "factor_s" (and with
/// "snapshot_every" in road_data: "road_snapshots" (n_steps // k + 1, n_kept), "snapshot_every"); for
/// road="reduced" (road_data: the arrays of `build_reduced_road` plus "record" rows and "q0"),
/// "road_history" and "pass_s".
#[pyfunction]
#[pyo3(name = "simulate_pass", signature = (vehicles, profile_x0, profile_dx, profile_tracks, dt, beta, gamma, n_steps, road="rigid", divergence_limit=1.0e3, road_data=None, coupling="monolithic", eps=0.01, max_iter=50, contact_loss=false, progress=None))]
#[allow(clippy::too_many_arguments)]
fn simulate_pass_py<'py>(
    py: Python<'py>,
    vehicles: &Bound<'py, PyList>,
    profile_x0: f64,
    profile_dx: f64,
    profile_tracks: PyReadonlyArray2<'py, f64>,
    dt: f64,
    beta: f64,
    gamma: f64,
    n_steps: usize,
    road: &str,
    divergence_limit: f64,
    road_data: Option<Bound<'py, PyDict>>,
    coupling: &str,
    eps: f64,
    max_iter: usize,
    contact_loss: bool,
    progress: Option<Py<PyAny>>,
) -> PyResult<(Bound<'py, PyList>, Bound<'py, PyDict>)> {
    let mut runs = Vec::new();
    for (i, v) in vehicles.iter().enumerate() {
        let d = v
            .cast_into::<PyDict>()
            .map_err(|_| PyValueError::new_err(format!("vehicles[{i}] must be a dict")))?;
        runs.push(vehicle_run(&d, &format!("vehicles[{i}]"))?);
    }
    let profile = profile_of(profile_x0, profile_dx, &profile_tracks)?;
    let nm = Newmark::new(dt, beta, gamma).map_err(super::to_py)?;
    let coupling = coupling_of(coupling, eps, max_iter)?;
    let opts = PassOptions {
        n_steps,
        divergence_limit,
        coupling,
        contact_loss,
        ..Default::default()
    };
    let info = PyDict::new(py);
    let out = match road {
        // Short rigid passes (milliseconds) skip the worker thread.
        "rigid" if progress.is_none() && n_steps.saturating_mul(runs.len()) < 1_000_000 => py
            .detach(move || simulate_pass(&runs, &mut RigidRoad, &profile, &nm, &opts))
            .map_err(super::to_py)?,
        "rigid" => run_watched(py, &opts, progress, |o| {
            simulate_pass(&runs, &mut RigidRoad, &profile, &nm, o)
        })?
        .map_err(super::to_py)?,
        "linear" => {
            let d =
                road_data.ok_or_else(|| PyValueError::new_err("road='linear' needs road_data"))?;
            let mut input = linear_road_input(&d)?;
            let snapshots = input.snapshots(n_steps).map_err(super::to_py)?;
            // The ordering and factorisation run on the worker too (progress shows step 0 meanwhile).
            let (built, pass_s) = run_watched(py, &opts, progress, move |o| {
                let mut pass_s = 0.0;
                let built = input.build(&nm).and_then(|mut lr| {
                    if let Some(s) = snapshots {
                        lr.keep_snapshots(s)?;
                    }
                    let t0 = std::time::Instant::now();
                    let out = simulate_pass(&runs, &mut lr as &mut dyn Road, &profile, &nm, o);
                    pass_s = t0.elapsed().as_secs_f64();
                    out.map(|out| (out, lr))
                });
                (built, pass_s)
            })?;
            let (out, lr) = built.map_err(super::to_py)?;
            info.set_item("pass_s", pass_s)?;
            let nrec = lr.history().len().checked_div(out.n_samples).unwrap_or(0);
            info.set_item(
                "road_history",
                to_2d(py, lr.history().to_vec(), out.n_samples, nrec)?,
            )?;
            info.set_item("n_solves", lr.n_solves)?;
            info.set_item("solve_s", lr.solve_seconds)?;
            info.set_item("single_solves", lr.single_solves)?;
            info.set_item("single_solve_s", lr.single_solve_seconds)?;
            info.set_item("nnz_l", lr.factor().symbolic().nnz_l())?;
            info.set_item("factor_s", lr.factor().factor_seconds())?;
            info.set_item("road_final", lr.displacement().to_vec().into_pyarray(py))?;
            if let Some(s) = lr.snapshots() {
                let rows = s.data().len().checked_div(s.width()).unwrap_or(0);
                info.set_item("snapshot_every", s.every())?;
                info.set_item(
                    "road_snapshots",
                    to_2d(py, s.data().to_vec(), rows, s.width())?,
                )?;
            }
            out
        }
        "reduced" => {
            let d =
                road_data.ok_or_else(|| PyValueError::new_err("road='reduced' needs road_data"))?;
            let mut rr = super::reduced::reduced_road(&d)?;
            let (out, pass_s) = run_watched(py, &opts, progress, |o| {
                let t0 = std::time::Instant::now();
                let out = simulate_pass(&runs, &mut rr as &mut dyn Road, &profile, &nm, o);
                (out, t0.elapsed().as_secs_f64())
            })?;
            let out = out.map_err(super::to_py)?;
            info.set_item("pass_s", pass_s)?;
            let nrec = rr.history().len().checked_div(out.n_samples).unwrap_or(0);
            info.set_item(
                "road_history",
                to_2d(py, rr.history().to_vec(), out.n_samples, nrec)?,
            )?;
            info.set_item("road_final", rr.coordinates().to_vec().into_pyarray(py))?;
            out
        }
        other => {
            return Err(PyValueError::new_err(format!(
                "road must be 'rigid', 'linear' or 'reduced', got {other:?}"
            )))
        }
    };
    let list = PyList::empty(py);
    info.set_item("iterations", out.iterations.clone().into_pyarray(py))?;
    for v in out.vehicles {
        list.append(histories(py, v)?)?;
    }
    Ok((list, info))
}

/// The coupling named `name` ("monolithic" or "iterative", the latter with `eps` and `max_iter`).
pub(crate) fn coupling_of(name: &str, eps: f64, max_iter: usize) -> PyResult<Coupling> {
    match name {
        "monolithic" => Ok(Coupling::Monolithic),
        "iterative" => Ok(Coupling::Iterative { eps, max_iter }),
        other => Err(PyValueError::new_err(format!(
            "coupling must be 'monolithic' or 'iterative', got {other:?}"
        ))),
    }
}

/// The roughness profile from its start (m), spacing (m) and (tracks, samples) elevations (m).
pub(crate) fn profile_of(
    x0: f64,
    dx: f64,
    tracks: &PyReadonlyArray2<'_, f64>,
) -> PyResult<RoughnessProfile> {
    let rows = tracks
        .as_array()
        .rows()
        .into_iter()
        .map(|r| r.to_vec())
        .collect();
    RoughnessProfile::new(x0, dx, rows).map_err(super::to_py)
}

/// sample_profile(profile_x0, profile_dx, profile_tracks, tracks, x) -> (r, slope)
///
/// The roughness r (m) and slope dr/dx under points x (m) on tracks `tracks`, exactly as the pass
/// samples them (linear between samples). An error when a point is off the profile.
#[pyfunction]
#[pyo3(name = "sample_profile")]
fn sample_profile_py<'py>(
    py: Python<'py>,
    profile_x0: f64,
    profile_dx: f64,
    profile_tracks: PyReadonlyArray2<'py, f64>,
    tracks: Vec<usize>,
    x: Vec<f64>,
) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
    let profile = profile_of(profile_x0, profile_dx, &profile_tracks)?;
    if tracks.len() != x.len() {
        return Err(PyValueError::new_err(format!(
            "sample_profile: {} tracks for {} points",
            tracks.len(),
            x.len()
        )));
    }
    let (mut r, mut slope) = (Vec::with_capacity(x.len()), Vec::with_capacity(x.len()));
    for (i, (&t, &xi)) in tracks.iter().zip(&x).enumerate() {
        if t >= profile.n_tracks() {
            return Err(PyValueError::new_err(format!(
                "sample_profile: tracks[{i}] = {t}, the profile has {} track(s)",
                profile.n_tracks()
            )));
        }
        let (a, b) = profile.extent();
        let (ri, si) = profile.sample(t, xi).ok_or_else(|| {
            PyValueError::new_err(format!(
                "sample_profile: x[{i}] = {xi} m is outside the profile [{a}, {b}] m"
            ))
        })?;
        r.push(ri);
        slope.push(si);
    }
    Ok((
        r.into_pyarray(py).into_any(),
        slope.into_pyarray(py).into_any(),
    ))
}

type MatrixPair<'py> = (Bound<'py, PyArray2<f64>>, Bound<'py, PyArray2<f64>>);

/// vehicle_with_tyres(K, C, contact_dof, contact_k, contact_c) -> (K_t, C_t): a vehicle's stiffness
/// and damping (n × n) with its tyres' springs and dampers on their wheel DOFs, as the core steps it.
#[pyfunction]
#[pyo3(name = "vehicle_with_tyres")]
fn vehicle_with_tyres_py<'py>(
    py: Python<'py>,
    k: PyReadonlyArray2<'py, f64>,
    c: PyReadonlyArray2<'py, f64>,
    contact_dof: Vec<usize>,
    contact_k: Vec<f64>,
    contact_c: Vec<f64>,
) -> PyResult<MatrixPair<'py>> {
    let (ka, ca) = (k.as_array(), c.as_array());
    let n = ka.nrows();
    if ka.dim() != (n, n) || ca.dim() != (n, n) {
        return Err(PyValueError::new_err(format!(
            "vehicle_with_tyres: K and C must be square of one size, got {:?} and {:?}",
            ka.dim(),
            ca.dim()
        )));
    }
    let nc = contact_dof.len();
    if contact_k.len() != nc || contact_c.len() != nc || contact_dof.iter().any(|&d| d >= n) {
        return Err(PyValueError::new_err(format!(
            "vehicle_with_tyres: {nc} contact DOFs (each < {n}) need as many k and c values, got {} and {}",
            contact_k.len(),
            contact_c.len()
        )));
    }
    let model = VehicleModel {
        n,
        m: vec![0.0; n * n],
        c: ca.iter().copied().collect(),
        k: ka.iter().copied().collect(),
        contacts: (0..nc)
            .map(|j| Contact {
                dof: contact_dof[j],
                k: contact_k[j],
                c: contact_c[j],
                x: 0.0,
                y: 0.0,
                track: 0,
                static_force: 0.0,
                footprint: Footprint::POINT,
            })
            .collect(),
    };
    let (kt, ct) = model.with_tyres();
    let dense = |m: nalgebra::DMatrix<f64>| Array2::from_shape_fn((n, n), |(i, j)| m[(i, j)]);
    Ok((dense(kt).into_pyarray(py), dense(ct).into_pyarray(py)))
}

/// footprint_weights(surface_x, surface_y, surface_cells, x, y, length, width, count, spacing)
///
/// The road-surface weights of footprints centred at (x[i], y[i]) (see `footprint_weights` in
/// fe/surface.rs): a list of (dofs int64, weights) per footprint, the same weights the coupled pass uses.
#[pyfunction]
#[pyo3(name = "footprint_weights")]
#[allow(clippy::too_many_arguments)]
fn footprint_weights_py<'py>(
    py: Python<'py>,
    surface_x: Vec<f64>,
    surface_y: Vec<f64>,
    surface_cells: PyReadonlyArray2<'py, i64>,
    x: Vec<f64>,
    y: Vec<f64>,
    length: Vec<f64>,
    width: Vec<f64>,
    count: Vec<usize>,
    spacing: Vec<f64>,
) -> PyResult<Bound<'py, PyList>> {
    let n = x.len();
    for (name, len) in [
        ("y", y.len()),
        ("length", length.len()),
        ("width", width.len()),
        ("count", count.len()),
        ("spacing", spacing.len()),
    ] {
        if len != n {
            return Err(PyValueError::new_err(format!(
                "footprint_weights: {name} has {len} values, x has {n}"
            )));
        }
    }
    let surface = surface_of(surface_x, surface_y, surface_cells)?;
    surface.validate(usize::MAX).map_err(super::to_py)?;
    let out = PyList::empty(py);
    for i in 0..n {
        let fp = Footprint {
            length: length[i],
            width: width[i],
            count: count[i],
            spacing: spacing[i],
        };
        fp.validate(&format!("footprint[{i}]"))
            .map_err(super::to_py)?;
        let w = footprint_weights(&surface, x[i], y[i], &fp)
            .map_err(|m| PyValueError::new_err(format!("footprint[{i}]: {m}")))?;
        let dofs: Vec<i64> = w.iter().map(|e| e.0 as i64).collect();
        let wts: Vec<f64> = w.iter().map(|e| e.1).collect();
        out.append((dofs.into_pyarray(py), wts.into_pyarray(py)))?;
    }
    Ok(out)
}

/// Run `work` (a pass) on a worker thread with the GIL released, while this thread waits for it and,
/// every poll interval, re-attaches to Python to check for Ctrl-C and to call `progress(steps_done,
/// n_steps)`. Ctrl-C, or an exception raised by the callback, cancels the pass (it stops at its next
/// step) and is re-raised once the worker has returned. A panic in the worker is reported as an error.
pub(crate) fn run_watched<T: Send>(
    py: Python<'_>,
    opts: &PassOptions,
    progress: Option<Py<PyAny>>,
    work: impl FnOnce(&PassOptions) -> T + Send,
) -> PyResult<T> {
    use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
    use std::sync::{mpsc, Arc};
    use std::time::Duration;
    let done = Arc::new(AtomicUsize::new(0));
    let cancel = Arc::new(AtomicBool::new(false));
    let opts = PassOptions {
        progress: Some(Arc::clone(&done)),
        cancel: Some(Arc::clone(&cancel)),
        ..opts.clone()
    };
    let n_steps = opts.n_steps;
    let (result, raised) = py.detach(|| {
        std::thread::scope(|scope| {
            let (tx, rx) = mpsc::channel();
            let worker = scope.spawn(move || {
                let out = work(&opts);
                let _ = tx.send(());
                out
            });
            let mut raised: Option<PyErr> = None;
            let mut wait = Duration::from_millis(5);
            // Wait for the worker; poll Python at growing intervals (short passes return at once).
            while let Err(mpsc::RecvTimeoutError::Timeout) = rx.recv_timeout(wait) {
                wait = (wait * 2).min(Duration::from_millis(500));
                if raised.is_some() {
                    continue;
                }
                Python::attach(|py| {
                    let step = done.load(Ordering::Relaxed);
                    let r = py.check_signals().and_then(|()| match &progress {
                        Some(cb) => cb.call1(py, (step, n_steps)).map(|_| ()),
                        None => Ok(()),
                    });
                    if let Err(e) = r {
                        cancel.store(true, Ordering::Relaxed);
                        raised = Some(e);
                    }
                });
            }
            (worker.join(), raised)
        })
    });
    if let Some(e) = raised {
        return Err(e);
    }
    result.map_err(|_| {
        pyo3::exceptions::PyRuntimeError::new_err(
            "internal error: the pass's worker thread panicked",
        )
    })
}

/// Owns a vehicle's history buffer; the numpy arrays of [`histories`] are views of it (their base).
#[pyclass(name = "HistoryBuffer", module = "hbr._core", frozen)]
pub(crate) struct HistoryOwner {
    pub(crate) buf: Buffer,
}

/// The dict of (n_samples, width) arrays of one vehicle, each a view of the one buffer (no copy).
pub(crate) fn histories(py: Python<'_>, v: VehicleOutput) -> PyResult<Bound<'_, PyDict>> {
    let (ns, layout) = (v.n_samples, v.layout());
    let owner = Bound::new(
        py,
        HistoryOwner {
            buf: v.into_buffer(),
        },
    )?;
    let data = owner.get().buf.as_slice();
    let d = PyDict::new(py);
    for (name, (start, width)) in VEHICLE_HISTORIES.iter().zip(layout) {
        let view = ArrayView2::from_shape((ns, width), &data[start..start + ns * width])
            .map_err(|e| PyValueError::new_err(e.to_string()))?;
        // SAFETY: the buffer lives in `owner`, which becomes the array's base object and so outlives
        // it; the buffer never moves or reallocates. Several arrays may share the owner: they view
        // disjoint ranges of it.
        let arr = unsafe { PyArray2::borrow_from_array(&view, owner.clone().into_any()) };
        d.set_item(*name, arr)?;
    }
    Ok(d)
}

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<HistoryOwner>()?;
    m.add_function(wrap_pyfunction!(footprint_weights_py, m)?)?;
    m.add_function(wrap_pyfunction!(vehicle_with_tyres_py, m)?)?;
    m.add_function(wrap_pyfunction!(sample_profile_py, m)?)?;
    m.add_function(wrap_pyfunction!(simulate_pass_py, m)?)?;
    Ok(())
}

//! Bindings of the many-run paths: one call, many runs of one vehicle, the GIL released — on the rigid
//! road (`simulate_batch`) and on copies of a reduced road in lockstep (`simulate_lockstep`).

use numpy::ndarray::ArrayView2;
use numpy::{PyArray2, PyReadonlyArray2};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use std::sync::Arc;

use super::dynamics::{coupling_of, histories, profile_of, run_watched};
use super::vehicle_input::vehicle_run;
use crate::buffer::Buffer;
use crate::dynamics::{
    simulate_batch, simulate_lockstep, BatchOptions, BatchOutput, BatchRun, LockstepOptions,
    Newmark, PassOptions, Record, RoughnessProfile,
};
use crate::reduced::ReducedLanes;

fn field<'py, T: FromPyObjectOwned<'py>>(
    d: &Bound<'py, PyDict>,
    key: &str,
    what: &str,
) -> PyResult<T> {
    d.get_item(key)?
        .ok_or_else(|| PyValueError::new_err(format!("{what}: missing key '{key}'")))?
        .extract::<T>()
        .map_err(|e| {
            let e: PyErr = e.into();
            PyValueError::new_err(format!("{what}.{key}: {e}"))
        })
}

/// The profiles of a batch: (x0 m, dx m, (tracks, samples) elevations m) tuples.
fn parse_profiles(profiles: &Bound<'_, PyList>) -> PyResult<Vec<RoughnessProfile>> {
    let mut profs = Vec::with_capacity(profiles.len());
    for (i, p) in profiles.iter().enumerate() {
        let (x0, dx, tracks): (f64, f64, PyReadonlyArray2<f64>) = p.extract().map_err(|e| {
            PyValueError::new_err(format!("profiles[{i}] must be (x0, dx, tracks): {e}"))
        })?;
        profs.push(profile_of(x0, dx, &tracks)?);
    }
    Ok(profs)
}

/// The runs of a batch: dicts with "x0", "y0" (m), "speed" (m/s), "q0", "v0", "n_steps" and
/// "profile" (an index into `profs`).
fn parse_runs<'a>(
    runs: &Bound<'_, PyList>,
    profs: &'a [RoughnessProfile],
) -> PyResult<Vec<BatchRun<'a>>> {
    let mut parsed = Vec::with_capacity(runs.len());
    for (i, r) in runs.iter().enumerate() {
        let what = format!("runs[{i}]");
        let d = r
            .cast_into::<PyDict>()
            .map_err(|_| PyValueError::new_err(format!("{what} must be a dict")))?;
        let k: usize = field(&d, "profile", &what)?;
        let profile = profs.get(k).ok_or_else(|| {
            PyValueError::new_err(format!(
                "{what}.profile = {k}: there are {} profiles",
                profs.len()
            ))
        })?;
        parsed.push(BatchRun {
            x0: field(&d, "x0", &what)?,
            y0: field(&d, "y0", &what)?,
            speed: field(&d, "speed", &what)?,
            q0: field(&d, "q0", &what)?,
            v0: field(&d, "v0", &what)?,
            n_steps: field(&d, "n_steps", &what)?,
            profile,
        });
    }
    Ok(parsed)
}

/// simulate_lockstep(vehicle, profiles, runs, dt, beta, gamma, road_data, divergence_limit=1e3,
/// coupling="monolithic", eps=1e-6, max_iter=50, contact_loss=False, threads=1) -> list
///
/// Many passes of one vehicle, each on its own copy of the reduced road `road_data` (the dict of
/// `simulate_pass(road="reduced")`, its "q0" every run's initial road state), stepped in lockstep
/// blocks of eight (what depends on the tyres' places formed once a step for the block). Every run
/// must share "x0", "y0", "speed" and "n_steps" (`profiles`, `runs` as `simulate_batch`'s). Returns,
/// per run, its histories (the dict `simulate_pass` gives a vehicle) or the exception its pass
/// raised; each equals the run's own `simulate_pass` on the reduced road to round-off (the road's
/// dot products summed in another order), whatever its block, lane or thread. `threads` (>= 1)
/// changes no result.
#[pyfunction]
#[pyo3(name = "simulate_lockstep", signature = (vehicle, profiles, runs, dt, beta, gamma, road_data, divergence_limit=1.0e3, coupling="monolithic", eps=1e-6, max_iter=50, contact_loss=false, threads=1))]
#[allow(clippy::too_many_arguments)]
fn simulate_lockstep_py<'py>(
    py: Python<'py>,
    vehicle: &Bound<'py, PyDict>,
    profiles: &Bound<'py, PyList>,
    runs: &Bound<'py, PyList>,
    dt: f64,
    beta: f64,
    gamma: f64,
    road_data: &Bound<'py, PyDict>,
    divergence_limit: f64,
    coupling: &str,
    eps: f64,
    max_iter: usize,
    contact_loss: bool,
    threads: usize,
) -> PyResult<Bound<'py, PyList>> {
    let coupling = coupling_of(coupling, eps, max_iter)?;
    let model = vehicle_run(vehicle, "vehicle")?.model;
    let profs = parse_profiles(profiles)?;
    let parsed = parse_runs(runs, &profs)?;
    let nm = Newmark::new(dt, beta, gamma).map_err(super::to_py)?;
    let (basis, q0) = super::reduced::reduced_lanes_parts(road_data)?;
    let new_road = || {
        let mut road = ReducedLanes::of_validated(Arc::clone(&basis))?;
        if let Some(q0) = &q0 {
            road.set_initial_coordinates(q0.clone())?;
        }
        Ok(road)
    };
    // A road the basis refuses (dense damping, a bad q0) is refused before the work starts.
    new_road().map_err(super::to_py)?;
    let watch = PassOptions {
        n_steps: parsed.iter().map(|r| r.n_steps).max().unwrap_or(0),
        ..Default::default()
    };
    let out = run_watched(py, &watch, None, |o| {
        let opts = LockstepOptions {
            divergence_limit,
            coupling,
            contact_loss,
            threads,
            cancel: o.cancel.clone(),
        };
        simulate_lockstep(&model, &parsed, new_road, &nm, &opts)
    })?
    .map_err(super::to_py)?;
    let list = PyList::empty(py);
    for run in out {
        match run {
            Ok(v) => list.append(histories(py, v)?)?,
            Err(e) => list.append(super::to_py(e).into_value(py))?,
        }
    }
    Ok(list)
}

/// simulate_batch(vehicle, profiles, runs, dt, beta, gamma, divergence_limit=1e3, contact_loss=False,
/// threads=1, record="all") -> list
///
/// Many rigid-road passes of one vehicle (`vehicle`: the dict of `simulate_pass`; its x0, y0, speed,
/// q0, v0 are not used). `profiles`: (x0 m, dx m, (tracks, samples) elevations m) tuples; `runs`: dicts
/// with "x0", "y0" (m), "speed" (m/s), "q0", "v0", "n_steps" and "profile" (an index into
/// `profiles`). Returns, per run, its histories (the dict `simulate_pass` gives a vehicle; with
/// record="accelerations" only its "a", what comfort needs) or the exception its pass raised; each
/// equals the run's own `simulate_pass` bit for bit. `threads` (>= 1) changes no result.
#[pyfunction]
#[pyo3(name = "simulate_batch", signature = (vehicle, profiles, runs, dt, beta, gamma, divergence_limit=1.0e3, contact_loss=false, threads=1, record="all"))]
#[allow(clippy::too_many_arguments)]
fn simulate_batch_py<'py>(
    py: Python<'py>,
    vehicle: &Bound<'py, PyDict>,
    profiles: &Bound<'py, PyList>,
    runs: &Bound<'py, PyList>,
    dt: f64,
    beta: f64,
    gamma: f64,
    divergence_limit: f64,
    contact_loss: bool,
    threads: usize,
    record: &str,
) -> PyResult<Bound<'py, PyList>> {
    let record = match record {
        "all" => Record::All,
        "accelerations" => Record::Accelerations,
        other => {
            return Err(PyValueError::new_err(format!(
                "record must be 'all' or 'accelerations', got {other:?}"
            )))
        }
    };
    let model = vehicle_run(vehicle, "vehicle")?.model;
    let profs = parse_profiles(profiles)?;
    let parsed = parse_runs(runs, &profs)?;
    let nm = Newmark::new(dt, beta, gamma).map_err(super::to_py)?;
    let watch = PassOptions {
        n_steps: parsed.iter().map(|r| r.n_steps).max().unwrap_or(0),
        ..Default::default()
    };
    // On a worker thread: Ctrl-C cancels the batch.
    let out = run_watched(py, &watch, None, |o| {
        let opts = BatchOptions {
            divergence_limit,
            contact_loss,
            threads,
            cancel: o.cancel.clone(),
            record,
        };
        simulate_batch(&model, &parsed, &nm, &opts)
    })?
    .map_err(super::to_py)?;
    let list = PyList::empty(py);
    for run in out {
        match run {
            Ok(BatchOutput::All(v)) => list.append(histories(py, v)?)?,
            Ok(BatchOutput::Accelerations {
                n_dof,
                n_samples,
                slab,
                start,
            }) => {
                let owner = Bound::new(py, SlabOwner { slab })?;
                let values = &owner.get().slab.as_slice()[start..start + n_samples * n_dof];
                let view = ArrayView2::from_shape((n_samples, n_dof), values)
                    .map_err(|e| PyValueError::new_err(e.to_string()))?;
                // SAFETY: the buffer lives in `owner`, the array's base object, which outlives it; the
                // buffer never moves or reallocates, and no one writes to it any more (the other runs
                // of its block view other ranges of it).
                let arr = unsafe { PyArray2::borrow_from_array(&view, owner.clone().into_any()) };
                let d = PyDict::new(py);
                d.set_item("a", arr)?;
                list.append(d)?;
            }
            Err(e) => list.append(super::to_py(e).into_value(py))?,
        }
    }
    Ok(list)
}

/// Shares the accelerations buffer of a lockstep block; each run's "a" array is a view of its range
/// (the arrays' base object; not a module attribute).
#[pyclass(name = "BatchSlab", module = "hbr._core", frozen)]
struct SlabOwner {
    slab: Arc<Buffer>,
}

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(simulate_batch_py, m)?)?;
    m.add_function(wrap_pyfunction!(simulate_lockstep_py, m)?)?;
    Ok(())
}

//! Python bindings: the `hbr._core` extension module. A thin layer: convert arrays, release the GIL,
//! call the core, map [`HbrError`] onto Python exceptions. No physics here.

use pyo3::create_exception;
use pyo3::exceptions::{PyException, PyMemoryError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::error::HbrError;

mod batch;
mod csc;
mod dynamics;
mod fe;
mod reduced;
mod road_input;
mod sparse;
mod vehicle_input;

create_exception!(
    _core,
    HbrCoreError,
    PyException,
    "Base class of errors raised by the hbr core."
);
create_exception!(
    _core,
    FactorizationError,
    HbrCoreError,
    "A sparse factorisation failed its check."
);
create_exception!(
    _core,
    SimulationError,
    HbrCoreError,
    "Time stepping diverged or produced NaN."
);

/// Map a core error onto the Python exception a user should see.
pub(crate) fn to_py(err: HbrError) -> PyErr {
    let msg = err.to_string();
    match err {
        HbrError::InvalidParameter { .. } | HbrError::Shape { .. } => PyValueError::new_err(msg),
        HbrError::Factorization(_) => FactorizationError::new_err(msg),
        HbrError::Simulation { .. } => SimulationError::new_err(msg),
        HbrError::Memory(_) => PyMemoryError::new_err(msg),
    }
}

/// build_info() -> dict: versions of the core and its crates, threads, parallel paths.
#[pyfunction]
fn build_info(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    let b = crate::build_info::build_info();
    let d = PyDict::new(py);
    d.set_item("hbr", b.hbr_version)?;
    d.set_item("faer", b.faer_version)?;
    d.set_item("nalgebra", b.nalgebra_version)?;
    d.set_item("pyo3", "0.27")?;
    d.set_item("rayon_threads", b.rayon_threads)?;
    d.set_item("faer_parallel", b.faer_parallel)?;
    d.set_item("profile", b.profile)?;
    Ok(d)
}

/// available_memory() -> int | None: MemAvailable in bytes, the core's one reader.
#[pyfunction]
fn available_memory() -> Option<usize> {
    crate::memory::available_bytes()
}

/// check_memory(what, need, remedy, limit=None): raise MemoryError when `need` bytes exceed `limit`
/// (default MemAvailable), with the core's one message (sizes, where the budget comes from, remedy).
#[pyfunction]
#[pyo3(signature = (what, need, remedy, limit=None))]
fn check_memory(what: &str, need: f64, remedy: &str, limit: Option<usize>) -> PyResult<()> {
    let Some(budget) = crate::memory::Budget::new(limit) else {
        return Ok(());
    };
    // A size computed in floating point from user input may exceed usize: it cannot fit either.
    let need = if need.is_finite() && need < usize::MAX as f64 {
        need.max(0.0) as usize
    } else {
        usize::MAX
    };
    budget.check(what, need, remedy).map_err(to_py)
}

#[pymodule]
#[pyo3(name = "_core")]
fn core_module(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("HbrCoreError", py.get_type::<HbrCoreError>())?;
    m.add("FactorizationError", py.get_type::<FactorizationError>())?;
    m.add("SimulationError", py.get_type::<SimulationError>())?;
    m.add_function(wrap_pyfunction!(build_info, m)?)?;
    m.add_function(wrap_pyfunction!(available_memory, m)?)?;
    m.add_function(wrap_pyfunction!(check_memory, m)?)?;
    dynamics::register(m)?;
    batch::register(m)?;
    fe::register(m)?;
    sparse::register(m)?;
    reduced::register(m)?;
    Ok(())
}

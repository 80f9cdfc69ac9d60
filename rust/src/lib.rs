//! hbr core: human–bus–road coupled vibration.
//!
//! The core is plain Rust (no pyo3): finite-element road model, sparse factorisation, Newmark time
//! stepping with moving wheel contact, vehicle subsystems. The Python bindings live in [`bindings`]
//! behind the `python` cargo feature, so `cargo test` exercises the core alone.

// Numerical code: `!(x > 0.0)` is deliberate (it is also true for NaN, so bad input is refused), and
// index loops mirror the formulas they implement.
#![allow(
    clippy::neg_cmp_op_on_partial_ord,
    clippy::nonminimal_bool,
    clippy::needless_range_loop
)]

pub mod buffer;
pub mod build_info;
pub mod dynamics;
pub mod error;
pub mod fe;
pub mod memory;
pub mod reduced;
pub mod sparse;
#[cfg(test)]
mod test_util;

#[cfg(feature = "python")]
mod bindings;

pub use error::{HbrError, Result};

//! The reduced road model: the FE road's dynamics projected on a small basis of load-dependent Ritz
//! vectors built from where the wheels load it, in coordinates where its mass and stiffness (and
//! Rayleigh damping) are diagonal, so a step costs O(basis) plus the footprints.
//!
//! * [`basis`] — the basis and its build: Krylov blocks with hbr's sparse factor, the a-posteriori
//!   estimate that chooses the basis size, the diagonal form.
//! * `dense` — the build's dense linear algebra: block products, the scaled symmetric eigen-solver,
//!   a Krylov block's M-orthonormalisation and its check.
//! * `load_space` — the loads a tyre on each wheel path can apply (the build's first block).
//! * `probe` — the moving unit load the a-posteriori estimate runs on each reduced model.
//! * [`road`] — [`road::ReducedRoad`], the core's [`crate::dynamics::Road`] on that basis.
//! * `lanes` — [`ReducedLanes`]: eight copies of the reduced road stepped together for a lockstep block
//!   of runs ([`crate::dynamics::lockstep`]).
//! * `track` — one contact's footprint load in the basis coordinates along x, interpolated exactly
//!   between the break points of its weights.
//! * `kernels` — the dot products and updates of its step, in SIMD-friendly form.

pub mod basis;
mod dense;
mod kernels;
mod lanes;
mod load_space;
mod probe;
pub mod road;
mod simd;
mod track;

pub use basis::{
    build_basis, BasisOptions, BuildReport, ReducedBasis, ReducedDamping, WheelPath, MODEL_VERSION,
};
pub use lanes::ReducedLanes;
pub use road::ReducedRoad;
pub use simd::Simd;

#[cfg(test)]
mod tests;

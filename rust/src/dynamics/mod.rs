//! Time integration of vehicles (linear subsystems with tyre contacts) over a road.
//!
//! * [`newmark`] — Newmark-β coefficients and their validation.
//! * [`profile`] — the roughness tracks sampled under the moving contacts.
//! * [`vehicle`] — a vehicle as plain matrices plus contact points, and its per-step update.
//! * [`road`] — what a road must answer each step, and the rigid road.
//! * [`linear_road`] — a flexible road from sparse M, C, K and its surface (the FE pavement, reduced roads).
//! * [`snapshots`] — a flexible road's displacement field kept every k-th step.
//! * [`history_product`] — the flexible road's Newmark history term M·xm + C·xc.
//! * [`batch`] — many rigid-road runs of one vehicle in lockstep (a campaign's inner loop).
//! * [`lockstep`] — many runs of one vehicle on copies of one flexible road, in lockstep (a campaign's
//!   inner loop on the reduced road).
//! * [`pass`] — one whole pass: all vehicles, all steps, one call; its general loop.
//! * `contact` — the contact forces of a step (monolithic, loss of contact, the paper's iteration).
//! * `rigid` — the rigid road's own loop (vehicles independent, one product per step).
//! * [`output`] — the histories a pass returns.

pub mod batch;
mod contact;
pub mod history_product;
pub mod linear_road;
pub mod lockstep;
pub mod newmark;
pub mod output;
pub mod pass;
pub mod profile;
mod rigid;
pub mod road;
pub mod snapshots;
pub mod vehicle;

pub use crate::fe::surface::{footprint_weights, Surface};
pub use batch::{simulate_batch, BatchOptions, BatchOutput, BatchRun, Record};
pub use linear_road::LinearRoad;
pub use lockstep::{simulate_lockstep, LaneResponse, LaneRoad, Lanes, LockstepOptions, ROAD_LANES};
pub use newmark::Newmark;
pub use output::{PassOutput, VehicleOutput, VEHICLE_HISTORIES};
pub use pass::{simulate_pass, Coupling, PassOptions};
pub use profile::RoughnessProfile;
pub use road::{ContactPlace, Footprint, RigidRoad, Road, RoadResponse, Step};
pub use snapshots::Snapshots;
pub use vehicle::{Contact, VehicleModel, VehicleRun};

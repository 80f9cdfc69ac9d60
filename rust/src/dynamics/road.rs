//! The road interface of the stepping loop.
//!
//! Each step the loop tells the road where the contacts are; the road answers with the downward
//! deflection d (m) of its surface under each contact as an affine function of the compressive
//! contact forces P (N):  d = d0 + G·P,  ḋ = v0 + H·P  (G, H: n_c × n_c, row-major).
//! The loop solves the contact forces exactly (monolithic step) and hands them back through
//! [`Road::commit`]. A rigid road has d = 0; the FE road and reduced roads implement the same trait,
//! so the loop is never rewritten for them.

use crate::dynamics::newmark::Newmark;
use crate::error::{HbrError, Result};
pub use crate::fe::surface::Footprint;
use crate::fe::surface::{footprint_weights, footprint_weights_into, Surface, Weights};

/// Where a contact is on the road this step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactPlace {
    /// Longitudinal position along the road (m).
    pub x: f64,
    /// Lateral position across the road (m).
    pub y: f64,
    /// Which vehicle (index into the pass's vehicles) and which of its contacts.
    pub vehicle: usize,
    pub contact: usize,
    /// The tyre's footprint around (x, y).
    pub footprint: Footprint,
}

impl ContactPlace {
    /// The weights of this contact's footprint on a flexible road's `surface` ([`footprint_weights`]);
    /// a footprint beyond the road's width is a simulation error at step `step` (time `t`, s) naming the
    /// vehicle and the contact.
    pub fn surface_weights(&self, surface: &Surface, step: usize, t: f64) -> Result<Weights> {
        footprint_weights(surface, self.x, self.y, &self.footprint)
            .map_err(|msg| self.off_road(step, t, msg))
    }

    /// [`ContactPlace::surface_weights`] written into `w` (a stepping loop's reused buffer).
    pub fn surface_weights_into(
        &self,
        surface: &Surface,
        step: usize,
        t: f64,
        w: &mut Weights,
    ) -> Result<()> {
        footprint_weights_into(surface, self.x, self.y, &self.footprint, w)
            .map_err(|msg| self.off_road(step, t, msg))
    }

    /// The error of a footprint that is off a flexible road's surface (`msg`: where it is), at step
    /// `step` (time `t`, s); step 0 is the start (the deflection at t = 0), later steps the pass.
    pub fn off_road(&self, step: usize, t: f64, msg: String) -> HbrError {
        let how = if step == 0 { "is off" } else { "left" };
        HbrError::Simulation {
            step,
            time: t,
            message: format!(
                "vehicle {}, contact {} {how} the road model: {msg}",
                self.vehicle, self.contact
            ),
        }
    }
}

/// A flexible road's static start `q0` checked: `n` values (`name` in the error), all finite.
pub(crate) fn check_initial_state(name: &str, q0: &[f64], n: usize) -> Result<()> {
    if q0.len() != n {
        return Err(HbrError::shape(
            name,
            format!("{n} values"),
            q0.len().to_string(),
        ));
    }
    if q0.iter().any(|v| !v.is_finite()) {
        return Err(HbrError::invalid(name, "contains NaN or inf"));
    }
    Ok(())
}

/// A flexible road's state after step `step` (time step `dt`, s): an error naming the first non-finite
/// entry ("`what` i is not finite").
pub(crate) fn check_finite_state(state: &[f64], what: &str, step: usize, dt: f64) -> Result<()> {
    match state.iter().position(|x| !x.is_finite()) {
        Some(i) => Err(HbrError::Simulation {
            step,
            time: step as f64 * dt,
            message: format!("{what} {i} is not finite"),
        }),
        None => Ok(()),
    }
}

/// A step of the pass, as the road is told it: its index (0 is the start) and time t = index·dt (s),
/// for the road's bookkeeping and its error messages.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Step {
    pub index: usize,
    pub time: f64,
}

impl Step {
    pub fn new(index: usize, time: f64) -> Self {
        Step { index, time }
    }
}

/// The road's affine answer for one step (see the module docs).
#[derive(Debug, Clone, Default)]
pub struct RoadResponse {
    pub d0: Vec<f64>,
    pub v0: Vec<f64>,
    pub g: Vec<f64>,
    pub h: Vec<f64>,
}

impl RoadResponse {
    pub fn zeros(n_contacts: usize) -> Self {
        RoadResponse {
            d0: vec![0.0; n_contacts],
            v0: vec![0.0; n_contacts],
            g: vec![0.0; n_contacts * n_contacts],
            h: vec![0.0; n_contacts * n_contacts],
        }
    }
}

/// What the stepping loop needs from a road model.
pub trait Road: Send {
    /// A rigid road answers d = 0 always; the loop then skips the contact solve.
    fn is_rigid(&self) -> bool;
    /// Called once before the first step with the contacts' places and static loads (N) at t = 0.
    fn start(
        &mut self,
        places: &[ContactPlace],
        static_forces: &[f64],
        newmark: &Newmark,
    ) -> Result<()>;
    /// The downward deflection (m) of the road surface under `places` in the current state (used at
    /// t = 0, before the first step).
    fn deflection(&self, places: &[ContactPlace], out: &mut [f64]) -> Result<()> {
        let _ = places;
        out.fill(0.0);
        Ok(())
    }
    /// The affine response for step `at` at the contacts' new places.
    fn predict(&mut self, at: Step, places: &[ContactPlace], out: &mut RoadResponse) -> Result<()>;
    /// Accept the solved compressive contact forces (N) of this step and advance the road state.
    fn commit(&mut self, places: &[ContactPlace], forces: &[f64]) -> Result<()>;
}

/// An undeformable road: the surface is the roughness profile itself.
#[derive(Debug, Clone, Default)]
pub struct RigidRoad;

impl Road for RigidRoad {
    fn is_rigid(&self) -> bool {
        true
    }
    fn start(&mut self, _: &[ContactPlace], _: &[f64], _: &Newmark) -> Result<()> {
        Ok(())
    }
    fn predict(&mut self, _: Step, _: &[ContactPlace], out: &mut RoadResponse) -> Result<()> {
        out.d0.fill(0.0);
        out.v0.fill(0.0);
        out.g.fill(0.0);
        out.h.fill(0.0);
        Ok(())
    }
    fn commit(&mut self, _: &[ContactPlace], _: &[f64]) -> Result<()> {
        Ok(())
    }
}

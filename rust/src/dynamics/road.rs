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

/// A tyre's footprint on the road surface: `count` rectangles `length` (along the road) × `width`
/// (across, m), side by side with centres `spacing` (m) apart across the road (dual tyres: count 2),
/// each carrying an equal share of the contact force as a uniform pressure. Length and width 0: a
/// point force (the paper's contact). Only a flexible road feels the footprint: it spreads the force
/// over the surface and averages the deflection over the same area (the same weights both ways).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Footprint {
    pub length: f64,
    pub width: f64,
    pub count: usize,
    pub spacing: f64,
}

impl Default for Footprint {
    fn default() -> Self {
        Footprint::POINT
    }
}

impl Footprint {
    pub const POINT: Footprint = Footprint {
        length: 0.0,
        width: 0.0,
        count: 1,
        spacing: 0.0,
    };

    pub fn validate(&self, name: &str) -> Result<()> {
        let ok = |v: f64| v.is_finite() && v >= 0.0;
        if !(ok(self.length) && ok(self.width) && ok(self.spacing)) || self.count == 0 {
            return Err(HbrError::invalid(
                name,
                format!(
                    "footprint length, width and spacing must be finite and >= 0 and count >= 1, got \
                     length = {}, width = {}, count = {}, spacing = {}",
                    self.length, self.width, self.count, self.spacing
                ),
            ));
        }
        if (self.length > 0.0) != (self.width > 0.0) {
            return Err(HbrError::invalid(
                name,
                format!(
                    "a footprint has both length and width > 0, or both 0 (a point), got length = {}, width = {}",
                    self.length, self.width
                ),
            ));
        }
        if self.length == 0.0 && self.count > 1 {
            return Err(HbrError::invalid(
                name,
                format!("a point contact is one point, got count = {}", self.count),
            ));
        }
        if self.count > 1 && self.spacing < self.width {
            return Err(HbrError::invalid(
                name,
                format!(
                    "footprint spacing {} m is below the tyre width {} m: the {} patches would overlap",
                    self.spacing, self.width, self.count
                ),
            ));
        }
        Ok(())
    }

    pub fn is_point(&self) -> bool {
        self.length == 0.0 && self.width == 0.0
    }

    /// Lateral offsets (m) of the patch centres from the contact point.
    pub fn offsets(&self) -> impl Iterator<Item = f64> + '_ {
        let mid = (self.count as f64 - 1.0) / 2.0;
        (0..self.count).map(move |k| (k as f64 - mid) * self.spacing)
    }
}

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
    /// The affine response for step `step` (time `t` = step·dt, s) at the contacts' new places.
    fn predict(
        &mut self,
        step: usize,
        t: f64,
        places: &[ContactPlace],
        out: &mut RoadResponse,
    ) -> Result<()>;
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
    fn predict(
        &mut self,
        _: usize,
        _: f64,
        _: &[ContactPlace],
        out: &mut RoadResponse,
    ) -> Result<()> {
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

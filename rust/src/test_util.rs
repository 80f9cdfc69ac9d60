//! Helpers shared by the unit tests.

use crate::dynamics::newmark::Newmark;
use crate::dynamics::profile::RoughnessProfile;
use crate::dynamics::road::{ContactPlace, Footprint, RigidRoad, Road, RoadResponse, Step};
use crate::dynamics::vehicle::{Contact, VehicleModel};
use crate::error::Result;

/// A seeded stream of uniform numbers in [−0.5, 0.5) (a 64-bit linear congruential generator):
/// reproducible test data without a dependency.
pub fn uniform(seed: u64) -> impl FnMut() -> f64 {
    let mut state = seed;
    move || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((state >> 11) as f64 / (1u64 << 53) as f64) - 0.5
    }
}

/// A quarter car: sprung mass on a suspension, unsprung mass on a tyre.
pub fn quarter_car(ct: f64) -> VehicleModel {
    let (ms, mu, ks, cs, kt) = (400.0, 40.0, 2.0e4, 1.5e3, 2.0e5);
    VehicleModel {
        n: 2,
        m: vec![ms, 0.0, 0.0, mu],
        c: vec![cs, -cs, -cs, cs],
        k: vec![ks, -ks, -ks, ks],
        contacts: vec![Contact {
            dof: 1,
            k: kt,
            c: ct,
            x: 0.0,
            y: 0.0,
            track: 0,
            static_force: (ms + mu) * 9.81,
            footprint: Footprint::POINT,
        }],
    }
}

pub fn sine_profile(amp: f64, wavelength: f64, len: f64, dx: f64) -> RoughnessProfile {
    let n = (len / dx) as usize + 1;
    let z = (0..n)
        .map(|i| amp * (2.0 * std::f64::consts::PI * i as f64 * dx / wavelength).sin())
        .collect();
    RoughnessProfile::new(0.0, dx, vec![z]).unwrap()
}

/// A rigid road that does not say so: the pass goes through the general contact solve.
pub struct UndeclaredRigidRoad;
impl Road for UndeclaredRigidRoad {
    fn is_rigid(&self) -> bool {
        false
    }
    fn start(&mut self, _: &[ContactPlace], _: &[f64], _: &Newmark) -> Result<()> {
        Ok(())
    }
    fn predict(&mut self, at: Step, p: &[ContactPlace], out: &mut RoadResponse) -> Result<()> {
        RigidRoad.predict(at, p, out)
    }
    fn commit(&mut self, _: &[ContactPlace], _: &[f64]) -> Result<()> {
        Ok(())
    }
}

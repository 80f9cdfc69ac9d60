//! Helpers shared by the unit tests.

use crate::dynamics::newmark::Newmark;
use crate::dynamics::output::PassOutput;
use crate::dynamics::pass::{simulate_pass, PassOptions};
use crate::dynamics::profile::RoughnessProfile;
use crate::dynamics::road::{ContactPlace, Footprint, RigidRoad, Road, RoadResponse, Step};
use crate::dynamics::vehicle::{Contact, VehicleModel, VehicleRun};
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

/// A quarter car: sprung mass `ms` (kg) on a suspension (`ks` N/m, `cs` N·s/m) over the unsprung mass
/// `mu` (kg) on one tyre (`kt` N/m, `ct` N·s/m).
#[derive(Debug, Clone, Copy)]
pub struct QuarterCar {
    pub ms: f64,
    pub mu: f64,
    pub ks: f64,
    pub cs: f64,
    pub kt: f64,
    pub ct: f64,
}

/// A light quarter car (440 kg on a 200 kN/m tyre).
pub const LIGHT_CAR: QuarterCar = QuarterCar {
    ms: 400.0,
    mu: 40.0,
    ks: 2.0e4,
    cs: 1.5e3,
    kt: 2.0e5,
    ct: 100.0,
};

impl QuarterCar {
    /// Its weight (N) with g = 9.81 m/s².
    pub fn weight(&self) -> f64 {
        (self.ms + self.mu) * 9.81
    }

    /// The two-DOF model (z_s, z_u) with the tyre's static force `static_force` (N) and `footprint`.
    pub fn model(&self, static_force: f64, footprint: Footprint) -> VehicleModel {
        let (ks, cs) = (self.ks, self.cs);
        VehicleModel {
            n: 2,
            m: vec![self.ms, 0.0, 0.0, self.mu],
            c: vec![cs, -cs, -cs, cs],
            k: vec![ks, -ks, -ks, ks],
            contacts: vec![Contact {
                dof: 1,
                k: self.kt,
                c: self.ct,
                x: 0.0,
                y: 0.0,
                track: 0,
                static_force,
                footprint,
            }],
        }
    }
}

/// [`LIGHT_CAR`] with tyre damping `ct` (N·s/m), its weight on a point tyre.
pub fn quarter_car(ct: f64) -> VehicleModel {
    let car = QuarterCar { ct, ..LIGHT_CAR };
    car.model(car.weight(), Footprint::POINT)
}

/// `model` starting at rest (q = q̇ = 0) at (`x0`, `y0`) m, driving at `speed` m/s.
pub fn run_from_rest(model: VehicleModel, x0: f64, y0: f64, speed: f64) -> VehicleRun {
    let n = model.n;
    VehicleRun {
        model,
        x0,
        y0,
        speed,
        q0: vec![0.0; n],
        v0: vec![0.0; n],
    }
}

/// One vehicle's pass over the rigid road.
pub fn rigid_pass(
    run: &VehicleRun,
    prof: &RoughnessProfile,
    nm: &Newmark,
    opts: &PassOptions,
) -> Result<PassOutput> {
    simulate_pass(std::slice::from_ref(run), &mut RigidRoad, prof, nm, opts)
}

/// The engineering strain (xx, yy, zz, yz, xz, xy) of the displacement field u = a·x + b.
pub fn voigt_strain(a: &[[f64; 3]; 3]) -> [f64; 6] {
    [
        a[0][0],
        a[1][1],
        a[2][2],
        a[1][2] + a[2][1],
        a[0][2] + a[2][0],
        a[0][1] + a[1][0],
    ]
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

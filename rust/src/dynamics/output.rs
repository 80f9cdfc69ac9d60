//! What a pass returns: each vehicle's time histories in one buffer, and the pass's own record.

use crate::buffer::Buffer;

/// Time histories of one vehicle, row-major (sample, DOF) or (sample, contact), all in one buffer
/// (one allocation, huge-page backed when large: see [`Buffer`]).
#[derive(Debug, Clone)]
pub struct VehicleOutput {
    pub n_dof: usize,
    pub n_contacts: usize,
    pub n_samples: usize,
    buf: Buffer,
}

/// The histories of a vehicle, in buffer order: name and values per sample.
pub const VEHICLE_HISTORIES: [&str; 7] = [
    "q",
    "v",
    "a",
    "contact_force",
    "road_deflection",
    "roughness",
    "contact_x",
];

/// Mutable views of all histories at once (see the accessors of [`VehicleOutput`] for units).
pub struct HistoriesMut<'a> {
    pub q: &'a mut [f64],
    pub v: &'a mut [f64],
    pub a: &'a mut [f64],
    pub contact_force: &'a mut [f64],
    pub road_deflection: &'a mut [f64],
    pub roughness: &'a mut [f64],
    pub contact_x: &'a mut [f64],
}

impl VehicleOutput {
    /// Values one sample of a vehicle's histories holds: q, q̇, q̈ per DOF and four per contact.
    pub fn values_per_sample(n_dof: usize, n_contacts: usize) -> usize {
        3 * n_dof + 4 * n_contacts
    }

    /// Histories of unspecified contents ([`Buffer::for_overwrite`]), for a pass that writes
    /// every value of every history (a large buffer dropped earlier is reused without zeroing).
    pub fn for_overwrite(n_dof: usize, n_contacts: usize, n_samples: usize) -> Self {
        let len = n_samples * Self::values_per_sample(n_dof, n_contacts);
        VehicleOutput {
            n_dof,
            n_contacts,
            n_samples,
            buf: Buffer::for_overwrite(len),
        }
    }

    /// (start, values per sample) of each history in [`VEHICLE_HISTORIES`] order.
    pub fn layout(&self) -> [(usize, usize); 7] {
        let (bn, bc) = (
            self.n_samples * self.n_dof,
            self.n_samples * self.n_contacts,
        );
        let (n, c) = (self.n_dof, self.n_contacts);
        [
            (0, n),
            (bn, n),
            (2 * bn, n),
            (3 * bn, c),
            (3 * bn + bc, c),
            (3 * bn + 2 * bc, c),
            (3 * bn + 3 * bc, c),
        ]
    }

    fn part(&self, k: usize) -> &[f64] {
        let (start, width) = self.layout()[k];
        &self.buf.as_slice()[start..start + width * self.n_samples]
    }

    /// Displacements from static equilibrium (m, rad).
    pub fn q(&self) -> &[f64] {
        self.part(0)
    }
    /// Velocities (m/s, rad/s).
    pub fn v(&self) -> &[f64] {
        self.part(1)
    }
    /// Accelerations (m/s², rad/s²).
    pub fn a(&self) -> &[f64] {
        self.part(2)
    }
    /// Total compressive tyre force (static + dynamic), N.
    pub fn contact_force(&self) -> &[f64] {
        self.part(3)
    }
    /// Downward road deflection under the contact (m), zero on a rigid road.
    pub fn road_deflection(&self) -> &[f64] {
        self.part(4)
    }
    /// Roughness elevation under the contact (m).
    pub fn roughness(&self) -> &[f64] {
        self.part(5)
    }
    /// The contact's position along the road (m).
    pub fn contact_x(&self) -> &[f64] {
        self.part(6)
    }

    pub fn histories_mut(&mut self) -> HistoriesMut<'_> {
        let (bn, bc) = (
            self.n_samples * self.n_dof,
            self.n_samples * self.n_contacts,
        );
        let s = self.buf.as_mut_slice();
        let (q, s) = s.split_at_mut(bn);
        let (v, s) = s.split_at_mut(bn);
        let (a, s) = s.split_at_mut(bn);
        let (contact_force, s) = s.split_at_mut(bc);
        let (road_deflection, s) = s.split_at_mut(bc);
        let (roughness, contact_x) = s.split_at_mut(bc);
        HistoriesMut {
            q,
            v,
            a,
            contact_force,
            road_deflection,
            roughness,
            contact_x,
        }
    }

    /// The whole buffer (for bindings that expose the histories as views of one allocation).
    pub fn into_buffer(self) -> Buffer {
        self.buf
    }
}

/// The result of [`simulate_pass`](crate::dynamics::simulate_pass): every vehicle's histories.
#[derive(Debug, Clone)]
pub struct PassOutput {
    pub dt: f64,
    pub n_samples: usize,
    pub vehicles: Vec<VehicleOutput>,
    /// Coupling iterations per step (1 for the monolithic step; 0 at t = 0 and on a rigid road).
    pub iterations: Vec<usize>,
}

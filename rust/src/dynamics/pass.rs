//! One pass: every vehicle over the road, every time step, in one call.

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Arc;

use nalgebra::{DMatrix, DVector};

use crate::dynamics::history::HistoryBuffer;
use crate::dynamics::newmark::Newmark;
use crate::dynamics::profile::RoughnessProfile;
use crate::dynamics::road::{ContactPlace, Footprint, Road, RoadResponse};
use crate::dynamics::vehicle::{VehicleRun, VehicleStepper};
use crate::error::{HbrError, Result};

/// Options of a pass.
#[derive(Debug, Clone, Default)]
pub struct PassOptions {
    /// Number of time steps (the output has n_steps + 1 samples, t = 0 included).
    pub n_steps: usize,
    /// Displacement magnitude (m or rad) beyond which the response is declared divergent.
    pub divergence_limit: f64,
    /// Steps done so far (polled by a progress display); set to n_steps at the end.
    pub progress: Option<Arc<AtomicUsize>>,
    /// Set to true from another thread to stop the pass with an error.
    pub cancel: Option<Arc<AtomicBool>>,
    /// How the road and the vehicles are coupled each step.
    pub coupling: Coupling,
    /// Allow loss of contact: a tyre cannot pull the road (its total force stays >= 0).
    pub contact_loss: bool,
}

/// Coupling of the road and the vehicles within a step.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum Coupling {
    /// Exact: the contact forces solve one small linear system per step (no iteration).
    #[default]
    Monolithic,
    /// The paper's stepwise iteration: road and vehicles alternate until the relative change of the
    /// contact displacements and forces are both <= `eps`, at most `max_iter` times.
    Iterative { eps: f64, max_iter: usize },
}

/// Time histories of one vehicle, row-major (sample, DOF) or (sample, contact), all in one buffer
/// (one allocation, huge-page backed when large: see [`HistoryBuffer`]).
#[derive(Debug, Clone)]
pub struct VehicleOutput {
    pub n_dof: usize,
    pub n_contacts: usize,
    pub n_samples: usize,
    buf: HistoryBuffer,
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
    pub fn zeroed(n_dof: usize, n_contacts: usize, n_samples: usize) -> Self {
        let len = n_samples * (3 * n_dof + 4 * n_contacts);
        VehicleOutput {
            n_dof,
            n_contacts,
            n_samples,
            buf: HistoryBuffer::zeroed(len),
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
    pub fn into_buffer(self) -> HistoryBuffer {
        self.buf
    }
}

#[derive(Debug, Clone)]
pub struct PassOutput {
    pub dt: f64,
    pub n_samples: usize,
    pub vehicles: Vec<VehicleOutput>,
    /// Coupling iterations per step (1 for the monolithic step; 0 at t = 0 and on a rigid road).
    pub iterations: Vec<usize>,
}

struct Live {
    stepper: VehicleStepper,
    state: Vec<f64>, // [q; q̇; q̈]
    q_new: Vec<f64>,
    x0: f64,
    y0: f64,
    speed: f64,
    dir: f64,
    cx: Vec<f64>,
    cy: Vec<f64>,
    track: Vec<usize>,
    footprint: Vec<Footprint>,
    out: VehicleOutput,
}

fn sample_contacts(
    live: &Live,
    vi: usize,
    t: f64,
    step: usize,
    profile: &RoughnessProfile,
    r: &mut [f64],
    rdot: &mut [f64],
    places: &mut Vec<ContactPlace>,
) -> Result<()> {
    for j in 0..live.stepper.nc {
        let x = live.x0 + live.speed * t + live.dir * live.cx[j];
        let y = live.y0 + live.dir * live.cy[j];
        let (rr, slope) = profile
            .sample(live.track[j], x)
            .ok_or_else(|| off_profile(vi, j, step, t, x, profile))?;
        r[j] = rr;
        rdot[j] = slope * live.speed;
        places.push(ContactPlace {
            x,
            y,
            vehicle: vi,
            contact: j,
            footprint: live.footprint[j],
        });
    }
    Ok(())
}

fn off_profile(
    vi: usize,
    j: usize,
    step: usize,
    t: f64,
    x: f64,
    profile: &RoughnessProfile,
) -> HbrError {
    let (a, b) = profile.extent();
    HbrError::Simulation {
        step,
        time: t,
        message: format!(
            "vehicle {vi}, contact {j} is at x = {x:.3} m, outside the roughness profile [{a:.3}, {b:.3}] m; \
             lengthen the profile or shorten the pass"
        ),
    }
}

/// The error for a vehicle whose state left the bounds (|q| > limit, or NaN/inf in q or q̇).
fn diverged(vi: usize, step: usize, t: f64, q: &[f64], v: &[f64], limit: f64) -> HbrError {
    let i = (0..q.len())
        .find(|&i| !(q[i].abs() <= limit && q[i].is_finite() && v[i].is_finite()))
        .unwrap_or(0);
    HbrError::Simulation {
        step,
        time: t,
        message: format!(
            "vehicle {vi}: DOF {i} diverged (q = {:e}, limit {limit:e}); reduce dt or check the model",
            q[i]
        ),
    }
}

/// Run the pass. Vehicles interact only through the road.
pub fn simulate_pass(
    runs: &[VehicleRun],
    road: &mut dyn Road,
    profile: &RoughnessProfile,
    nm: &Newmark,
    opts: &PassOptions,
) -> Result<PassOutput> {
    if runs.is_empty() {
        return Err(HbrError::invalid(
            "vehicles",
            "a pass needs at least one vehicle",
        ));
    }
    if opts.n_steps == 0 {
        return Err(HbrError::invalid(
            "n_steps",
            "a pass needs at least one time step",
        ));
    }
    if opts.contact_loss && matches!(opts.coupling, Coupling::Iterative { .. }) {
        return Err(HbrError::invalid(
            "contact_loss",
            "loss of contact needs coupling = monolithic",
        ));
    }
    if let Coupling::Iterative { eps, max_iter } = opts.coupling {
        if !(eps > 0.0 && eps.is_finite()) || max_iter == 0 {
            return Err(HbrError::invalid(
                "coupling",
                format!("iterative coupling needs eps > 0 and max_iter >= 1, got eps = {eps}, max_iter = {max_iter}"),
            ));
        }
    }
    let limit = if opts.divergence_limit > 0.0 {
        opts.divergence_limit
    } else {
        1.0e3
    };
    let ns = opts.n_steps + 1;
    let dt = nm.dt;
    let a = nm.constants();

    let mut lives = Vec::with_capacity(runs.len());
    for (vi, run) in runs.iter().enumerate() {
        let name = format!("vehicles[{vi}]");
        let stepper = VehicleStepper::new(&run.model, nm, &name)?;
        let n = stepper.n;
        if run.q0.len() != n || run.v0.len() != n {
            return Err(HbrError::shape(
                format!("{name}.q0/v0"),
                format!("{n} values"),
                run.q0.len().to_string(),
            ));
        }
        if !(run.speed.is_finite() && run.speed != 0.0)
            || !run.x0.is_finite()
            || !run.y0.is_finite()
        {
            return Err(HbrError::invalid(
                format!("{name}.speed"),
                format!("must be finite and non-zero, got {}", run.speed),
            ));
        }
        for ct in &run.model.contacts {
            if ct.track >= profile.n_tracks() {
                return Err(HbrError::invalid(
                    format!("{name}.contacts.track"),
                    format!(
                        "track {} does not exist; the profile has {} track(s)",
                        ct.track,
                        profile.n_tracks()
                    ),
                ));
            }
        }
        let nc = stepper.nc;
        let mut state = vec![0.0; 3 * n];
        state[..n].copy_from_slice(&run.q0);
        state[n..2 * n].copy_from_slice(&run.v0);
        let out = VehicleOutput::zeroed(n, nc, ns);
        lives.push(Live {
            q_new: vec![0.0; n],
            x0: run.x0,
            y0: run.y0,
            speed: run.speed,
            dir: run.speed.signum(),
            cx: run.model.contacts.iter().map(|c| c.x).collect(),
            cy: run.model.contacts.iter().map(|c| c.y).collect(),
            track: run.model.contacts.iter().map(|c| c.track).collect(),
            footprint: run.model.contacts.iter().map(|c| c.footprint).collect(),
            stepper,
            state,
            out,
        });
    }
    let nc_total: usize = lives.iter().map(|l| l.stepper.nc).sum();
    let offsets: Vec<usize> = lives
        .iter()
        .scan(0usize, |acc, l| {
            let o = *acc;
            *acc += l.stepper.nc;
            Some(o)
        })
        .collect();

    let mut r = vec![0.0; nc_total];
    let mut rdot = vec![0.0; nc_total];
    let mut f = vec![0.0; nc_total];
    let mut p_force = vec![0.0; nc_total];
    let mut d = vec![0.0; nc_total];
    let mut places: Vec<ContactPlace> = Vec::with_capacity(nc_total);
    let mut resp = RoadResponse::zeros(nc_total);

    // t = 0: the road is at rest in its initial state (undeformed, or preloaded by the vehicles' weight).
    for (vi, live) in lives.iter().enumerate() {
        let o = offsets[vi];
        let nc = live.stepper.nc;
        sample_contacts(
            live,
            vi,
            0.0,
            0,
            profile,
            &mut r[o..o + nc],
            &mut rdot[o..o + nc],
            &mut places,
        )?;
    }
    let statics: Vec<f64> = lives
        .iter()
        .flat_map(|l| l.stepper.p_static.iter().copied())
        .collect();
    road.start(&places, &statics, nm)?;
    road.deflection(&places, &mut d)?;
    for (vi, live) in lives.iter_mut().enumerate() {
        let (n, o, st) = (live.stepper.n, offsets[vi], &live.stepper);
        for j in 0..st.nc {
            // The road is at rest: ḋ = 0.
            f[o + j] = st.k[j] * (r[o + j] - d[o + j]) + st.c[j] * rdot[o + j];
        }
        let acc = st.acceleration(&live.state[..n], &live.state[n..2 * n], &f[o..o + st.nc]);
        live.state[2 * n..].copy_from_slice(&acc);
        record(
            live,
            0,
            &f[o..o + st.nc],
            &r[o..o + st.nc],
            &d[o..o + st.nc],
            &places[o..o + st.nc],
        );
    }

    if road.is_rigid() && !opts.contact_loss {
        // Vehicles on a rigid road do not interact: each runs its whole pass alone, in a tight loop.
        // The fault reported is the one the general loop, stepping all vehicles together, would meet
        // first: the earliest step; at one step, leaving the profile before diverging, lower vehicle
        // and contact indices first.
        let mut fault: Option<HbrError> = None;
        for (vi, live) in lives.iter().enumerate() {
            if let Some(e) = first_off_profile(live, vi, profile, nm, opts.n_steps) {
                keep_earliest(&mut fault, e);
            }
        }
        let run_to = fault
            .as_ref()
            .map_or(opts.n_steps, |e| fault_step(e).saturating_sub(1));
        let nv = lives.len();
        for (vi, live) in lives.iter_mut().enumerate() {
            if let Some(e) = rigid_run(live, vi, nv, profile, nm, opts, limit, run_to)? {
                keep_earliest(&mut fault, e);
            }
        }
        if let Some(e) = fault {
            return Err(e);
        }
        if let Some(p) = &opts.progress {
            p.store(opts.n_steps, Ordering::Relaxed);
        }
        return Ok(PassOutput {
            dt,
            n_samples: ns,
            vehicles: lives.into_iter().map(|l| l.out).collect(),
            iterations: vec![0; ns],
        });
    }

    let mut iterations = vec![0usize; ns];
    let mut z_free = vec![0.0; nc_total];
    let mut zd_free = vec![0.0; nc_total];
    for step in 1..ns {
        let t = step as f64 * dt;
        if let Some(c) = &opts.cancel {
            if c.load(Ordering::Relaxed) {
                return Err(HbrError::Simulation {
                    step,
                    time: t,
                    message: "cancelled".into(),
                });
            }
        }
        places.clear();
        for (vi, live) in lives.iter_mut().enumerate() {
            let o = offsets[vi];
            let nc = live.stepper.nc;
            sample_contacts(
                live,
                vi,
                t,
                step,
                profile,
                &mut r[o..o + nc],
                &mut rdot[o..o + nc],
                &mut places,
            )?;
            let n = live.stepper.n;
            live.stepper.free_displacement(&live.state, &mut live.q_new);
            for j in 0..nc {
                let dof = live.stepper.dof[j];
                z_free[o + j] = live.q_new[dof];
                zd_free[o + j] = a[1] * (live.q_new[dof] - live.state[dof])
                    - a[4] * live.state[n + dof]
                    - a[5] * live.state[2 * n + dof];
            }
        }
        // (A rigid road without loss of contact never gets here: it has its own loop above.)
        road.predict(step, t, &places, &mut resp)?;
        let sys = ContactSystem::new(&lives, &offsets, &resp, &r, &rdot, &z_free, &zd_free, a[1]);
        let fail = |message: String| HbrError::Simulation {
            step,
            time: t,
            message,
        };
        iterations[step] = match opts.coupling {
            Coupling::Monolithic => sys
                .solve(opts.contact_loss, &mut f, &mut p_force)
                .map_err(fail)?,
            Coupling::Iterative { eps, max_iter } => sys
                .iterate(eps, max_iter, opts.contact_loss, &mut f, &mut p_force)
                .map_err(fail)?,
        };
        for i in 0..nc_total {
            d[i] = resp.d0[i]
                + (0..nc_total)
                    .map(|j| resp.g[i * nc_total + j] * p_force[j])
                    .sum::<f64>();
        }
        for (vi, live) in lives.iter_mut().enumerate() {
            let o = offsets[vi];
            let (n, nc) = (live.stepper.n, live.stepper.nc);
            live.stepper.add_input(&f[o..o + nc], &mut live.q_new);
            let (q, rest) = live.state.split_at_mut(n);
            let (v, acc) = rest.split_at_mut(n);
            for i in 0..n {
                let q1 = live.q_new[i];
                let a1 = a[0] * (q1 - q[i]) - a[2] * v[i] - a[3] * acc[i];
                v[i] += a[6] * acc[i] + a[7] * a1;
                acc[i] = a1;
                q[i] = q1;
            }
            if (0..n).any(|i| !(q[i].abs() <= limit && q[i].is_finite() && v[i].is_finite())) {
                return Err(diverged(vi, step, t, q, v, limit));
            }
            record(
                live,
                step,
                &f[o..o + nc],
                &r[o..o + nc],
                &d[o..o + nc],
                &places[o..o + nc],
            );
            for j in 0..nc {
                p_force[o + j] = live.out.contact_force()[step * nc + j];
            }
        }
        if opts.contact_loss {
            // A lifted tyre's force is zero, not what the tyre law says of the overlap.
            for (vi, live) in lives.iter_mut().enumerate() {
                let nc = live.stepper.nc;
                for j in 0..nc {
                    let v = &mut live.out.histories_mut().contact_force[step * nc + j];
                    *v = v.max(0.0);
                    p_force[offsets[vi] + j] = *v;
                }
            }
        }
        if !road.is_rigid() {
            road.commit(&places, &p_force)?;
        }
        if let Some(p) = &opts.progress {
            p.store(step, Ordering::Relaxed);
        }
    }
    Ok(PassOutput {
        dt,
        n_samples: ns,
        vehicles: lives.into_iter().map(|l| l.out).collect(),
        iterations,
    })
}

/// The step at which a simulation fault happened (0 for other errors).
fn fault_step(e: &HbrError) -> usize {
    match e {
        HbrError::Simulation { step, .. } => *step,
        _ => 0,
    }
}

/// Keep `e` if it happened strictly before the fault kept so far.
fn keep_earliest(kept: &mut Option<HbrError>, e: HbrError) {
    if kept.as_ref().is_none_or(|k| fault_step(&e) < fault_step(k)) {
        *kept = Some(e);
    }
}

/// The first step at which a contact of this vehicle is off the profile, as an error; None if the
/// whole pass stays on it (a contact's x is linear in time: inside at both ends is inside throughout).
fn first_off_profile(
    live: &Live,
    vi: usize,
    profile: &RoughnessProfile,
    nm: &Newmark,
    n_steps: usize,
) -> Option<HbrError> {
    let dt = nm.dt;
    let x_at = |j: usize, s: usize| live.x0 + live.speed * (s as f64 * dt) + live.dir * live.cx[j];
    let off = |j: usize, s: usize| profile.sample(live.track[j], x_at(j, s)).is_none();
    let mut first: Option<(usize, usize)> = None;
    for j in 0..live.stepper.nc {
        if off(j, 0) || off(j, n_steps) {
            let s = (0..=n_steps).find(|&s| off(j, s)).unwrap_or(n_steps);
            if first.is_none_or(|(s0, _)| s < s0) {
                first = Some((s, j));
            }
        }
    }
    first.map(|(s, j)| off_profile(vi, j, s, s as f64 * dt, x_at(j, s), profile))
}

/// One vehicle's pass on a rigid road, steps 1..=`run_to` (sample 0 already recorded; the contacts'
/// paths checked against the profile by [`first_off_profile`]): each step samples the roughness under
/// the contacts, forms the road input f = k∘r + c∘ṙ, and takes the Newmark step as one product
/// q₁ = [P | S]·[q; q̇; q̈; f]. Returns the divergence fault, if any; Err only when cancelled.
#[allow(clippy::too_many_arguments)]
fn rigid_run(
    live: &mut Live,
    vi: usize,
    n_vehicles: usize,
    profile: &RoughnessProfile,
    nm: &Newmark,
    opts: &PassOptions,
    limit: f64,
    run_to: usize,
) -> Result<Option<HbrError>> {
    let (n, nc) = (live.stepper.n, live.stepper.nc);
    let n_steps = opts.n_steps;
    let dt = nm.dt;
    let a = nm.constants();
    let m3 = 3 * n;
    // x = [q; q̇; q̈; f]: the state and this step's road input, the operand of the step product.
    let mut x = vec![0.0; m3 + nc];
    x[..m3].copy_from_slice(&live.state);
    let mut q1 = vec![0.0; n];
    let mut rough = vec![0.0; nc];
    let st = &live.stepper;
    let out = live.out.histories_mut();
    for step in 1..=run_to {
        if step % 1024 == 0 {
            if let Some(c) = &opts.cancel {
                if c.load(Ordering::Relaxed) {
                    return Err(HbrError::Simulation {
                        step,
                        time: step as f64 * dt,
                        message: "cancelled".into(),
                    });
                }
            }
            if let Some(p) = &opts.progress {
                p.store((vi * n_steps + step) / n_vehicles, Ordering::Relaxed);
            }
        }
        let t = step as f64 * dt;
        for j in 0..nc {
            let xc = live.x0 + live.speed * t + live.dir * live.cx[j];
            // Checked above: the contact is on the profile.
            let (r, slope) = profile.sample(live.track[j], xc).unwrap_or((0.0, 0.0));
            rough[j] = r;
            x[m3 + j] = st.k[j] * r + st.c[j] * (slope * live.speed);
            out.contact_x[step * nc + j] = xc;
        }
        st.step_displacement(&x, &mut q1);
        let (q, rest) = x.split_at_mut(n);
        let (v, rest) = rest.split_at_mut(n);
        let (acc, f) = rest.split_at_mut(n);
        let mut ok = true;
        for i in 0..n {
            let a1 = a[0] * (q1[i] - q[i]) - a[2] * v[i] - a[3] * acc[i];
            v[i] += a[6] * acc[i] + a[7] * a1;
            acc[i] = a1;
            q[i] = q1[i];
            // NaN fails both comparisons.
            ok &= q1[i].abs() <= limit && q1[i].abs() < f64::INFINITY && v[i].abs() < f64::INFINITY;
        }
        if !ok {
            return Ok(Some(diverged(vi, step, t, q, v, limit)));
        }
        out.q[step * n..(step + 1) * n].copy_from_slice(q);
        out.v[step * n..(step + 1) * n].copy_from_slice(v);
        out.a[step * n..(step + 1) * n].copy_from_slice(acc);
        for j in 0..nc {
            let dof = st.dof[j];
            // P = P_s + k(u_g − z) + c(u̇_g − ż) with k·u_g + c·u̇_g = f (the road deflection stays 0).
            out.contact_force[step * nc + j] =
                st.p_static[j] + f[j] - st.k[j] * q[dof] - st.c[j] * v[dof];
            out.roughness[step * nc + j] = rough[j];
        }
    }
    live.state.copy_from_slice(&x[..m3]);
    Ok(None)
}

/// Store sample `step` of a vehicle; the contact force follows from the tyre law on the new state.
fn record(live: &mut Live, step: usize, f: &[f64], r: &[f64], d: &[f64], places: &[ContactPlace]) {
    let (n, nc) = (live.stepper.n, live.stepper.nc);
    let st = &live.stepper;
    let out = live.out.histories_mut();
    out.q[step * n..(step + 1) * n].copy_from_slice(&live.state[..n]);
    out.v[step * n..(step + 1) * n].copy_from_slice(&live.state[n..2 * n]);
    out.a[step * n..(step + 1) * n].copy_from_slice(&live.state[2 * n..]);
    for j in 0..nc {
        let dof = st.dof[j];
        // P = P_s + k(u_g − z) + c(u̇_g − ż) with k·u_g + c·u̇_g = f.
        out.contact_force[step * nc + j] =
            st.p_static[j] + f[j] - st.k[j] * live.state[dof] - st.c[j] * live.state[n + dof];
        out.road_deflection[step * nc + j] = d[j];
        out.roughness[step * nc + j] = r[j];
        out.contact_x[step * nc + j] = places[j].x;
    }
}

/// The contact problem of one step (see road.rs for d = d0 + G·P, ḋ = v0 + H·P).
///
/// Per vehicle the compressive tyre forces are P = P0 + B·f, with B = I − diag(k + a1·c)·A_q and
/// P0 = P_s − k∘z_free − c∘ż_free, where f is the road input k∘u_g + c∘u̇_g on the wheel DOFs. On the road
/// f = f_known − (K·G + C·H)·P with f_known = k∘(r − d0) + c∘(ṙ − v0). A lifted tyre (loss of contact)
/// carries P = 0 instead, its f being whatever makes its force vanish.
struct ContactSystem {
    nt: usize,
    p0: DVector<f64>,
    b: DMatrix<f64>,
    kg_ch: DMatrix<f64>,
    f_known: DVector<f64>,
    g: DMatrix<f64>,
    d0: DVector<f64>,
}

impl ContactSystem {
    #[allow(clippy::too_many_arguments)]
    fn new(
        lives: &[Live],
        offsets: &[usize],
        resp: &RoadResponse,
        r: &[f64],
        rdot: &[f64],
        z_free: &[f64],
        zd_free: &[f64],
        a1: f64,
    ) -> Self {
        let nt = r.len();
        let mut kd = vec![0.0; nt];
        let mut cd = vec![0.0; nt];
        let mut p0 = DVector::<f64>::zeros(nt);
        let mut b = DMatrix::<f64>::zeros(nt, nt);
        for (vi, live) in lives.iter().enumerate() {
            let st = &live.stepper;
            let o = offsets[vi];
            for i in 0..st.nc {
                kd[o + i] = st.k[i];
                cd[o + i] = st.c[i];
                p0[o + i] = st.p_static[i] - st.k[i] * z_free[o + i] - st.c[i] * zd_free[o + i];
                for j in 0..st.nc {
                    b[(o + i, o + j)] = f64::from(u8::from(i == j))
                        - (st.k[i] + a1 * st.c[i]) * st.a_q[i * st.nc + j];
                }
            }
        }
        let g = DMatrix::from_row_slice(nt, nt, &resp.g);
        let h = DMatrix::from_row_slice(nt, nt, &resp.h);
        let kg_ch = DMatrix::from_fn(nt, nt, |i, j| kd[i] * g[(i, j)] + cd[i] * h[(i, j)]);
        let f_known = DVector::from_fn(nt, |i, _| {
            kd[i] * (r[i] - resp.d0[i]) + cd[i] * (rdot[i] - resp.v0[i])
        });
        let d0 = DVector::from_column_slice(&resp.d0);
        ContactSystem {
            nt,
            p0,
            b,
            kg_ch,
            f_known,
            g,
            d0,
        }
    }

    /// Exact solve with the given tyres lifted; returns (f, P).
    fn solve_active(
        &self,
        lifted: &[bool],
    ) -> std::result::Result<(DVector<f64>, DVector<f64>), String> {
        let nt = self.nt;
        // Unknown f. Attached rows: f + (KG + CH)(P0 + B f) = f_known. Lifted rows: (P0 + B f)_i = 0.
        let kb = &self.kg_ch * &self.b;
        let kp0 = &self.kg_ch * &self.p0;
        let mut lhs = DMatrix::<f64>::zeros(nt, nt);
        let mut rhs = DVector::<f64>::zeros(nt);
        for i in 0..nt {
            if lifted[i] {
                lhs.set_row(i, &self.b.row(i));
                rhs[i] = -self.p0[i];
            } else {
                for j in 0..nt {
                    lhs[(i, j)] = kb[(i, j)] + f64::from(u8::from(i == j));
                }
                rhs[i] = self.f_known[i] - kp0[i];
            }
        }
        let f = lhs
            .lu()
            .solve(&rhs)
            .ok_or("the contact system is singular")?;
        let p = &self.p0 + &self.b * &f;
        if f.iter().chain(p.iter()).any(|v| !v.is_finite()) {
            return Err("contact forces are not finite".into());
        }
        Ok((f, p))
    }

    /// The monolithic step; with `contact_loss`, an active-set loop over lifted tyres. Returns 1.
    fn solve(
        &self,
        contact_loss: bool,
        f: &mut [f64],
        p: &mut [f64],
    ) -> std::result::Result<usize, String> {
        let mut lifted = vec![false; self.nt];
        for _ in 0..=2 * self.nt + 1 {
            let (fv, pv) = self.solve_active(&lifted)?;
            if !contact_loss {
                f.copy_from_slice(fv.as_slice());
                p.copy_from_slice(pv.as_slice());
                return Ok(1);
            }
            // Force the tyre law would give on the road's input: attach where it compresses.
            let road_f = &self.f_known - &self.kg_ch * pv.map(|v| v.max(0.0));
            let mut changed = false;
            for i in 0..self.nt {
                let would = if lifted[i] {
                    pv[i] + (road_f[i] - fv[i])
                } else {
                    pv[i]
                };
                let lift = would < 0.0;
                changed |= lift != lifted[i];
                lifted[i] = lift;
            }
            if !changed {
                f.copy_from_slice(fv.as_slice());
                p.copy_from_slice(pv.as_slice());
                return Ok(1);
            }
        }
        Err("the loss-of-contact active set did not settle".into())
    }

    /// The paper's stepwise iteration: road displacement from the current forces, vehicle response to
    /// that displacement, new forces; until both relative changes are <= eps. Returns the iteration count.
    fn iterate(
        &self,
        eps: f64,
        max_iter: usize,
        contact_loss: bool,
        f: &mut [f64],
        p: &mut [f64],
    ) -> std::result::Result<usize, String> {
        // Start from the forces of the previous step.
        let mut pv = DVector::from_column_slice(p);
        let mut d_prev = &self.d0 + &self.g * &pv;
        for it in 1..=max_iter {
            let fv = &self.f_known - &self.kg_ch * &pv;
            let mut p_new = &self.p0 + &self.b * &fv;
            if contact_loss {
                p_new.apply(|v| *v = v.max(0.0));
            }
            let d = &self.d0 + &self.g * &p_new;
            let dp = (&p_new - &pv).norm() / p_new.norm().max(f64::MIN_POSITIVE);
            let dd = (&d - &d_prev).norm() / d.norm().max(f64::MIN_POSITIVE);
            if !(dp.is_finite() && dd.is_finite()) {
                return Err(format!(
                    "the coupling iteration produced non-finite values at iteration {it}"
                ));
            }
            pv = p_new;
            d_prev = d;
            if dp <= eps && dd <= eps {
                let fv = &self.f_known - &self.kg_ch * &pv;
                f.copy_from_slice(fv.as_slice());
                p.copy_from_slice(pv.as_slice());
                return Ok(it);
            }
        }
        Err(format!(
            "the coupling iteration did not converge to eps = {eps} in {max_iter} iterations \
             (use coupling=\"monolithic\", a smaller dt, or more iterations)"
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::road::RigidRoad;
    use crate::dynamics::vehicle::{Contact, VehicleModel};

    /// A quarter car: sprung mass on a suspension, unsprung mass on a tyre.
    fn quarter_car(ct: f64) -> VehicleModel {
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

    fn sine_profile(amp: f64, wavelength: f64, len: f64, dx: f64) -> RoughnessProfile {
        let n = (len / dx) as usize + 1;
        let z = (0..n)
            .map(|i| amp * (2.0 * std::f64::consts::PI * i as f64 * dx / wavelength).sin())
            .collect();
        RoughnessProfile::new(0.0, dx, vec![z]).unwrap()
    }

    #[test]
    fn smooth_road_gives_zero_response() {
        let run = VehicleRun {
            model: quarter_car(100.0),
            x0: 0.0,
            y0: 0.0,
            speed: 10.0,
            q0: vec![0.0; 2],
            v0: vec![0.0; 2],
        };
        let prof = RoughnessProfile::flat(1, 0.0, 200.0);
        let nm = Newmark::average_acceleration(1e-3).unwrap();
        let out = simulate_pass(
            &[run],
            &mut RigidRoad,
            &prof,
            &nm,
            &PassOptions {
                n_steps: 1000,
                ..Default::default()
            },
        )
        .unwrap();
        assert!(out.vehicles[0].q().iter().all(|&v| v == 0.0));
        let p = &out.vehicles[0].contact_force();
        assert!(p.iter().all(|&v| (v - 440.0 * 9.81).abs() < 1e-9));
    }

    /// A rigid road that does not say so: the pass goes through the general contact solve.
    struct UndeclaredRigidRoad;
    impl Road for UndeclaredRigidRoad {
        fn is_rigid(&self) -> bool {
            false
        }
        fn start(&mut self, _: &[ContactPlace], _: &[f64], _: &Newmark) -> Result<()> {
            Ok(())
        }
        fn predict(
            &mut self,
            s: usize,
            t: f64,
            p: &[ContactPlace],
            out: &mut RoadResponse,
        ) -> Result<()> {
            RigidRoad.predict(s, t, p, out)
        }
        fn commit(&mut self, _: &[ContactPlace], _: &[f64]) -> Result<()> {
            Ok(())
        }
    }

    /// The rigid road's own loop (one product per step, no contact solve) and the general loop give
    /// the same pass, for two vehicles driving in opposite directions.
    #[test]
    fn rigid_fast_path_equals_the_general_loop() {
        let prof = sine_profile(0.01, 3.7, 300.0, 0.05);
        let nm = Newmark::average_acceleration(1e-3).unwrap();
        let opts = PassOptions {
            n_steps: 4000,
            ..Default::default()
        };
        let runs = [
            VehicleRun {
                model: quarter_car(150.0),
                x0: 20.0,
                y0: 0.0,
                speed: 12.0,
                q0: vec![0.002, -0.001],
                v0: vec![0.0, 0.05],
            },
            VehicleRun {
                model: quarter_car(80.0),
                x0: 280.0,
                y0: 0.0,
                speed: -15.0,
                q0: vec![0.0; 2],
                v0: vec![0.0; 2],
            },
        ];
        let fast = simulate_pass(&runs, &mut RigidRoad, &prof, &nm, &opts).unwrap();
        let general = simulate_pass(&runs, &mut UndeclaredRigidRoad, &prof, &nm, &opts).unwrap();
        for (f, g) in fast.vehicles.iter().zip(&general.vehicles) {
            let scale = g.q().iter().fold(0.0f64, |m, v| m.max(v.abs()));
            assert!(scale > 1e-3);
            for (name, a, b, tol) in [
                ("q", f.q(), g.q(), 1e-12 * scale),
                ("contact_force", f.contact_force(), g.contact_force(), 1e-6),
                ("roughness", f.roughness(), g.roughness(), 1e-15),
                ("contact_x", f.contact_x(), g.contact_x(), 1e-12),
            ] {
                let e = a
                    .iter()
                    .zip(b)
                    .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
                assert!(e <= tol, "{name}: fast and general paths differ by {e}");
            }
        }
    }

    /// A cancel flag stops a pass with an error naming the step, on both loops; two vehicles leaving the
    /// profile report the earliest step, whichever vehicle it is, on both loops alike.
    #[test]
    fn cancel_and_the_earliest_fault() {
        use std::sync::atomic::AtomicBool;
        let prof = sine_profile(0.01, 3.7, 300.0, 0.05);
        let nm = Newmark::average_acceleration(1e-3).unwrap();
        let run = |x0: f64, speed: f64| VehicleRun {
            model: quarter_car(100.0),
            x0,
            y0: 0.0,
            speed,
            q0: vec![0.0; 2],
            v0: vec![0.0; 2],
        };
        let cancel = Arc::new(AtomicBool::new(true));
        let opts = PassOptions {
            n_steps: 5000,
            cancel: Some(Arc::clone(&cancel)),
            ..Default::default()
        };
        for road in [&mut RigidRoad as &mut dyn Road, &mut UndeclaredRigidRoad] {
            let e = simulate_pass(&[run(10.0, 10.0)], road, &prof, &nm, &opts).unwrap_err();
            let HbrError::Simulation { step, message, .. } = e else {
                panic!("not a simulation error: {e}")
            };
            assert!(
                message.contains("cancelled") && step <= 1024,
                "{step}: {message}"
            );
        }
        // Vehicle 0 leaves the far end (300 m) at t = 2.9 s, vehicle 1 the near end (0 m) at t = 0.5 s.
        let runs = [run(271.0, 10.0), run(5.0, -10.0)];
        let opts = PassOptions {
            n_steps: 5000,
            ..Default::default()
        };
        let mut seen = Vec::new();
        for road in [&mut RigidRoad as &mut dyn Road, &mut UndeclaredRigidRoad] {
            let e = simulate_pass(&runs, road, &prof, &nm, &opts).unwrap_err();
            assert!(e.to_string().contains("vehicle 1, contact 0"), "{e}");
            seen.push(fault_step(&e));
        }
        assert_eq!(seen[0], seen[1]);
        assert_eq!(seen[0], 501);
    }

    /// A massless spring road, preloaded by the static loads (it deflects by (P − P_s)/k), under an
    /// undamped tyre is a softer tyre in series on a rigid road.
    struct SpringRoad {
        k: f64,
        statics: Vec<f64>,
    }
    impl Road for SpringRoad {
        fn is_rigid(&self) -> bool {
            false
        }
        fn start(&mut self, _: &[ContactPlace], statics: &[f64], _: &Newmark) -> Result<()> {
            self.statics = statics.to_vec();
            Ok(())
        }
        fn predict(
            &mut self,
            _: usize,
            _: f64,
            places: &[ContactPlace],
            out: &mut RoadResponse,
        ) -> Result<()> {
            let n = places.len();
            for i in 0..n {
                out.d0[i] = -self.statics[i] / self.k;
            }
            out.v0.fill(0.0);
            out.h.fill(0.0);
            out.g.fill(0.0);
            for i in 0..n {
                out.g[i * n + i] = 1.0 / self.k;
            }
            Ok(())
        }
        fn commit(&mut self, _: &[ContactPlace], _: &[f64]) -> Result<()> {
            Ok(())
        }
    }

    #[test]
    fn flexible_contact_solve_matches_series_spring() {
        let (kt, kr) = (2.0e5, 3.0e5);
        let prof = sine_profile(0.01, 5.0, 300.0, 0.05);
        let nm = Newmark::average_acceleration(1e-3).unwrap();
        let opts = PassOptions {
            n_steps: 5000,
            ..Default::default()
        };
        let mk = |k: f64| {
            let mut m = quarter_car(0.0);
            m.contacts[0].k = k;
            VehicleRun {
                model: m,
                x0: 10.0,
                y0: 0.0,
                speed: 15.0,
                q0: vec![0.0; 2],
                v0: vec![0.0; 2],
            }
        };
        let flex = simulate_pass(
            &[mk(kt)],
            &mut SpringRoad {
                k: kr,
                statics: vec![],
            },
            &prof,
            &nm,
            &opts,
        )
        .unwrap();
        let series = simulate_pass(
            &[mk(kt * kr / (kt + kr))],
            &mut RigidRoad,
            &prof,
            &nm,
            &opts,
        )
        .unwrap();
        let (a, b) = (flex.vehicles[0].q(), series.vehicles[0].q());
        let scale = b.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let err = a
            .iter()
            .zip(b)
            .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
        assert!(scale > 1e-3, "the test must excite the car");
        assert!(
            err < 1e-9 * scale.max(1.0),
            "flexible vs series: max error {err}, scale {scale}"
        );
        // The spring's deflection is the dynamic force over its stiffness; forces agree with the series tyre.
        let v = &flex.vehicles[0];
        let ps = v.contact_force()[0];
        for s in 1..v.contact_force().len() {
            assert!((v.road_deflection()[s] * kr - (v.contact_force()[s] - ps)).abs() < 1e-6 * ps);
            assert!(
                (v.contact_force()[s] - series.vehicles[0].contact_force()[s]).abs() < 1e-6 * ps
            );
        }
    }

    #[test]
    fn leaving_the_profile_is_an_error_with_step_and_time() {
        let run = VehicleRun {
            model: quarter_car(100.0),
            x0: 0.0,
            y0: 0.0,
            speed: 10.0,
            q0: vec![0.0; 2],
            v0: vec![0.0; 2],
        };
        let prof = sine_profile(0.01, 5.0, 5.0, 0.05);
        let nm = Newmark::average_acceleration(1e-3).unwrap();
        let err = simulate_pass(
            &[run],
            &mut RigidRoad,
            &prof,
            &nm,
            &PassOptions {
                n_steps: 1000,
                ..Default::default()
            },
        )
        .unwrap_err();
        match err {
            HbrError::Simulation {
                step,
                time,
                message,
            } => {
                assert_eq!(step, 501);
                assert!((time - 0.501).abs() < 1e-12);
                assert!(message.contains("outside the roughness profile"));
            }
            e => panic!("unexpected error {e:?}"),
        }
    }

    #[test]
    fn loss_of_contact_keeps_tyre_forces_non_negative_and_frees_the_wheel() {
        // A 6 cm drop at 20 m/s: the wheel leaves the road, flies, lands.
        let dx = 0.01;
        let z: Vec<f64> = (0..40_000)
            .map(|i| if (i as f64) * dx < 30.0 { 0.0 } else { -0.06 })
            .collect();
        let prof = RoughnessProfile::new(0.0, dx, vec![z]).unwrap();
        let nm = Newmark::average_acceleration(2.5e-4).unwrap();
        let run = VehicleRun {
            model: quarter_car(100.0),
            x0: 5.0,
            y0: 0.0,
            speed: 20.0,
            q0: vec![0.0; 2],
            v0: vec![0.0; 2],
        };
        let base = PassOptions {
            n_steps: 8000,
            ..Default::default()
        };
        let free = simulate_pass(
            std::slice::from_ref(&run),
            &mut RigidRoad,
            &prof,
            &nm,
            &base,
        )
        .unwrap();
        assert!(
            free.vehicles[0].contact_force().iter().any(|&p| p < 0.0),
            "without contact loss the tyre pulls"
        );
        let opts = PassOptions {
            contact_loss: true,
            ..base
        };
        let out = simulate_pass(
            std::slice::from_ref(&run),
            &mut RigidRoad,
            &prof,
            &nm,
            &opts,
        )
        .unwrap();
        let v = &out.vehicles[0];
        assert!(v.contact_force().iter().all(|&p| p >= 0.0));
        let lifted: Vec<usize> = (0..out.n_samples)
            .filter(|&s| v.contact_force()[s] == 0.0)
            .collect();
        assert!(
            lifted.len() > 20,
            "the wheel must fly for a while, lifted {} samples",
            lifted.len()
        );
        // In flight the wheel obeys its equation without the tyre: mu·a = ks(zs − zu) + cs(ż_s − ż_u) − P_s.
        let (ms, mu, ks, cs) = (400.0, 40.0, 2.0e4, 1.5e3);
        let ps = (ms + mu) * 9.81;
        for &s in lifted.iter().filter(|&&s| s > 0) {
            let (zs, zu) = (v.q()[2 * s], v.q()[2 * s + 1]);
            let (vs, vu) = (v.v()[2 * s], v.v()[2 * s + 1]);
            let res = mu * v.a()[2 * s + 1] - (ks * (zs - zu) + cs * (vs - vu) - ps);
            assert!(res.abs() < 1e-6 * ps, "sample {s}: residual {res}");
        }
    }
}

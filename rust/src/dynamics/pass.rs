//! One pass: every vehicle over the road, every time step, in one call.
//!
//! The general loop lives here: each step the contacts are sampled, the vehicles' free responses and the
//! road's affine answer are solved together for the contact forces ([`contact`](super::contact)), and
//! vehicles and road advance. A rigid road without loss of contact has its own loop
//! ([`rigid`](super::rigid)); the outputs are in [`output`](super::output).

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Arc;

use crate::dynamics::contact::ContactSystem;
use crate::dynamics::newmark::{advance, velocity, Newmark};
use crate::dynamics::output::{PassOutput, VehicleOutput};
use crate::dynamics::profile::RoughnessProfile;
use crate::dynamics::rigid::{fault_step, first_off_profile, keep_earliest, rigid_run};
use crate::dynamics::road::{ContactPlace, Footprint, Road, RoadResponse, Step};
use crate::dynamics::vehicle::{VehicleRun, VehicleStepper};
use crate::error::{HbrError, Result};
use crate::memory::check_available;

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

/// A vehicle during the pass: its stepper, state, path and histories.
pub(super) struct Live {
    pub(super) stepper: VehicleStepper,
    pub(super) state: Vec<f64>, // [q; q̇; q̈]
    pub(super) q_new: Vec<f64>,
    pub(super) x0: f64,
    pub(super) y0: f64,
    pub(super) speed: f64,
    pub(super) dir: f64,
    pub(super) cx: Vec<f64>,
    pub(super) cy: Vec<f64>,
    pub(super) track: Vec<usize>,
    pub(super) footprint: Vec<Footprint>,
    pub(super) out: VehicleOutput,
}

/// Where contact `j` of vehicle `vi` is at time `t` (s).
#[inline(always)]
pub(super) fn contact_place(live: &Live, vi: usize, j: usize, t: f64) -> ContactPlace {
    ContactPlace {
        x: live.x0 + live.speed * t + live.dir * live.cx[j],
        y: live.y0 + live.dir * live.cy[j],
        vehicle: vi,
        contact: j,
        footprint: live.footprint[j],
    }
}

/// Vehicle `vi`'s contacts at step `at`: their road heights `r` (m) and rates `rdot` (m/s), and their
/// places appended to `places`; a contact off the profile is an error.
pub(super) fn sample_contacts(
    live: &Live,
    vi: usize,
    at: Step,
    profile: &RoughnessProfile,
    r: &mut [f64],
    rdot: &mut [f64],
    places: &mut Vec<ContactPlace>,
) -> Result<()> {
    let (step, t) = (at.index, at.time);
    for j in 0..live.stepper.nc {
        let place = contact_place(live, vi, j, t);
        let (rr, slope) = profile
            .sample(live.track[j], place.x)
            .ok_or_else(|| off_profile(vi, j, step, t, place.x, profile))?;
        r[j] = rr;
        rdot[j] = slope * live.speed;
        places.push(place);
    }
    Ok(())
}

pub(super) fn off_profile(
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

/// Whether one DOF's state is within the bounds: |q| ≤ limit, q and q̇ finite (NaN fails every
/// comparison). No short-circuit, so that checks over many DOFs or lanes compile to SIMD.
#[inline(always)]
pub(super) fn in_bounds(q: f64, v: f64, limit: f64) -> bool {
    (q.abs() <= limit) & (q.abs() < f64::INFINITY) & (v.abs() < f64::INFINITY)
}

/// The error for a vehicle whose state left the bounds (|q| > limit, or NaN/inf in q or q̇).
pub(super) fn diverged(
    vi: usize,
    step: usize,
    t: f64,
    q: &[f64],
    v: &[f64],
    limit: f64,
) -> HbrError {
    let i = (0..q.len())
        .find(|&i| !in_bounds(q[i], v[i], limit))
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

/// The displacement magnitude (m or rad) beyond which a state is divergent: `requested` when > 0, else
/// 1e3.
pub(super) fn divergence_limit(requested: f64) -> f64 {
    if requested > 0.0 {
        requested
    } else {
        1.0e3
    }
}

/// The coupling options of a pass checked: the iteration's eps > 0 and max_iter >= 1, loss of contact
/// only with the monolithic step.
pub(super) fn check_coupling(coupling: Coupling, contact_loss: bool) -> Result<()> {
    if contact_loss && matches!(coupling, Coupling::Iterative { .. }) {
        return Err(HbrError::invalid(
            "contact_loss",
            "loss of contact needs coupling = monolithic",
        ));
    }
    if let Coupling::Iterative { eps, max_iter } = coupling {
        if !(eps > 0.0 && eps.is_finite()) || max_iter == 0 {
            return Err(HbrError::invalid(
                "coupling",
                format!("iterative coupling needs eps > 0 and max_iter >= 1, got eps = {eps}, max_iter = {max_iter}"),
            ));
        }
    }
    Ok(())
}

/// The vehicles of a pass, validated, with their steppers and histories to be written (refused before
/// allocating when the histories could not fit), and the divergence limit of `opts`.
pub(super) fn new_lives(
    runs: &[VehicleRun],
    profile: &RoughnessProfile,
    nm: &Newmark,
    opts: &PassOptions,
) -> Result<(Vec<Live>, f64)> {
    new_lives_with(runs, profile, nm, opts, None)
}

/// [`new_lives`], the steppers copied from `stepper` when given: the runs of a batch drive one
/// vehicle, whose stepper (~40 µs to form, its dense solves) is formed once for all of them.
pub(super) fn new_lives_with(
    runs: &[VehicleRun],
    profile: &RoughnessProfile,
    nm: &Newmark,
    opts: &PassOptions,
    stepper: Option<&VehicleStepper>,
) -> Result<(Vec<Live>, f64)> {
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
    check_coupling(opts.coupling, opts.contact_loss)?;
    let limit = divergence_limit(opts.divergence_limit);
    let ns = opts.n_steps.saturating_add(1);
    // The histories are sized by the user's dt and distance: refuse them before allocating.
    let values_per_sample: usize = runs
        .iter()
        .map(|r| VehicleOutput::values_per_sample(r.model.n, r.model.contacts.len()))
        .sum::<usize>()
        + 1; // the iteration count per step
    check_available(
        &format!(
            "the time histories of this pass ({} vehicle(s), {ns} samples of {values_per_sample} values)",
            runs.len()
        ),
        ns.saturating_mul(values_per_sample).saturating_mul(8),
        "use a larger dt, a shorter distance or lead-in, or a higher speed",
    )?;

    let mut lives = Vec::with_capacity(runs.len());
    for (vi, run) in runs.iter().enumerate() {
        let name = format!("vehicles[{vi}]");
        let stepper = match stepper {
            Some(st) => st.clone(),
            None => VehicleStepper::new(&run.model, nm, &name)?,
        };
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
        // Every history is written at every sample by the loops (the rigid one zeroes the road
        // deflection), so a reused buffer needs no zeroing.
        let out = VehicleOutput::for_overwrite(n, nc, ns);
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
    Ok((lives, limit))
}

/// Sample 0 of a pass: the road at rest in its initial state (undeformed, or preloaded by the vehicles'
/// weight), each vehicle's acceleration from its equation of motion, all recorded. Returns the road
/// input forces f at t = 0 (all contacts, in `offsets` order).
pub(super) fn start_at_rest(
    lives: &mut [Live],
    offsets: &[usize],
    road: &mut dyn Road,
    profile: &RoughnessProfile,
    nm: &Newmark,
) -> Result<Vec<f64>> {
    let nc_total: usize = lives.iter().map(|l| l.stepper.nc).sum();
    let mut r = vec![0.0; nc_total];
    let mut rdot = vec![0.0; nc_total];
    let mut f = vec![0.0; nc_total];
    let mut d = vec![0.0; nc_total];
    let mut places: Vec<ContactPlace> = Vec::with_capacity(nc_total);
    for (vi, live) in lives.iter().enumerate() {
        let o = offsets[vi];
        let nc = live.stepper.nc;
        sample_contacts(
            live,
            vi,
            Step::new(0, 0.0),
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
    Ok(f)
}

/// Run the pass. Vehicles interact only through the road.
pub fn simulate_pass(
    runs: &[VehicleRun],
    road: &mut dyn Road,
    profile: &RoughnessProfile,
    nm: &Newmark,
    opts: &PassOptions,
) -> Result<PassOutput> {
    let (mut lives, limit) = new_lives(runs, profile, nm, opts)?;
    let ns = opts.n_steps.saturating_add(1);
    let dt = nm.dt;
    let a = nm.constants();
    let nc_total: usize = lives.iter().map(|l| l.stepper.nc).sum();
    let offsets: Vec<usize> = lives
        .iter()
        .scan(0usize, |acc, l| {
            let o = *acc;
            *acc += l.stepper.nc;
            Some(o)
        })
        .collect();
    let mut f = start_at_rest(&mut lives, &offsets, road, profile, nm)?;
    let mut r = vec![0.0; nc_total];
    let mut rdot = vec![0.0; nc_total];
    let mut p_force = vec![0.0; nc_total];
    let mut d = vec![0.0; nc_total];
    let mut places: Vec<ContactPlace> = Vec::with_capacity(nc_total);
    let mut resp = RoadResponse::zeros(nc_total);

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
    let mut sys = ContactSystem::new(nc_total);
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
                Step::new(step, t),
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
                zd_free[o + j] = velocity(
                    &a,
                    live.q_new[dof],
                    live.state[dof],
                    live.state[n + dof],
                    live.state[2 * n + dof],
                );
            }
        }
        // (A rigid road without loss of contact never gets here: it has its own loop above.)
        road.predict(Step::new(step, t), &places, &mut resp)?;
        sys.set(
            lives
                .iter()
                .map(|l| &l.stepper)
                .zip(offsets.iter().copied()),
            &resp,
            &r,
            &rdot,
            &z_free,
            &zd_free,
            a[1],
        );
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
                (v[i], acc[i]) = advance(&a, live.q_new[i], q[i], v[i], acc[i]);
                q[i] = live.q_new[i];
            }
            if (0..n).any(|i| !in_bounds(q[i], v[i], limit)) {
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

/// Store sample `step` of a vehicle; the contact force follows from the tyre law on the new state.
pub(super) fn record(
    live: &mut Live,
    step: usize,
    f: &[f64],
    r: &[f64],
    d: &[f64],
    places: &[ContactPlace],
) {
    let (n, nc) = (live.stepper.n, live.stepper.nc);
    let st = &live.stepper;
    let out = live.out.histories_mut();
    out.q[step * n..(step + 1) * n].copy_from_slice(&live.state[..n]);
    out.v[step * n..(step + 1) * n].copy_from_slice(&live.state[n..2 * n]);
    out.a[step * n..(step + 1) * n].copy_from_slice(&live.state[2 * n..]);
    for j in 0..nc {
        out.contact_force[step * nc + j] =
            st.tyre_force(j, f[j], &live.state[..n], &live.state[n..2 * n]);
        out.road_deflection[step * nc + j] = d[j];
        out.roughness[step * nc + j] = r[j];
        out.contact_x[step * nc + j] = places[j].x;
    }
}

#[cfg(test)]
mod tests;

//! Many runs of one vehicle on one flexible road model, in lockstep: a Monte Carlo campaign's inner
//! loop on the reduced road.
//!
//! The runs of a campaign on the reduced road differ in their roughness (and so in their contact
//! forces), not in where their tyres are: same vehicle, start, speed and number of steps. Their roads
//! are independent copies of one model (each run has its own road state), so what depends on the tyres'
//! places alone — the footprint loads in the road's coordinates, the road's flexibility G between the
//! contacts — is formed once per step for all of them, and the road's per-coordinate work runs with the
//! runs along the SIMD lanes ([`LaneRoad`], e.g. [`crate::reduced::ReducedLanes`]). Everything else of
//! a step is the general loop's ([`pass`](super::pass)), run by run: the vehicle's free response, the
//! contact solve (monolithic or iterative, loss of contact), Newmark's update, the divergence check,
//! the records. A run's arithmetic never mixes with another's, so its answer does not depend on which
//! block or lane it ran in; it equals its own single pass to round-off, the road's sums being taken
//! in another order (~1e-13 relative in the forces; see the road).

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use crate::dynamics::batch::{check_cancelled, check_history_memory, BatchRun};
use crate::dynamics::contact::ContactSystem;
use crate::dynamics::newmark::{advance, velocity, Newmark};
use crate::dynamics::output::VehicleOutput;
use crate::dynamics::pass::{
    check_coupling, contact_place, diverged, divergence_limit, in_bounds, new_lives, record,
    sample_contacts, Coupling, Live, PassOptions,
};
use crate::dynamics::road::{ContactPlace, RoadResponse, Step};
use crate::dynamics::vehicle::VehicleModel;
use crate::error::{HbrError, Result};

/// Runs a lockstep road steps together (two AVX2 registers of f64: eight lanes measured 7 % more campaign
/// runs a second than four, 2026-12-25).
pub const ROAD_LANES: usize = 8;

/// One value per lane.
pub type Lanes = [f64; ROAD_LANES];

/// The road's affine answer for one step of a lockstep block: per contact and lane d0 and v0; the
/// flexibility G and H = a1·G (n_c × n_c, row-major), the same for every lane (see road.rs).
#[derive(Debug, Clone, Default)]
pub struct LaneResponse {
    pub d0: Vec<Lanes>,
    pub v0: Vec<Lanes>,
    pub g: Vec<f64>,
    pub h: Vec<f64>,
}

impl LaneResponse {
    pub fn zeros(nc: usize) -> Self {
        LaneResponse {
            d0: vec![[0.0; ROAD_LANES]; nc],
            v0: vec![[0.0; ROAD_LANES]; nc],
            g: vec![0.0; nc * nc],
            h: vec![0.0; nc * nc],
        }
    }
}

/// [`crate::dynamics::Road`] for [`ROAD_LANES`] independent copies of one road, the contacts at the
/// same places in every copy.
pub trait LaneRoad: Send {
    /// Called once before the first step with the contacts' places at t = 0 (checks them, forms what
    /// the Newmark constants fix); every lane starts in the road's initial state, at rest.
    fn start(&mut self, places: &[ContactPlace], nm: &Newmark) -> Result<()>;
    /// Each lane's downward deflection (m) under `places` in its current state.
    fn deflection(&self, places: &[ContactPlace], out: &mut [Lanes]) -> Result<()>;
    /// The affine response of step `at` at the contacts' new places.
    fn predict(&mut self, at: Step, places: &[ContactPlace], out: &mut LaneResponse) -> Result<()>;
    /// Accept each lane's compressive contact forces (N, per contact) and advance; a lane whose
    /// state is no longer finite gets its error in `failed` (the others go on).
    fn commit(&mut self, forces: &[Lanes], failed: &mut [Option<HbrError>]) -> Result<()>;
    /// [`commit`](Self::commit), and where the road can, the response of the next step `next` at
    /// `places` into `out` in the same pass over its state (as [`predict`](Self::predict) would give
    /// it); returns whether it did (else the caller predicts the next step).
    fn commit_and_predict(
        &mut self,
        forces: &[Lanes],
        failed: &mut [Option<HbrError>],
        _next: Step,
        _places: &[ContactPlace],
        _out: &mut LaneResponse,
    ) -> Result<bool> {
        self.commit(forces, failed)?;
        Ok(false)
    }
    /// Stop stepping `lane` (its run ended or failed): its state is zeroed and stays zero.
    fn retire(&mut self, lane: usize);
}

/// Options of a lockstep batch.
#[derive(Debug, Clone, Default)]
pub struct LockstepOptions {
    /// Displacement magnitude (m or rad) beyond which a run is declared divergent (≤ 0: 1e3).
    pub divergence_limit: f64,
    pub coupling: Coupling,
    pub contact_loss: bool,
    /// Threads over blocks of runs (≥ 1); the results do not depend on it.
    pub threads: usize,
    /// Set to true from another thread to stop the batch with an error.
    pub cancel: Option<Arc<AtomicBool>>,
}

/// Simulate every run of `runs` with vehicle `model`, each on its own copy of the road that
/// `new_road` makes (one per block of [`ROAD_LANES`] runs). All runs must share their start, lateral
/// offset, speed and number of steps (their tyres are then at the same places every step). The outer
/// error is the call's (bad model, options or sizes, runs that do not share their places, the road
/// refusing the contacts, cancelled); each run's own fault (off its profile, diverged, a contact solve
/// that fails) is its entry, as its single pass would report it.
pub fn simulate_lockstep<R: LaneRoad>(
    model: &VehicleModel,
    runs: &[BatchRun],
    new_road: impl Fn() -> Result<R> + Sync,
    nm: &Newmark,
    opts: &LockstepOptions,
) -> Result<Vec<Result<VehicleOutput>>> {
    model.validate("model")?;
    let Some(first) = runs.first() else {
        return Err(HbrError::invalid("runs", "a batch needs at least one run"));
    };
    if opts.threads == 0 {
        return Err(HbrError::invalid(
            "threads",
            "must be >= 1 (1: this thread only)",
        ));
    }
    check_coupling(opts.coupling, opts.contact_loss)?;
    for (i, r) in runs.iter().enumerate() {
        let same = r.x0.to_bits() == first.x0.to_bits()
            && r.y0.to_bits() == first.y0.to_bits()
            && r.speed.to_bits() == first.speed.to_bits()
            && r.n_steps == first.n_steps;
        if !same {
            return Err(HbrError::invalid(
                format!("runs[{i}]"),
                format!(
                    "a lockstep batch on a flexible road needs every run at the same start, lateral offset, \
                     speed and number of steps (runs[0]: x0 = {}, y0 = {}, speed = {}, {} steps; runs[{i}]: \
                     x0 = {}, y0 = {}, speed = {}, {} steps)",
                    first.x0, first.y0, first.speed, first.n_steps, r.x0, r.y0, r.speed, r.n_steps
                ),
            ));
        }
    }
    // Every history of VehicleOutput, and the iteration count per step, as the general loop keeps them.
    let per_sample = VehicleOutput::values_per_sample(model.n, model.contacts.len()) + 1;
    check_history_memory(runs, per_sample)?;
    let blocks: Vec<&[BatchRun]> = runs.chunks(ROAD_LANES).collect();
    let per_thread = blocks.len().div_ceil(opts.threads).max(1);
    let results: Vec<Result<Vec<Result<VehicleOutput>>>> = std::thread::scope(|scope| {
        let handles: Vec<_> = blocks
            .chunks(per_thread)
            .map(|group| {
                let new_road = &new_road;
                scope.spawn(move || {
                    group
                        .iter()
                        .map(|block| {
                            let mut road = new_road()?;
                            step_block(model, block, &mut road, nm, opts)
                        })
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        handles
            .into_iter()
            .flat_map(|h| h.join().expect("lockstep worker panicked"))
            .collect()
    });
    let mut out = Vec::with_capacity(runs.len());
    for block in results {
        out.extend(block?);
    }
    check_cancelled(opts.cancel.as_deref())?;
    Ok(out)
}

/// One run of a block while it steps: its vehicle, contact solve and buffers; `fault` once it failed.
struct Member {
    live: Live,
    sys: ContactSystem,
    r: Vec<f64>,
    rdot: Vec<f64>,
    f: Vec<f64>,
    p: Vec<f64>,
    d: Vec<f64>,
    z_free: Vec<f64>,
    zd_free: Vec<f64>,
    places: Vec<ContactPlace>,
    resp: RoadResponse,
    fault: Option<HbrError>,
}

/// Step the ≤ ROAD_LANES runs of `block` (sharing their places) to the end on `road`.
fn step_block<R: LaneRoad>(
    model: &VehicleModel,
    block: &[BatchRun],
    road: &mut R,
    nm: &Newmark,
    opts: &LockstepOptions,
) -> Result<Vec<Result<VehicleOutput>>> {
    let n_steps = block[0].n_steps;
    let pass_opts = PassOptions {
        n_steps,
        divergence_limit: opts.divergence_limit,
        coupling: opts.coupling,
        contact_loss: opts.contact_loss,
        ..Default::default()
    };
    let nc = model.contacts.len();
    let a = nm.constants();
    let dt = nm.dt;
    // Each run's vehicle, as its single pass validates and starts it (a run that cannot start is its
    // own error; its lane is retired).
    let mut members: Vec<std::result::Result<Member, HbrError>> = block
        .iter()
        .map(|r| {
            let (mut lives, _) = new_lives(&[r.vehicle(model)], r.profile, nm, &pass_opts)?;
            Ok(Member {
                live: lives.remove(0),
                sys: ContactSystem::new(nc),
                r: vec![0.0; nc],
                rdot: vec![0.0; nc],
                f: vec![0.0; nc],
                p: vec![0.0; nc],
                d: vec![0.0; nc],
                z_free: vec![0.0; nc],
                zd_free: vec![0.0; nc],
                places: Vec::with_capacity(nc),
                resp: RoadResponse::zeros(nc),
                fault: None,
            })
        })
        .collect();
    let limit = divergence_limit(opts.divergence_limit);

    // Sample 0: every lane's road at rest in its initial state; the places are the same for all runs.
    let sample = |m: &mut Member, at: Step, profile| -> Result<()> {
        m.places.clear();
        sample_contacts(
            &m.live,
            0,
            at,
            profile,
            &mut m.r,
            &mut m.rdot,
            &mut m.places,
        )
    };
    let mut shared: Option<Vec<ContactPlace>> = None;
    for (m, run) in members.iter_mut().zip(block) {
        if let Ok(m) = m {
            if let Err(e) = sample(m, Step::new(0, 0.0), run.profile) {
                m.fault = Some(e);
            } else if shared.is_none() {
                shared = Some(m.places.clone());
            }
        }
    }
    for lane in block.len()..ROAD_LANES {
        road.retire(lane);
    }
    let Some(mut places) = shared else {
        // No run could start: each reports its own error.
        return Ok(finish(members));
    };
    road.start(&places, nm)?;
    let mut defl = vec![[0.0; ROAD_LANES]; nc];
    road.deflection(&places, &mut defl)?;
    for (lane, m) in members.iter_mut().enumerate() {
        let Ok(m) = m else {
            road.retire(lane);
            continue;
        };
        if m.fault.is_some() {
            road.retire(lane);
            continue;
        }
        let st = &m.live.stepper;
        let n = st.n;
        for j in 0..nc {
            m.d[j] = defl[j][lane];
            m.f[j] = st.k[j] * (m.r[j] - m.d[j]) + st.c[j] * m.rdot[j];
        }
        let acc = st.acceleration(&m.live.state[..n], &m.live.state[n..2 * n], &m.f);
        m.live.state[2 * n..].copy_from_slice(&acc);
        // m.p stays zero: the general loop's first step starts its iteration from P = 0 too.
        record(&mut m.live, 0, &m.f, &m.r, &m.d, &m.places);
    }

    let mut lresp = LaneResponse::zeros(nc);
    let mut forces = vec![[0.0; ROAD_LANES]; nc];
    let mut failed: Vec<Option<HbrError>> = (0..ROAD_LANES).map(|_| None).collect();
    let mut next_places: Vec<ContactPlace> = Vec::with_capacity(nc);
    let mut predicted = false;
    for step in 1..=n_steps {
        let t = step as f64 * dt;
        if opts
            .cancel
            .as_ref()
            .is_some_and(|c| c.load(Ordering::Relaxed))
        {
            return Err(HbrError::Simulation {
                step,
                time: t,
                message: "cancelled".into(),
            });
        }
        let at = Step::new(step, t);
        let mut any = false;
        for (m, run) in members.iter_mut().zip(block) {
            let Ok(m) = m else { continue };
            if m.fault.is_some() {
                continue;
            }
            if let Err(e) = sample(m, at, run.profile) {
                m.fault = Some(e);
                continue;
            }
            if !any {
                places.clone_from(&m.places);
                any = true;
            }
            let live = &mut m.live;
            let n = live.stepper.n;
            live.stepper.free_displacement(&live.state, &mut live.q_new);
            for j in 0..nc {
                let dof = live.stepper.dof[j];
                m.z_free[j] = live.q_new[dof];
                m.zd_free[j] = velocity(
                    &a,
                    live.q_new[dof],
                    live.state[dof],
                    live.state[n + dof],
                    live.state[2 * n + dof],
                );
            }
        }
        retire_faulty(road, &mut members);
        if !any {
            break;
        }
        if !predicted {
            road.predict(at, &places, &mut lresp)?;
        }
        for (lane, m) in members.iter_mut().enumerate() {
            let Ok(m) = m else { continue };
            if m.fault.is_some() {
                forces.iter_mut().for_each(|f| f[lane] = 0.0);
                continue;
            }
            if let Err(e) = step_member(m, lane, &lresp, at, &a, limit, opts) {
                m.fault = Some(e);
                forces.iter_mut().for_each(|f| f[lane] = 0.0);
                continue;
            }
            for j in 0..nc {
                forces[j][lane] = m.p[j];
            }
        }
        for lane in block.len()..ROAD_LANES {
            forces.iter_mut().for_each(|f| f[lane] = 0.0);
        }
        retire_faulty(road, &mut members);
        // The next step's places (every run's: they share them) let the road form its response in
        // the commit's pass over its state.
        let next = members.iter().find_map(|m| match m {
            Ok(m) if m.fault.is_none() && step < n_steps => Some(&m.live),
            _ => None,
        });
        predicted = match next {
            Some(live) => {
                let next = Step::new(step + 1, (step + 1) as f64 * dt);
                next_places.clear();
                next_places.extend((0..nc).map(|j| contact_place(live, 0, j, next.time)));
                road.commit_and_predict(&forces, &mut failed, next, &next_places, &mut lresp)?
            }
            None => {
                road.commit(&forces, &mut failed)?;
                false
            }
        };
        for (lane, slot) in failed.iter_mut().enumerate() {
            if let Some(e) = slot.take() {
                if let Some(Ok(m)) = members.get_mut(lane) {
                    if m.fault.is_none() {
                        m.fault = Some(e);
                    }
                }
                road.retire(lane);
            }
        }
    }
    Ok(finish(members))
}

/// Retire the road lanes of the runs that failed this step (a retired lane stays zero: retiring it
/// again changes nothing).
fn retire_faulty<R: LaneRoad>(road: &mut R, members: &mut [std::result::Result<Member, HbrError>]) {
    for (lane, m) in members.iter().enumerate() {
        if let Ok(m) = m {
            if m.fault.is_some() {
                road.retire(lane);
            }
        }
    }
}

/// One run's step after the road's prediction: its contact solve, Newmark update, bounds check and
/// records (the general loop's, [`crate::dynamics::simulate_pass`]); its compressive forces in `m.p`.
fn step_member(
    m: &mut Member,
    lane: usize,
    lresp: &LaneResponse,
    at: Step,
    a: &[f64; 8],
    limit: f64,
    opts: &LockstepOptions,
) -> Result<()> {
    let (step, t) = (at.index, at.time);
    let nc = m.p.len();
    for j in 0..nc {
        m.resp.d0[j] = lresp.d0[j][lane];
        m.resp.v0[j] = lresp.v0[j][lane];
    }
    m.resp.g.copy_from_slice(&lresp.g);
    m.resp.h.copy_from_slice(&lresp.h);
    m.sys.set(
        std::iter::once((&m.live.stepper, 0)),
        &m.resp,
        &m.r,
        &m.rdot,
        &m.z_free,
        &m.zd_free,
        a[1],
    );
    let fail = |message: String| HbrError::Simulation {
        step,
        time: t,
        message,
    };
    match opts.coupling {
        Coupling::Monolithic => m.sys.solve(opts.contact_loss, &mut m.f, &mut m.p),
        Coupling::Iterative { eps, max_iter } => {
            m.sys
                .iterate(eps, max_iter, opts.contact_loss, &mut m.f, &mut m.p)
        }
    }
    .map_err(fail)?;
    for i in 0..nc {
        m.d[i] = m.resp.d0[i] + (0..nc).map(|j| m.resp.g[i * nc + j] * m.p[j]).sum::<f64>();
    }
    let live = &mut m.live;
    let n = live.stepper.n;
    live.stepper.add_input(&m.f, &mut live.q_new);
    let (q, rest) = live.state.split_at_mut(n);
    let (v, acc) = rest.split_at_mut(n);
    for i in 0..n {
        (v[i], acc[i]) = advance(a, live.q_new[i], q[i], v[i], acc[i]);
        q[i] = live.q_new[i];
    }
    if (0..n).any(|i| !in_bounds(q[i], v[i], limit)) {
        return Err(diverged(0, step, t, q, v, limit));
    }
    record(live, step, &m.f, &m.r, &m.d, &m.places);
    for j in 0..nc {
        let force = &mut live.out.histories_mut().contact_force[step * nc + j];
        if opts.contact_loss {
            // A lifted tyre's force is zero, not what the tyre law says of the overlap.
            *force = force.max(0.0);
        }
        m.p[j] = *force;
    }
    Ok(())
}

fn finish(members: Vec<std::result::Result<Member, HbrError>>) -> Vec<Result<VehicleOutput>> {
    members
        .into_iter()
        .map(|m| {
            let m = m?;
            match m.fault {
                Some(e) => Err(e),
                None => Ok(m.live.out),
            }
        })
        .collect()
}

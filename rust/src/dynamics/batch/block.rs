//! A lockstep block of a batch: up to [`LANES`] runs of one vehicle stepped together.
//!
//! A block's state is (2n + 2nc) rows of LANES values ([q; q̇; f₀; f₁]) and q̈'s n rows, the runs along
//! the contiguous (SIMD) axis; one step of the block is the small matrix–matrix product
//! q₁ = [A | B | S₀ | S]·X (the step in equilibrium form, [`VehicleStepper::equilibrium_step`]) over
//! the n rows of the vehicle (no padding rows: each lane is a run, not a row), Newmark's update of
//! every lane at once, the
//! divergence check and the records. As in the single run ([`rigid`](super::super::rigid)), the road
//! input of a stretch of steps ([`SUB`]) is sampled before its steps. Every lane sums in the order and
//! with the roundings of the single run's product, and the rest of the step is the single run's: each
//! run equals its own pass bit for bit, whatever block, lane or thread it ran in.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use super::{BatchOutput, Record};
use crate::buffer::Buffer;
use crate::dynamics::newmark::{advance_lanes, Newmark};
use crate::dynamics::output::VehicleOutput;
use crate::dynamics::pass::{diverged, new_lives_with, start_at_rest, Live, PassOptions};
use crate::dynamics::profile::RoughnessProfile;
use crate::dynamics::rigid::{first_off_profile, road_input, ContactPath, CHUNK};
use crate::dynamics::road::RigidRoad;
use crate::dynamics::vehicle::{VehicleRun, VehicleStepper};
use crate::error::{HbrError, Result};

/// Runs stepped together: a block's state is (2n + 2nc) rows of LANES values (8 doubles: two AVX2
/// registers a row; a tile of 4 rows × 8 lanes is 8 accumulators, half the 16 registers).
pub const LANES: usize = 8;

/// Steps whose road input is sampled at once, for every lane of a block (a divisor of [`CHUNK`]):
/// 8 lanes × SUB steps × nc contacts stay in the L2 cache until their steps use them.
const SUB: usize = 256;

/// A run in a lockstep block: its vehicle (state, path, histories), its profile, the last step it
/// takes (the step before it leaves its profile, or its n_steps) and its fault.
pub(super) struct Lane<'p> {
    /// The vehicle; its `out` holds sample 0 only until the block starts ([`Lane::allocate`]).
    live: Live,
    /// Record::Accelerations: where its accelerations, (samples, DOF), start in its block's slab.
    a: Option<(Arc<Buffer>, usize)>,
    record: Record,
    n_steps: usize,
    profile: &'p RoughnessProfile,
    limit: f64,
    run_to: usize,
    off_profile: Option<HbrError>,
    diverged: Option<HbrError>,
}

impl<'p> Lane<'p> {
    /// Validate the run and record its sample 0, exactly as [`simulate_pass`] does for it alone (its
    /// vehicle's `stepper` copied when given, [`new_lives_with`]; into
    /// a one-step history: the whole one is allocated when its block starts, so that a batch's
    /// memory is written while it is fresh).
    pub(super) fn start(
        run: &VehicleRun,
        stepper: Option<&VehicleStepper>,
        profile: &'p RoughnessProfile,
        nm: &Newmark,
        opts: &PassOptions,
        record: Record,
    ) -> Result<Self> {
        let one = PassOptions {
            n_steps: 1,
            ..opts.clone()
        };
        let (mut lives, limit) =
            new_lives_with(std::slice::from_ref(run), profile, nm, &one, stepper)?;
        start_at_rest(&mut lives, &[0], &mut RigidRoad, profile, nm)?;
        let live = lives.pop().expect("one run, one vehicle");
        let off_profile = first_off_profile(&live, 0, profile, nm, opts.n_steps);
        let run_to = off_profile.as_ref().map_or(opts.n_steps, |e| match e {
            HbrError::Simulation { step, .. } => step.saturating_sub(1),
            _ => 0,
        });
        Ok(Lane {
            live,
            a: None,
            record,
            n_steps: opts.n_steps,
            profile,
            limit,
            run_to,
            off_profile,
            diverged: None,
        })
    }

    /// The run's histories, or its fault: diverging comes first (it happens before the step that
    /// leaves the profile), as in [`simulate_pass`].
    pub(super) fn finish(self) -> Result<BatchOutput> {
        match (self.diverged, self.off_profile) {
            (Some(e), _) | (None, Some(e)) => Err(e),
            (None, None) => Ok(match self.a {
                Some((slab, start)) => BatchOutput::Accelerations {
                    n_dof: self.live.stepper.n,
                    n_samples: self.n_steps + 1,
                    slab,
                    start,
                },
                None => BatchOutput::All(self.live.out),
            }),
        }
    }

    /// Values of this run's accelerations in its block's slab (0: it keeps everything).
    fn slab_len(&self) -> usize {
        match self.record {
            Record::All => 0,
            Record::Accelerations => (self.n_steps + 1) * self.live.stepper.n,
        }
    }

    /// The run's whole histories (all, or its accelerations in `slab`: [`Self::slab_len`] values),
    /// sample 0 copied in.
    fn allocate(&mut self, slab: &mut [f64]) {
        let (n, nc, ns) = (self.live.stepper.n, self.live.stepper.nc, self.n_steps + 1);
        match self.record {
            Record::All => {
                let mut out = VehicleOutput::for_overwrite(n, nc, ns);
                let (to, from) = (out.histories_mut(), self.live.out.histories_mut());
                // The steps write every other history; a rigid road does not deflect.
                to.road_deflection.fill(0.0);
                to.q[..n].copy_from_slice(&from.q[..n]);
                to.v[..n].copy_from_slice(&from.v[..n]);
                to.a[..n].copy_from_slice(&from.a[..n]);
                to.contact_force[..nc].copy_from_slice(&from.contact_force[..nc]);
                to.road_deflection[..nc].copy_from_slice(&from.road_deflection[..nc]);
                to.roughness[..nc].copy_from_slice(&from.roughness[..nc]);
                to.contact_x[..nc].copy_from_slice(&from.contact_x[..nc]);
                self.live.out = out;
            }
            Record::Accelerations => slab[..n].copy_from_slice(&self.live.out.a()[..n]),
        }
    }
}

/// Step the runs of one block (≤ LANES, all of one vehicle) to their ends, in lockstep. A lane whose
/// run has ended (or diverged) is zeroed and steps on idle; lanes never mix (each column of the
/// product is its own run's). Returns early (the runs unfinished) when `cancel` is set.
pub(super) fn step_block(block: &mut [&mut Lane], nm: &Newmark, cancel: Option<&AtomicBool>) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU supports AVX2 (checked just above).
        return unsafe { step_block_avx2(block, nm, cancel) };
    }
    step_block_body(block, nm, cancel)
}

/// The block's loop compiled for AVX2 (4 lanes a register; no FMA: the roundings of the baseline).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn step_block_avx2(block: &mut [&mut Lane], nm: &Newmark, cancel: Option<&AtomicBool>) {
    step_block_body(block, nm, cancel)
}

#[inline(always)]
fn step_block_body(block: &mut [&mut Lane], nm: &Newmark, cancel: Option<&AtomicBool>) {
    // The accelerations of all the block's runs in one buffer: a few huge pages instead of a page
    // fault every 4 KB of each run's own (a run of 10 000 steps keeps 1 MB).
    // Each run writes all its rows (a run that stops early is an error, its rows never read).
    let mut slab = Buffer::for_overwrite(block.iter().map(|l| l.slab_len()).sum());
    let mut starts = Vec::with_capacity(block.len());
    let mut regions: Vec<&mut [f64]> = Vec::with_capacity(block.len());
    let mut rest = slab.as_mut_slice();
    let mut start = 0;
    for lane in block.iter_mut() {
        let (mine, others) = std::mem::take(&mut rest).split_at_mut(lane.slab_len());
        lane.allocate(mine);
        starts.push(start);
        start += mine.len();
        regions.push(mine);
        rest = others;
    }
    step_lanes(block, nm, cancel, &mut regions);
    let slab = Arc::new(slab);
    for (lane, &start) in block.iter_mut().zip(&starts) {
        if lane.record == Record::Accelerations {
            lane.a = Some((Arc::clone(&slab), start));
        }
    }
}

/// One lane's history rows of a stretch of steps (row 0: the stretch's first step): the accelerations,
/// the road input f (replaced by the tyre forces for a run keeping everything) and, for such a run,
/// q and q̇.
struct LaneRows<'a> {
    q: Option<&'a mut [f64]>,
    v: Option<&'a mut [f64]>,
    a: &'a mut [f64],
    f: &'a mut [f64],
}

/// The lockstep loop of [`step_block_body`]; `regions[w]`: the accelerations of lane w's run in the
/// block's slab (empty for a run keeping everything). Stretch by stretch of [`SUB`] steps: the road
/// input of every lane, each lane's history rows of the stretch, then the steps.
#[inline(always)]
fn step_lanes(
    block: &mut [&mut Lane],
    nm: &Newmark,
    cancel: Option<&AtomicBool>,
    regions: &mut [&mut [f64]],
) {
    const L: usize = LANES;
    let st = block[0].live.stepper.clone();
    let (n, nc) = (st.n, st.nc);
    let (ld, pe) = st.equilibrium_step_matrix();
    // Each coefficient stored four times (one AVX2 register): the product loads it whole instead of
    // broadcasting it from memory (3-10 % less time per run-step measured, docs/performance.md).
    let pe: Vec<[f64; 4]> = pe.iter().map(|&v| [v; 4]).collect();
    let pe = &pe[..];
    let m2 = 2 * n;
    let a = nm.constants();
    let dt = nm.dt;
    let mut active = [false; L];
    let run_to: Vec<usize> = block.iter().map(|l| l.run_to).collect();
    for (w, &r) in run_to.iter().enumerate() {
        active[w] = r >= 1;
    }
    // x: rows [q; q̇; f₀; f₁] of LANES values each, the operand of the step product in equilibrium
    // form (as the single run's, [`rigid`](crate::dynamics::rigid)); q̈ in rows of its own.
    let mut x = vec![0.0; (m2 + 2 * nc) * L];
    let mut acc = vec![0.0; n * L];
    let mut f0 = vec![0.0; nc];
    for (w, lane) in block.iter().enumerate() {
        if !active[w] {
            continue;
        }
        for k in 0..m2 {
            x[k * L + w] = lane.live.state[k];
        }
        for i in 0..n {
            acc[i * L + w] = lane.live.state[m2 + i];
        }
        lane.initial_input(&st, dt, &mut f0);
        for (j, &fj) in f0.iter().enumerate() {
            x[(m2 + j) * L + w] = fj;
        }
    }
    let mut q1 = vec![0.0; n * L];
    // The road input of the lanes that keep only accelerations: SUB rows of nc per lane.
    let mut f_sub = vec![0.0; L * SUB * nc];
    let mut f_blk = vec![0.0; SUB * nc * L];
    let mut faults: Vec<Option<HbrError>> = block.iter().map(|_| None).collect();
    let last = run_to.iter().copied().max().unwrap_or(0);
    // One batch, one limit.
    let limit = block[0].limit;
    // The first step at which an active lane ends (its last step), and whether the lanes keep
    // everything.
    let mut next_end = next_end_of(&active, &run_to);
    let keeps_all = block.iter().any(|l| l.record == Record::All);
    let mut first = 1;
    while first <= last {
        if first % CHUNK == 0 && cancel.is_some_and(|c| c.load(Ordering::Relaxed)) {
            return;
        }
        let end = ((first / SUB + 1) * SUB - 1).min(last);
        for (w, (lane, fs)) in block.iter_mut().zip(f_sub.chunks_mut(SUB * nc)).enumerate() {
            if active[w] {
                lane.road_input(&st, dt, first, end, fs);
            }
        }
        let lanes = block
            .iter_mut()
            .zip(regions.iter_mut())
            .zip(f_sub.chunks_mut(SUB * nc));
        let mut rows: Vec<Option<LaneRows>> = lanes
            .enumerate()
            .map(|(w, ((lane, region), fs))| {
                if !active[w] {
                    return None;
                }
                let stop = end.min(run_to[w]);
                let (rn, rc) = (first * n..(stop + 1) * n, first * nc..(stop + 1) * nc);
                Some(match lane.record {
                    Record::All => {
                        let out = lane.live.out.histories_mut();
                        LaneRows {
                            q: Some(&mut out.q[rn.clone()]),
                            v: Some(&mut out.v[rn.clone()]),
                            a: &mut out.a[rn],
                            f: &mut out.contact_force[rc],
                        }
                    }
                    Record::Accelerations => LaneRows {
                        q: None,
                        v: None,
                        a: &mut region[rn],
                        f: &mut fs[..rc.len()],
                    },
                })
            })
            .collect();
        // The stretch's road input in the block's layout (step, contact, lane), zero where a lane has
        // no step: each step's f₁ is then one contiguous copy into x.
        f_blk.fill(0.0);
        for (w, r) in rows.iter().enumerate() {
            if let Some(r) = r {
                for (s, fr) in r.f.chunks_exact(nc).enumerate() {
                    for (j, &fj) in fr.iter().enumerate() {
                        f_blk[(s * nc + j) * L + w] = fj;
                    }
                }
            }
        }
        for step in first..=end {
            let s = step - first;
            x[(m2 + nc) * L..(m2 + 2 * nc) * L]
                .copy_from_slice(&f_blk[s * nc * L..(s + 1) * nc * L]);
            step_product(n, ld, pe, &x, &mut q1);
            // Newmark's update of every DOF of every lane, and which lanes left the bounds.
            let bad = update_lanes(n, &a, limit, &mut x, &mut acc, &q1);
            if !keeps_all && step < next_end && !bad.iter().any(|&b| b) {
                // The common step: no lane diverged or ends, and every lane keeps its accelerations
                // only (a batch has one record option).
                for (w, r) in rows.iter_mut().enumerate() {
                    if let Some(r) = r.as_mut().filter(|_| active[w]) {
                        record_accelerations(s, w, n, &acc, &mut r.a[..]);
                    }
                }
                x.copy_within((m2 + nc) * L..(m2 + 2 * nc) * L, m2 * L);
                continue;
            }
            for (w, r) in rows.iter_mut().enumerate() {
                let Some(r) = r.as_mut().filter(|_| active[w]) else {
                    continue;
                };
                if bad[w] {
                    let q: Vec<f64> = (0..n).map(|i| x[i * L + w]).collect();
                    let v: Vec<f64> = (0..n).map(|i| x[(n + i) * L + w]).collect();
                    faults[w] = Some(diverged(0, step, step as f64 * dt, &q, &v, limit));
                } else {
                    record(&st, s, w, &x, &acc, r);
                }
                if bad[w] || step == run_to[w] {
                    // Ended: idle on zeros from now on (no NaN or subnormal in the block's product).
                    active[w] = false;
                    next_end = next_end_of(&active, &run_to);
                    for k in 0..m2 + 2 * nc {
                        x[k * L + w] = 0.0;
                    }
                    for v in f_blk[(s + 1) * nc * L..].iter_mut().skip(w).step_by(L) {
                        *v = 0.0;
                    }
                    for i in 0..n {
                        acc[i * L + w] = 0.0;
                    }
                }
            }
            // Each state is now in equilibrium with its step's input: f₀ ← f₁.
            x.copy_within((m2 + nc) * L..(m2 + 2 * nc) * L, m2 * L);
        }
        first = end + 1;
    }
    for (lane, fault) in block.iter_mut().zip(faults) {
        if fault.is_some() {
            lane.diverged = fault;
        }
    }
}

/// Newmark's update of every DOF of every lane of the block's state (q and q̇ in x's first rows, q̈ in
/// `acc`) from the step's q₁ ([`advance`](crate::dynamics::newmark::advance), lane by lane the single
/// run's arithmetic), and which lanes left the bounds (|q₁| ≤ limit, q₁ and q̇₁ finite: the single
/// run's [`in_bounds`](crate::dynamics::pass::in_bounds) over its DOFs). The check is carried in two f64 rows, not a mask per DOF: the
/// largest |q₁| of each lane (a comparison that maps to one SIMD max) and Σ q₁·0 + q̇₁·0, 0 while
/// every value is finite and NaN from the first that is not (∞·0 and NaN·0 are NaN); a lane left
/// the bounds when its largest |q₁| exceeds the limit or its sum is not 0. Written on fixed-size rows
/// so that it compiles to SIMD across the lanes (a bool per DOF and lane did not: ~18 % of a block's
/// step, measured with `perf`).
#[inline(always)]
fn update_lanes(
    n: usize,
    a: &[f64; 8],
    limit: f64,
    x: &mut [f64],
    accs: &mut [f64],
    q1: &[f64],
) -> [bool; LANES] {
    const L: usize = LANES;
    let (mut largest, mut finite) = ([0.0f64; L], [0.0f64; L]);
    let (qs, rest) = x.split_at_mut(n * L);
    let vs = &mut rest[..n * L];
    let dofs = qs
        .chunks_exact_mut(L)
        .zip(vs.chunks_exact_mut(L))
        .zip(accs.chunks_exact_mut(L))
        .zip(q1.chunks_exact(L));
    for (((q, v), acc), q1) in dofs {
        let q: &mut [f64; L] = q.try_into().expect("rows of LANES values");
        let v: &mut [f64; L] = v.try_into().expect("rows of LANES values");
        let acc: &mut [f64; L] = acc.try_into().expect("rows of LANES values");
        let q1: &[f64; L] = q1.try_into().expect("rows of LANES values");
        advance_lanes(a, q1, q, v, acc);
        for w in 0..L {
            let m = q[w].abs();
            largest[w] = if m > largest[w] { m } else { largest[w] };
            finite[w] += q[w] * 0.0 + v[w] * 0.0;
        }
    }
    // Not `largest <= limit` alone: a NaN q₁ is not larger than anything (the finite sum has it).
    std::array::from_fn(|w| !(largest[w] <= limit && finite[w] == 0.0))
}

/// The earliest last step of the active lanes (usize::MAX when none is active).
fn next_end_of(active: &[bool; LANES], run_to: &[usize]) -> usize {
    (0..run_to.len())
        .filter(|&w| active[w])
        .map(|w| run_to[w])
        .min()
        .unwrap_or(usize::MAX)
}

/// Row `s` of a lane's stretch of accelerations (`a`) from the block's q̈ rows (LANES values each; the
/// lane's run in column `w`): what [`record`] writes for a run keeping its accelerations only.
#[inline(always)]
fn record_accelerations(s: usize, w: usize, n: usize, acc: &[f64], a: &mut [f64]) {
    const L: usize = LANES;
    let w = w % L; // w < L already: lets the compiler drop the index checks
    for (ai, row) in a[s * n..(s + 1) * n].iter_mut().zip(acc.chunks_exact(L)) {
        let row: &[f64; L] = row.try_into().expect("chunks_exact yields LANES values");
        *ai = row[w];
    }
}

/// Record row `s` of a lane's stretch from the block's state x (rows of LANES values; the lane's run
/// in column `w`): its accelerations and, for a run keeping everything, q, q̇ and the tyre forces from
/// the road input in their slots.
#[inline(always)]
fn record(st: &VehicleStepper, s: usize, w: usize, x: &[f64], acc: &[f64], r: &mut LaneRows) {
    const L: usize = LANES;
    let (n, nc) = (st.n, st.nc);
    record_accelerations(s, w, n, acc, r.a);
    if let (Some(q), Some(v)) = (r.q.as_deref_mut(), r.v.as_deref_mut()) {
        let (q, v) = (&mut q[s * n..(s + 1) * n], &mut v[s * n..(s + 1) * n]);
        for i in 0..n {
            q[i] = x[i * L + w];
            v[i] = x[(n + i) * L + w];
        }
        for (j, p) in r.f[s * nc..(s + 1) * nc].iter_mut().enumerate() {
            *p = st.tyre_force(j, *p, q, v);
        }
    }
}

impl Lane<'_> {
    /// The road input at t = 0 (nc values, N): the one the run's initial q̈ is in equilibrium with.
    fn initial_input(&self, st: &VehicleStepper, dt: f64, f0: &mut [f64]) {
        let live = &self.live;
        let path = ContactPath {
            x0: live.x0,
            speed: live.speed,
            dir: live.dir,
            cx: &live.cx,
            track: &live.track,
        };
        road_input(&path, st, self.profile, dt, 0, f0, None);
    }

    /// Sample the road of steps `first..=end` (up to the run's last step): a run keeping everything
    /// writes positions and roughness into its histories and f into its contact forces' slots (as the
    /// single run does), one keeping accelerations writes f into `f_sub` (SUB rows of nc).
    fn road_input(
        &mut self,
        st: &VehicleStepper,
        dt: f64,
        first: usize,
        end: usize,
        f_sub: &mut [f64],
    ) {
        let nc = st.nc;
        let end = end.min(self.run_to);
        if end < first {
            return;
        }
        let live = &mut self.live;
        let path = ContactPath {
            x0: live.x0,
            speed: live.speed,
            dir: live.dir,
            cx: &live.cx,
            track: &live.track,
        };
        let rows = first * nc..(end + 1) * nc;
        // Where f goes, and the positions and roughness when they are recorded.
        let (fs, xr) = match self.record {
            Record::All => {
                let out = live.out.histories_mut();
                (
                    &mut out.contact_force[rows.clone()],
                    Some((&mut out.contact_x[rows.clone()], &mut out.roughness[rows])),
                )
            }
            Record::Accelerations => (&mut f_sub[..rows.len()], None),
        };
        road_input(&path, st, self.profile, dt, first, fs, xr);
    }
}

/// q₁ = [A | B | S₀ | S]·X for a block: `ps` column-major with leading dimension `ld` (each value four
/// times), `x` (2n + 2nc) rows of LANES values, `q1` n rows of LANES values. Each lane is summed column
/// by column with a separate multiply and add, from 0, then added to 0 — the single run's product
/// ([`VehicleStepper::equilibrium_step`]), so a lane equals its single pass bit for bit. Only the n
/// rows of the vehicle are computed (tiles of 4 rows, then the 1–3 left, or a last tile of 5).
#[inline(always)]
fn step_product(n: usize, ld: usize, ps: &[[f64; 4]], x: &[f64], q1: &mut [f64]) {
    // Tiles of 4 rows; one row left over joins the last tile (5 rows: 10 accumulators still fit the
    // registers), since a tile of one row loads each x row for a quarter of the work.
    let fours = if n % 4 == 1 && n >= 5 {
        n / 4 - 1
    } else {
        n / 4
    };
    for t in 0..fours {
        product_rows::<4>(ld, 4 * t, ps, x, q1);
    }
    let i0 = 4 * fours;
    match n - i0 {
        1 => product_rows::<1>(ld, i0, ps, x, q1),
        2 => product_rows::<2>(ld, i0, ps, x, q1),
        3 => product_rows::<3>(ld, i0, ps, x, q1),
        5 => product_rows::<5>(ld, i0, ps, x, q1),
        _ => {}
    }
}

/// Rows i0..i0 + R of [`step_product`]: R × LANES accumulators, each x row loaded once.
#[inline(always)]
fn product_rows<const R: usize>(ld: usize, i0: usize, ps: &[[f64; 4]], x: &[f64], q1: &mut [f64]) {
    const L: usize = LANES;
    let mut acc = [[0.0f64; L]; R];
    for (col, xk) in ps.chunks_exact(ld).zip(x.chunks_exact(L)) {
        let p: &[[f64; 4]; R] = col[i0..i0 + R].try_into().expect("R rows");
        let xk: &[f64; L] = xk.try_into().expect("chunks_exact yields LANES values");
        for r in 0..R {
            for w in 0..L {
                acc[r][w] += p[r][w % 4] * xk[w];
            }
        }
    }
    let out: &mut [f64] = &mut q1[i0 * L..(i0 + R) * L];
    for r in 0..R {
        for w in 0..L {
            out[r * L + w] = 0.0 + acc[r][w];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::newmark::advance;
    use crate::dynamics::pass::in_bounds;

    /// The lanes' bound check against the single run's `in_bounds` over every DOF, with a lane beyond
    /// the limit, lanes whose q₁ or q̇₁ is ±∞ or NaN, and a limit of +∞ (only non-finite values fail).
    #[test]
    fn lanes_leave_the_bounds_exactly_when_the_single_run_check_says_so() {
        const L: usize = LANES;
        let n = 3;
        let a = Newmark::average_acceleration(1e-3).unwrap().constants();
        for limit in [1.0, f64::INFINITY] {
            let mut q1 = vec![0.0; n * L];
            let mut x = vec![0.0; 2 * n * L];
            let mut acc = vec![0.0; n * L];
            for i in 0..n {
                for w in 0..L {
                    q1[i * L + w] = 1e-3 * (i as f64 + 1.0) * (w as f64 - 3.0);
                    x[i * L + w] = 0.5e-3 * (w as f64);
                    x[(n + i) * L + w] = 1e-2 * (i as f64);
                    acc[i * L + w] = 0.1 * (w as f64 - i as f64);
                }
            }
            q1[L + 1] = 2.5; // lane 1: beyond the limit of 1
            q1[2 * L + 2] = f64::INFINITY; // lane 2
            q1[3] = f64::NAN; // lane 3
            acc[L + 4] = f64::NEG_INFINITY; // lane 4: q̇₁ is not finite, q₁ is
            q1[2 * L + 5] = -1e300; // lane 5: beyond 1, finite
            let expected: Vec<bool> = (0..L)
                .map(|w| {
                    (0..n).any(|i| {
                        let k = i * L + w;
                        let (v1, _) = advance(&a, q1[k], x[k], x[n * L + k], acc[k]);
                        !in_bounds(q1[k], v1, limit)
                    })
                })
                .collect();
            let bad = update_lanes(n, &a, limit, &mut x, &mut acc, &q1);
            assert_eq!(bad.to_vec(), expected, "limit {limit}");
            let want: &[usize] = if limit.is_finite() {
                &[1, 2, 3, 4, 5]
            } else {
                &[2, 3, 4]
            };
            for w in 0..L {
                assert_eq!(bad[w], want.contains(&w), "lane {w}, limit {limit}");
            }
        }
    }
}

//! The rigid road's own loop: vehicles on an undeformable road do not interact, so each runs its whole
//! pass alone, one product per step (no contact solve), and faults are reported as the general loop
//! stepping all vehicles together would meet them.
//!
//! The loop goes in chunks of [`CHUNK`] steps: first the road under the contacts for the whole chunk
//! (positions, roughness and the road input f, written straight into the histories: they do not depend
//! on the state), then the steps, each one product, Newmark's update, the divergence check and the
//! records, in a kernel compiled for the step matrix's padded size (no bounds checks, AVX2 where the CPU
//! has it).
//!
//! The product is the step in equilibrium form ([`VehicleStepper::equilibrium_step`]):
//! q₁ = [A | B | S₀ | S]·[q; q̇; f₀; f₁]. Without loss of contact on a rigid road every step starts in
//! equilibrium, M q̈₀ = E f₀ − C q̇₀ − K q₀ (f₀ the previous step's road input), so the general loop's
//! P·q̈₀ folds into the q, q̇ and f₀ columns: 2n + 2nc columns instead of 3n + nc (34 instead of 43 for
//! the bus with three passengers), the same step up to round-off (tested against the general loop).
//! Newmark's update is [`advance`](crate::dynamics::newmark::advance)'s arithmetic (its SIMD form).

use std::sync::atomic::Ordering;

use crate::dynamics::newmark::{advance_all, Newmark};
use crate::dynamics::pass::{diverged, in_bounds, off_profile, Live, PassOptions};
use crate::dynamics::profile::RoughnessProfile;
use crate::dynamics::vehicle::VehicleStepper;
use crate::error::{HbrError, Result};

/// Steps of a chunk: the road input of a chunk is sampled before its steps, and a cancel flag or a
/// progress counter is polled between chunks (chunks start at multiples of CHUNK).
pub(super) const CHUNK: usize = 1024;

/// The step at which a simulation fault happened (0 for other errors).
pub(super) fn fault_step(e: &HbrError) -> usize {
    match e {
        HbrError::Simulation { step, .. } => *step,
        _ => 0,
    }
}

/// Keep `e` if it happened strictly before the fault kept so far.
pub(super) fn keep_earliest(kept: &mut Option<HbrError>, e: HbrError) {
    if kept.as_ref().is_none_or(|k| fault_step(&e) < fault_step(k)) {
        *kept = Some(e);
    }
}

/// The first step at which a contact of this vehicle is off the profile, as an error; None if the
/// whole pass stays on it (a contact's x is linear in time: inside at both ends is inside throughout).
pub(super) fn first_off_profile(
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
/// paths checked against the profile by [`first_off_profile`]), chunk by chunk: [`road_input`] for the
/// chunk, then [`steps`]. Returns the divergence fault, if any; Err only when cancelled.
#[allow(clippy::too_many_arguments)]
pub(super) fn rigid_run(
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
    let m2 = 2 * n;
    let path = ContactPath {
        x0: live.x0,
        speed: live.speed,
        dir: live.dir,
        cx: &live.cx,
        track: &live.track,
    };
    // x = [q; q̇; f₀; f₁]: the state, the road input it is in equilibrium with and this step's, the
    // operand of the step product in equilibrium form; q̈ apart (Newmark's update needs it, the
    // product does not).
    let mut x = vec![0.0; m2 + 2 * nc];
    x[..m2].copy_from_slice(&live.state[..m2]);
    let mut acc = live.state[m2..].to_vec();
    // f₀ of step 1: the road input at t = 0 (the one the start's q̈ solved equilibrium with).
    road_input(
        &path,
        &live.stepper,
        profile,
        dt,
        0,
        &mut x[m2..m2 + nc],
        None,
    );
    // A rigid road does not deflect (the histories are not zeroed: `VehicleOutput::for_overwrite`).
    live.out.histories_mut().road_deflection[nc..].fill(0.0);
    let mut first = 1;
    while first <= run_to {
        if first % CHUNK == 0 {
            if let Some(c) = &opts.cancel {
                if c.load(Ordering::Relaxed) {
                    return Err(HbrError::Simulation {
                        step: first,
                        time: first as f64 * dt,
                        message: "cancelled".into(),
                    });
                }
            }
            if let Some(p) = &opts.progress {
                p.store((vi * n_steps + first) / n_vehicles, Ordering::Relaxed);
            }
        }
        let last = ((first / CHUNK + 1) * CHUNK - 1).min(run_to);
        let (cn, cc) = (first * n..(last + 1) * n, first * nc..(last + 1) * nc);
        let out = live.out.histories_mut();
        // The road input goes into the contact forces' slots; the steps replace it by the forces.
        road_input(
            &path,
            &live.stepper,
            profile,
            dt,
            first,
            &mut out.contact_force[cc.clone()],
            Some((
                &mut out.contact_x[cc.clone()],
                &mut out.roughness[cc.clone()],
            )),
        );
        let rows = StepRows {
            q: &mut out.q[cn.clone()],
            v: &mut out.v[cn.clone()],
            a: &mut out.a[cn],
            force: &mut out.contact_force[cc],
        };
        let k = steps(Steps {
            st: &live.stepper,
            a: &a,
            limit,
            x: &mut x,
            acc: &mut acc,
            rows,
        });
        if let Some(k) = k {
            let step = first + k;
            let (q, v) = x.split_at(n);
            return Ok(Some(diverged(
                vi,
                step,
                step as f64 * dt,
                q,
                &v[..n],
                limit,
            )));
        }
        first = last + 1;
    }
    live.state[..m2].copy_from_slice(&x[..m2]);
    live.state[m2..].copy_from_slice(&acc);
    Ok(None)
}

/// Where a vehicle's contacts are at time t: x = x0 + speed·t + dir·cx[j] (m), on track `track[j]`.
pub(super) struct ContactPath<'a> {
    pub(super) x0: f64,
    pub(super) speed: f64,
    pub(super) dir: f64,
    pub(super) cx: &'a [f64],
    pub(super) track: &'a [usize],
}

/// Steps of a block of [`road_input`]: their positions and track coordinates are formed first, in
/// loops the compiler vectorises (the division four at a time under AVX2), then sampled.
const ROAD_BLOCK: usize = 64;

/// 0, 1, 2, … as f64: a step's index is a block's first plus one of these, exactly (integers < 2^53).
const IOTA: [f64; ROAD_BLOCK] = {
    let mut v = [0.0; ROAD_BLOCK];
    let mut i = 0;
    while i < ROAD_BLOCK {
        v[i] = i as f64;
        i += 1;
    }
    v
};

/// The road under the contacts at steps `first`, `first` + 1, ... (one row of nc values per step in
/// each output): the road input f = k∘r + c∘ṙ (N) with ṙ = r′·speed, and with `xr` the contact
/// positions x (m) and the roughness r (m) — the general loop's expressions, in its order. Points off
/// the profile read as a smooth road (the callers stop before them: [`first_off_profile`]).
#[inline]
pub(super) fn road_input(
    path: &ContactPath,
    st: &VehicleStepper,
    profile: &RoughnessProfile,
    dt: f64,
    first: usize,
    fs: &mut [f64],
    xr: Option<(&mut [f64], &mut [f64])>,
) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU supports AVX2 (checked just above).
        return unsafe { road_input_avx2(path, st, profile, dt, first, fs, xr) };
    }
    road_input_body(path, st, profile, dt, first, fs, xr)
}

/// [`road_input`] compiled for AVX2 (no FMA: the roundings of the baseline).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn road_input_avx2(
    path: &ContactPath,
    st: &VehicleStepper,
    profile: &RoughnessProfile,
    dt: f64,
    first: usize,
    fs: &mut [f64],
    xr: Option<(&mut [f64], &mut [f64])>,
) {
    road_input_body(path, st, profile, dt, first, fs, xr)
}

#[inline(always)]
fn road_input_body(
    path: &ContactPath,
    st: &VehicleStepper,
    profile: &RoughnessProfile,
    dt: f64,
    first: usize,
    fs: &mut [f64],
    mut xr: Option<(&mut [f64], &mut [f64])>,
) {
    let nc = st.nc;
    let steps = fs.len() / nc;
    // Contact by contact (its track, spring, damper and offset looked up once), block by block of
    // steps; each value is the expression above (t = step·dt, x = x0 + speed·t + dir·cx), so neither the
    // order of the loops nor the blocks change a bit.
    for j in 0..nc {
        let track = profile.track(path.track[j]);
        let (k, c, offset) = (st.k[j], st.c[j], path.dir * path.cx[j]);
        let mut s0 = 0;
        while s0 < steps {
            let len = ROAD_BLOCK.min(steps - s0);
            // Through i64: one conversion instruction (the value is the same, far below 2^53).
            let base = (first + s0) as i64 as f64;
            let (mut xs_b, mut u_b) = ([0.0; ROAD_BLOCK], [0.0; ROAD_BLOCK]);
            for b in 0..len {
                let t = (base + IOTA[b]) * dt;
                xs_b[b] = path.x0 + path.speed * t + offset;
                u_b[b] = track.coordinate(xs_b[b]);
            }
            // x is monotonic in the step (every operation rounds monotonically): both ends on the
            // track put the whole block on it.
            let inside = track.covers(u_b[0]) && track.covers(u_b[len - 1]);
            for b in 0..len {
                let (r, slope) = if inside || track.covers(u_b[b]) {
                    track.sample_at(u_b[b])
                } else {
                    (0.0, 0.0)
                };
                let row = (s0 + b) * nc + j;
                fs[row] = k * r + c * (slope * path.speed);
                if let Some((xs, rs)) = xr.as_mut() {
                    xs[row] = xs_b[b];
                    rs[row] = r;
                }
            }
            s0 += len;
        }
    }
}

/// The history rows of a run of steps (row-major, one row per step): q, q̇, q̈ (n each) and, per
/// contact, the road input f on entry, replaced by the tyre force (N) on exit.
struct StepRows<'a> {
    q: &'a mut [f64],
    v: &'a mut [f64],
    a: &'a mut [f64],
    force: &'a mut [f64],
}

/// What [`steps`] works on: the vehicle's stepper, Newmark's constants, the divergence limit (m or rad),
/// the state x = [q; q̇; f₀; ·] and q̈ (updated in place) and the history rows of the steps to take.
struct Steps<'a> {
    st: &'a VehicleStepper,
    a: &'a [f64; 8],
    limit: f64,
    x: &'a mut [f64],
    acc: &'a mut [f64],
    rows: StepRows<'a>,
}

/// Take the steps of `k.rows` from the state `k.x`: each step one product q₁ = [A | B | S₀ | S]·
/// [q; q̇; f₀; f₁] ([`VehicleStepper::equilibrium_step`]), Newmark's update of every DOF, the divergence
/// check (|q| ≤ limit, q and q̇ finite), the records, and f₀ ← f₁. Returns the index of the row that
/// diverged (its state left in x).
fn steps(k: Steps) -> Option<usize> {
    macro_rules! fixed {
        ($($ld:literal)*) => {
            match k.st.equilibrium_step_matrix().0 {
                $($ld => return steps_fixed::<$ld>(k),)*
                _ => {}
            }
        };
    }
    fixed!(4 8 12 16 20 24 28 32 36 40 44 48 52 56 60 64);
    steps_body::<0>(k)
}

#[inline]
fn steps_fixed<const LD: usize>(k: Steps) -> Option<usize> {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU supports AVX2 (checked just above).
        return unsafe { steps_avx2::<LD>(k) };
    }
    steps_body::<LD>(k)
}

/// The steps compiled for AVX2 (4 doubles a lane). No FMA contraction: separate multiply and add, the
/// roundings of the baseline.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn steps_avx2<const LD: usize>(k: Steps) -> Option<usize> {
    steps_body::<LD>(k)
}

/// [`steps`] for a step matrix of leading dimension LD (0: any, through
/// [`VehicleStepper::equilibrium_step`]).
#[inline(always)]
fn steps_body<const LD: usize>(k: Steps) -> Option<usize> {
    let Steps {
        st,
        a,
        limit,
        x,
        acc,
        rows,
    } = k;
    let (n, nc) = (st.n, st.nc);
    let (ld, pe) = st.equilibrium_step_matrix();
    let mut q1 = vec![0.0; ld];
    let per_step = rows
        .q
        .chunks_exact_mut(n)
        .zip(rows.v.chunks_exact_mut(n))
        .zip(rows.a.chunks_exact_mut(n))
        .zip(rows.force.chunks_exact_mut(nc));
    for (s, (((qo, vo), ao), po)) in per_step.enumerate() {
        copy_short(&mut x[2 * n + nc..], po);
        if LD == 0 {
            st.equilibrium_step(x, &mut q1);
        } else {
            product::<LD>(pe, x, &mut q1);
        }
        let (q, rest) = x.split_at_mut(n);
        let (v, f) = rest.split_at_mut(n);
        advance_all(a, &q1[..n], q, v, acc, (qo, vo, ao));
        let ok = q
            .iter()
            .zip(v.iter())
            .fold(true, |ok, (&q1, &v1)| ok & in_bounds(q1, v1, limit));
        if !ok {
            return Some(s);
        }
        let (f0, f1) = f.split_at_mut(nc);
        for (j, p) in po.iter_mut().enumerate() {
            *p = st.tyre_force(j, f1[j], q, v);
        }
        // The new state is in equilibrium with this step's input.
        copy_short(f0, f1);
    }
    None
}

/// dst ← src for a vehicle's few contacts: fixed-size copies up to eight (`copy_from_slice` of a
/// length known only at run time is a library call, twice a step).
#[inline(always)]
fn copy_short(dst: &mut [f64], src: &[f64]) {
    fn fixed<const L: usize>(dst: &mut [f64], src: &[f64]) {
        let d: &mut [f64; L] = dst.try_into().expect("the same length");
        *d = src.try_into().expect("the same length");
    }
    match src.len() {
        1 => fixed::<1>(dst, src),
        2 => fixed::<2>(dst, src),
        3 => fixed::<3>(dst, src),
        4 => fixed::<4>(dst, src),
        5 => fixed::<5>(dst, src),
        6 => fixed::<6>(dst, src),
        7 => fixed::<7>(dst, src),
        8 => fixed::<8>(dst, src),
        _ => dst.copy_from_slice(src),
    }
}

/// q₁ = [A | B | S₀ | S]·x for a column-major `ps` of leading dimension LD (zero rows below n): summed
/// column by column from 0 with a separate multiply and add (no FMA contraction), then added to 0 — the
/// order and roundings of [`VehicleStepper::equilibrium_step`], so the two agree bit for bit. The sums of
/// the rows are SIMD lanes: the product runs at the multiply-add throughput (one running sum per row
/// is not the limit: splitting it in three measured slower).
#[inline(always)]
pub(super) fn product<const LD: usize>(ps: &[f64], x: &[f64], q1: &mut [f64]) {
    let mut acc = [0.0f64; LD];
    for (col, &xk) in ps.chunks_exact(LD).zip(x) {
        let col: &[f64; LD] = col.try_into().expect("chunks_exact yields LD values");
        for i in 0..LD {
            acc[i] += col[i] * xk;
        }
    }
    for (o, v) in q1.iter_mut().zip(&acc) {
        *o = 0.0 + v;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::AtomicBool;
    use std::sync::Arc;

    use crate::dynamics::pass::simulate_pass;
    use crate::dynamics::road::{RigidRoad, Road};
    use crate::dynamics::vehicle::VehicleRun;
    use crate::test_util::{quarter_car, sine_profile, UndeclaredRigidRoad};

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

    /// The fixed-size step kernels (SIMD, no bounds checks) give the generic kernel's steps bit for
    /// bit — records, state and the divergence row — for a 2-DOF and a 9-DOF vehicle (ld 4 and 12).
    #[test]
    fn fixed_step_kernels_equal_the_generic_one() {
        let mut next = crate::test_util::uniform(7);
        for n in [2usize, 9] {
            let mut model = quarter_car(120.0);
            if n > 2 {
                // A chain of n masses, the tyre on the last one.
                let (mut m, mut k, mut c) = (vec![0.0; n * n], vec![0.0; n * n], vec![0.0; n * n]);
                for i in 0..n {
                    m[i * n + i] = 50.0 + 10.0 * i as f64;
                    k[i * n + i] = 4e4;
                    c[i * n + i] = 300.0;
                    if i > 0 {
                        k[i * n + i - 1] = -2e4;
                        k[(i - 1) * n + i] = -2e4;
                    }
                }
                model.contacts[0].dof = n - 1;
                (model.n, model.m, model.k, model.c) = (n, m, k, c);
            }
            let nm = Newmark::average_acceleration(1e-3).unwrap();
            let st = VehicleStepper::new(&model, &nm, "v").unwrap();
            let nc = st.nc;
            let steps_n = 300;
            let f: Vec<f64> = (0..steps_n * nc).map(|_| 50.0 * next()).collect();
            let x0: Vec<f64> = (0..2 * n + 2 * nc).map(|_| 1e-3 * next()).collect();
            let acc0: Vec<f64> = (0..n).map(|_| next()).collect();
            let run = |generic: bool, limit: f64| {
                let (mut q, mut v, mut a) = (
                    vec![0.0; steps_n * n],
                    vec![0.0; steps_n * n],
                    vec![0.0; steps_n * n],
                );
                let mut force = f.clone();
                let (mut x, mut acc) = (x0.clone(), acc0.clone());
                let rows = StepRows {
                    q: &mut q,
                    v: &mut v,
                    a: &mut a,
                    force: &mut force,
                };
                let consts = nm.constants();
                let k = Steps {
                    st: &st,
                    a: &consts,
                    limit,
                    x: &mut x,
                    acc: &mut acc,
                    rows,
                };
                let bad = if generic {
                    steps_body::<0>(k)
                } else {
                    steps(k)
                };
                let bits = |s: &[f64]| s.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
                (
                    bad,
                    bits(&q),
                    bits(&v),
                    bits(&a),
                    bits(&force),
                    bits(&x),
                    bits(&acc),
                )
            };
            let (fixed, generic) = (run(false, 1e3), run(true, 1e3));
            assert!(fixed.0.is_none());
            assert!(fixed.1.iter().any(|&b| b != 0));
            assert_eq!(fixed, generic, "n = {n}");
            // A limit the response exceeds: both stop at the same row.
            let peak = f64::from_bits(
                *fixed
                    .1
                    .iter()
                    .max_by(|a, b| {
                        f64::from_bits(**a)
                            .abs()
                            .total_cmp(&f64::from_bits(**b).abs())
                    })
                    .unwrap(),
            )
            .abs();
            let (fixed, generic) = (run(false, 0.5 * peak), run(true, 0.5 * peak));
            assert!(fixed.0.is_some());
            assert_eq!(fixed, generic, "n = {n}, diverging");
        }
    }

    /// The blocked road input gives the per-sample expressions bit for bit — positions, roughness and
    /// f — forward and backward, across partial blocks and beyond the profile's end (smooth road there).
    #[test]
    fn road_input_equals_the_direct_samples_bit_for_bit() {
        let prof = sine_profile(0.01, 3.7, 60.0, 0.05);
        let model = crate::test_util::quarter_car(100.0);
        let nm = Newmark::average_acceleration(1e-3).unwrap();
        let st = VehicleStepper::new(&model, &nm, "v").unwrap();
        let nc = st.nc;
        let cx = vec![0.3; nc];
        let track = vec![0; nc];
        for (x0, speed, dir, first, steps) in [
            (2.0, 13.7, 1.0, 0, 1000),
            (2.0, 13.7, 1.0, 777, 130),
            (58.0, -9.1, -1.0, 5, 71),
            (55.0, 13.7, 1.0, 3, 600), // leaves the profile at 60 m within the chunk
        ] {
            let path = ContactPath {
                x0,
                speed,
                dir,
                cx: &cx,
                track: &track,
            };
            let (mut f, mut xs, mut rs) = (
                vec![0.0; steps * nc],
                vec![0.0; steps * nc],
                vec![0.0; steps * nc],
            );
            road_input(
                &path,
                &st,
                &prof,
                nm.dt,
                first,
                &mut f,
                Some((&mut xs, &mut rs)),
            );
            let mut off = 0;
            for s in 0..steps {
                for j in 0..nc {
                    let t = (first + s) as f64 * nm.dt;
                    let x = x0 + speed * t + dir * cx[j];
                    let (r, slope) = prof.sample(track[j], x).unwrap_or_else(|| {
                        off += 1;
                        (0.0, 0.0)
                    });
                    let fv = st.k[j] * r + st.c[j] * (slope * speed);
                    let row = s * nc + j;
                    assert_eq!(xs[row].to_bits(), x.to_bits(), "x, step {s}");
                    assert_eq!(rs[row].to_bits(), r.to_bits(), "r, step {s}");
                    assert_eq!(f[row].to_bits(), fv.to_bits(), "f, step {s}");
                }
            }
            assert_eq!(off > 0, x0 == 55.0, "samples off the profile: {off}");
        }
    }

    /// A cancel flag stops a pass with an error naming the step, on both loops; two vehicles leaving the
    /// profile report the earliest step, whichever vehicle it is, on both loops alike.
    #[test]
    fn cancel_and_the_earliest_fault() {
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
}

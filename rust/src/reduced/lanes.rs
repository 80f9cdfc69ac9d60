//! [`ReducedLanes`]: [`ROAD_LANES`] independent copies of one reduced road, stepped together for a
//! lockstep block of runs ([`crate::dynamics::lockstep`]) whose tyres are at the same places.
//!
//! The step is [`ReducedRoad`](super::ReducedRoad)'s with a diagonal K̂, split by what it depends on.
//! The contacts' φ_c (interpolated along their tracks) and G = φᵀK̂⁻¹φ depend on the places alone:
//! formed once per step for all lanes, by the single road's own code. What each lane carries from
//! step to step is its free response ξ = (q_free, q̇_free) — what the next step's coordinates and rates
//! would be without its new load — rather than (q, q̇, q̈): a diagonal road is in equilibrium after
//! every step (q̈ = F − c·q̇ − ω²·q, F = −Σ_c P_c φ_c its load; Newmark's update implies it), so the
//! next free response is an affine map of this one and of the step's load,
//! ξ₂ = A·ξ₁ + D·Σ_c P_c φ_c, with a 2 × 2 matrix A and a 2-vector D per coordinate
//! ([`free_response_map`]). The state's sweeps are then two: the commit (the load's sum, ξ's update,
//! and q₁ = q_free − K̂⁻¹Σ_c P_c φ_c for the finiteness check) and the prediction's dot products
//! d0 = −φᵀq_free, v0 = −φᵀq̇_free — two state vectors read twice a step instead of four vectors read
//! or written seven times, and ~37 operations a coordinate and lane instead of ~48. They run with the
//! lanes side by side (coordinate-major, [f64; 8] per coordinate: one AVX-512 register or two AVX2
//! registers, [`Simd`]), each shared per-coordinate value (φ_c, the map's factors) read once for
//! eight runs.
//!
//! Per lane the arithmetic equals the single road's in exact arithmetic; in floating point it differs
//! by round-off (the map applied in collapsed form, and the dot products summed in another order:
//! one running sum per lane here, four or eight partial sums there), so a lane's forces and
//! deflections equal its single pass's to round-off (tested), and a lane never depends on the others.

use std::sync::Arc;

use crate::dynamics::lockstep::{LaneResponse, LaneRoad, Lanes, ROAD_LANES};
use crate::dynamics::newmark::{velocity, Newmark};
use crate::dynamics::road::{check_initial_state, ContactPlace, Step};
use crate::error::{HbrError, Result};
use crate::fe::surface::Weights;
use crate::reduced::basis::{ReducedBasis, ReducedDamping};
use crate::reduced::road::{
    check_wheel_paths, contact_phis, diagonal_factors, diagonal_gram, four_rows,
};
use crate::reduced::simd::Simd;
use crate::reduced::track::Track;

/// One value per lane from `f(lane)`.
#[inline(always)]
fn lanes(f: impl Fn(usize) -> f64) -> Lanes {
    std::array::from_fn(f)
}

/// The per-coordinate factors of one step on a diagonal road: 1/K̂ and the map from one free
/// response to the next, ξ₂ = A·ξ₁ + D·s with s = Σ_c P_c φ_c.
struct StepMap {
    /// Per coordinate [a11, a12, a21, a22, d1, d2, 1/K̂, 0] (A row-major): one cache line, read
    /// as one stream by the commit.
    packed: Vec<[f64; 8]>,
    /// 1/K̂ alone (the Gram matrix's weights).
    inv: Vec<f64>,
    /// The free response of a state at rest: q_free = f_q·q (the first step's, from the start).
    f_q: Vec<f64>,
}

const A11: usize = 0;
const A12: usize = 1;
const A21: usize = 2;
const A22: usize = 3;
const D1: usize = 4;
const D2: usize = 5;
const INV: usize = 6;

/// [`StepMap`] for Newmark constants `a`, squared frequencies `omega2` and modal damping `c`
/// (unit modal masses). With the step's q₁ = Q − K̂⁻¹s and q̇₁ = V − a1·K̂⁻¹s (Newmark's velocity is
/// affine in q₁ with slope a1), equilibrium q̈₁ = −s − c·q̇₁ − ω²·q₁, and the free response of
/// (q₁, q̇₁, q̈₁) — q_free = f_q·q + f_v·q̇ + f_a·q̈ and q̇_free = a1(q_free − q) − a4·q̇ − a5·q̈ — the
/// next ξ is affine in (Q, V, s).
fn free_response_map(omega2: &[f64], c: &[f64], a: &[f64; 8]) -> StepMap {
    let [inv, f_q, f_v, f_a] = diagonal_factors(omega2, c, a);
    let nb = omega2.len();
    let mut m = StepMap {
        packed: vec![[0.0; 8]; nb],
        inv: inv.clone(),
        f_q: f_q.clone(),
    };
    let (a1, a4, a5) = (a[1], a[4], a[5]);
    for k in 0..nb {
        let i = inv[k];
        // q_free₂ = e_q·q₁ + e_v·q̇₁ − f_a·s and q̇_free₂ = a1·q_free₂ + g_q·q₁ + g_v·q̇₁ + a5·s.
        let e_q = f_q[k] - f_a[k] * omega2[k];
        let e_v = f_v[k] - f_a[k] * c[k];
        let g_q = a5 * omega2[k] - a1;
        let g_v = a5 * c[k] - a4;
        let d1 = -(e_q * i + e_v * a1 * i + f_a[k]);
        let p = &mut m.packed[k];
        p[INV] = i;
        p[A11] = e_q;
        p[A12] = e_v;
        p[D1] = d1;
        // a1·e_q + g_q with e_q − 1 = −ω²(1 + a3 + a5·c)/K̂ taken exactly: the sum cancels to
        // O(ω²·dt) on soft coordinates.
        p[A21] = omega2[k] * (a5 - a1 * (1.0 + a[3] + a5 * c[k]) * i);
        p[A22] = a1 * e_v + g_v;
        p[D2] = a1 * d1 - g_q * i - g_v * a1 * i + a5;
    }
    m
}

pub struct ReducedLanes {
    basis: Arc<ReducedBasis>,
    map: Option<StepMap>,
    consts: [f64; 8],
    dt: f64,
    /// Per coordinate, one value per lane: the free response of the next step, [q_free, q̇_free]
    /// side by side (one stream).
    x: Vec<[Lanes; 2]>,
    /// Σ_c P_c φ_c of the contacts beyond the last group of four (vehicles of more than four).
    load: Vec<Lanes>,
    /// The coordinates every live lane starts from (zeros without an initial state).
    q_start: Vec<f64>,
    tracks: Vec<Track>,
    /// Per contact (row-major n_c × n_b): φ_c, shared by the lanes; and the next step's, formed by
    /// [`LaneRoad::commit_and_predict`].
    phi: Vec<f64>,
    phi_next: Vec<f64>,
    zeros: Vec<f64>,
    initial: Option<Vec<f64>>,
    retired: [bool; ROAD_LANES],
    step: usize,
    /// The sweeps' instructions: one of [`Simd::available`].
    simd: Simd,
}

impl ReducedLanes {
    /// Lanes on `basis` (validated by the caller, [`ReducedBasis::validate`]); a basis with dense
    /// (non-Rayleigh) damping has no per-coordinate step and is refused.
    pub fn of_validated(basis: Arc<ReducedBasis>) -> Result<Self> {
        if !matches!(basis.damping, ReducedDamping::Diagonal(_)) {
            return Err(HbrError::invalid(
                "reduced road",
                "runs in lockstep need a diagonal reduced damping (Rayleigh damping); this basis has a \
                 dense one: run its passes one by one",
            ));
        }
        let nb = basis.n_basis();
        Ok(ReducedLanes {
            map: None,
            consts: [0.0; 8],
            dt: 0.0,
            x: vec![[[0.0; ROAD_LANES]; 2]; nb],
            load: Vec::new(),
            q_start: vec![0.0; nb],
            tracks: Vec::new(),
            phi: Vec::new(),
            phi_next: Vec::new(),
            zeros: vec![0.0; nb],
            initial: None,
            retired: [false; ROAD_LANES],
            step: 0,
            simd: Simd::available()[0],
            basis,
        })
    }

    /// The same lanes sweeping with `simd` instead of the widest path (to compare the paths); a
    /// path this CPU cannot run is refused.
    pub fn with_simd(mut self, simd: Simd) -> Result<Self> {
        self.simd = simd.supported("sweeps")?;
        Ok(self)
    }

    /// Every lane starts from the coordinates `q0` (a static state, e.g. the gravity preload) at rest.
    pub fn set_initial_coordinates(&mut self, q0: Vec<f64>) -> Result<()> {
        check_initial_state("reduced q0", &q0, self.x.len())?;
        self.initial = Some(q0);
        Ok(())
    }
}

impl LaneRoad for ReducedLanes {
    fn start(&mut self, places: &[ContactPlace], nm: &Newmark) -> Result<()> {
        check_wheel_paths(&self.basis, places)?;
        let a = nm.constants();
        let ReducedDamping::Diagonal(c) = &self.basis.damping else {
            unreachable!("refused in of_validated")
        };
        let map = free_response_map(&self.basis.omega2, c, &a);
        self.consts = a;
        self.dt = nm.dt;
        let nb = self.x.len();
        match &self.initial {
            Some(q0) => self.q_start.copy_from_slice(q0),
            None => self.q_start.fill(0.0),
        }
        // The first step's free response from rest (q̇ = q̈ = 0): the single road's expressions.
        for k in 0..nb {
            let q = self.q_start[k];
            let qf = map.f_q[k] * q;
            let vf = velocity(&a, qf, q, 0.0, 0.0);
            let live = |x: f64| lanes(|l| if self.retired[l] { 0.0 } else { x });
            self.x[k] = [live(qf), live(vf)];
        }
        self.map = Some(map);
        self.step = 0;
        let nc = places.len();
        self.tracks = (0..nc)
            .map(|_| Track::new(&self.basis.surface, nb))
            .collect();
        self.phi.resize(nc * nb, 0.0);
        self.phi_next.resize(nc * nb, 0.0);
        self.load = if nc > 4 {
            vec![[0.0; ROAD_LANES]; nb]
        } else {
            Vec::new()
        };
        Ok(())
    }

    /// The deflection of the start's state (the lanes keep free responses, not coordinates: the
    /// lockstep loop asks for it before the first step only).
    fn deflection(&self, places: &[ContactPlace], out: &mut [Lanes]) -> Result<()> {
        if self.step != 0 {
            return Err(HbrError::invalid(
                "reduced road",
                "the lanes' deflection is formed at the start only",
            ));
        }
        let nb = self.x.len();
        let mut phi = vec![0.0; nb];
        let mut w = Weights::new();
        for (o, p) in out.iter_mut().zip(places) {
            p.surface_weights_into(&self.basis.surface, 0, 0.0, &mut w)?;
            self.basis.project(&w, &mut phi);
            let mut s = 0.0;
            for (ph, q) in phi.iter().zip(&self.q_start) {
                s += ph * q;
            }
            *o = lanes(|l| if self.retired[l] { 0.0 } else { -s });
        }
        Ok(())
    }

    fn predict(&mut self, at: Step, places: &[ContactPlace], out: &mut LaneResponse) -> Result<()> {
        match self.simd {
            // SAFETY: `simd` is one of `Simd::available()`: the CPU has these instructions.
            #[cfg(target_arch = "x86_64")]
            Simd::Avx512 => unsafe { avx512::predict(self, at, places, out) },
            // SAFETY: as above.
            #[cfg(target_arch = "x86_64")]
            Simd::Avx2 => unsafe { avx2::predict(self, at, places, out) },
            _ => self.predict_body(at, places, out),
        }
    }

    fn commit(&mut self, forces: &[Lanes], failed: &mut [Option<HbrError>]) -> Result<()> {
        match self.simd {
            // SAFETY: `simd` is one of `Simd::available()`: the CPU has these instructions.
            #[cfg(target_arch = "x86_64")]
            Simd::Avx512 => unsafe { avx512::commit(self, forces, failed) },
            // SAFETY: as above.
            #[cfg(target_arch = "x86_64")]
            Simd::Avx2 => unsafe { avx2::commit(self, forces, failed) },
            _ => self.commit_body(forces, failed),
        }
    }

    /// For up to four contacts: the next step's φ and G, then one pass over the state, block by
    /// block of coordinates — the commit, then the next prediction's dot products while the block is
    /// in L1 (the state read and written once a step instead of read twice). Each value is the one
    /// `commit` and `predict` give (same operations, same order). A next place off the road is
    /// left for `predict` to report.
    fn commit_and_predict(
        &mut self,
        forces: &[Lanes],
        failed: &mut [Option<HbrError>],
        next: Step,
        places: &[ContactPlace],
        out: &mut LaneResponse,
    ) -> Result<bool> {
        match self.simd {
            // SAFETY: `simd` is one of `Simd::available()`: the CPU has these instructions.
            #[cfg(target_arch = "x86_64")]
            Simd::Avx512 => unsafe {
                avx512::commit_and_predict(self, forces, failed, next, places, out)
            },
            // SAFETY: as above.
            #[cfg(target_arch = "x86_64")]
            Simd::Avx2 => unsafe {
                avx2::commit_and_predict(self, forces, failed, next, places, out)
            },
            _ => self.commit_and_predict_body(forces, failed, next, places, out),
        }
    }

    fn retire(&mut self, lane: usize) {
        if lane >= ROAD_LANES {
            return;
        }
        self.retired[lane] = true;
        self.x
            .iter_mut()
            .for_each(|c| (c[0][lane], c[1][lane]) = (0.0, 0.0));
        self.load.iter_mut().for_each(|c| c[lane] = 0.0);
    }
}

/// The step's bodies compiled for one instruction set ([`Simd`]), a module each. Their functions are
/// `unsafe`: the caller makes sure the CPU has the feature.
#[cfg(target_arch = "x86_64")]
macro_rules! compiled_for {
    ($module:ident, $feature:literal) => {
        mod $module {
            use super::*;

            #[target_feature(enable = $feature)]
            pub(super) unsafe fn predict(
                road: &mut ReducedLanes,
                at: Step,
                places: &[ContactPlace],
                out: &mut LaneResponse,
            ) -> Result<()> {
                road.predict_body(at, places, out)
            }

            #[target_feature(enable = $feature)]
            pub(super) unsafe fn commit(
                road: &mut ReducedLanes,
                forces: &[Lanes],
                failed: &mut [Option<HbrError>],
            ) -> Result<()> {
                road.commit_body(forces, failed)
            }

            #[target_feature(enable = $feature)]
            pub(super) unsafe fn commit_and_predict(
                road: &mut ReducedLanes,
                forces: &[Lanes],
                failed: &mut [Option<HbrError>],
                next: Step,
                places: &[ContactPlace],
                out: &mut LaneResponse,
            ) -> Result<bool> {
                road.commit_and_predict_body(forces, failed, next, places, out)
            }
        }
    };
}

#[cfg(target_arch = "x86_64")]
compiled_for!(avx512, "avx512f");
#[cfg(target_arch = "x86_64")]
compiled_for!(avx2, "avx2");

/// Coordinates a block of [`free_dots4`]: its state (8 kB) and rows of φ stay in L1 between the
/// block's two sweeps.
const DOT_BLOCK: usize = 64;

/// Adds coordinates k0..k1 of the four rows r of φ times the lanes' q_free (to `d`) and q̇_free (to
/// `w`), each a running sum over the coordinates in order: one sweep for the four q_free sums and one
/// for the four q̇_free sums (eight sums of eight lanes, 16 AVX2 registers, in one sweep would live
/// on the stack).
#[inline(always)]
fn free_dots4_block(
    x: &[[Lanes; 2]],
    r: [&[f64]; 4],
    (k0, k1): (usize, usize),
    d: &mut [Lanes; 4],
    w: &mut [Lanes; 4],
) {
    let (x, r0, r1, r2, r3) = (
        &x[k0..k1],
        &r[0][k0..k1],
        &r[1][k0..k1],
        &r[2][k0..k1],
        &r[3][k0..k1],
    );
    for (half, sums) in [(0, d), (1, w)] {
        let [mut s0, mut s1, mut s2, mut s3] = *sums;
        for k in 0..x.len() {
            let y = x[k][half];
            let (p0, p1, p2, p3) = (r0[k], r1[k], r2[k], r3[k]);
            s0 = lanes(|l| s0[l] + p0 * y[l]);
            s1 = lanes(|l| s1[l] + p1 * y[l]);
            s2 = lanes(|l| s2[l] + p2 * y[l]);
            s3 = lanes(|l| s3[l] + p3 * y[l]);
        }
        *sums = [s0, s1, s2, s3];
    }
}

/// For four rows r of φ, per lane (φ_r·q_free, φ_r·q̇_free): [`free_dots4_block`] block by block of
/// [`DOT_BLOCK`] coordinates (the block's state and rows in L1 for its second sweep).
#[inline(always)]
fn free_dots4(x: &[[Lanes; 2]], r: [&[f64]; 4]) -> [(Lanes, Lanes); 4] {
    let nb = x.len();
    let z = [0.0; ROAD_LANES];
    let (mut d, mut w) = ([z; 4], [z; 4]);
    for k0 in (0..nb).step_by(DOT_BLOCK) {
        free_dots4_block(x, r, (k0, (k0 + DOT_BLOCK).min(nb)), &mut d, &mut w);
    }
    std::array::from_fn(|c| (d[c], w[c]))
}

/// One coordinate's commit for every lane: the load s = Σ_c P_c φ_c (with `more`, the groups before
/// the last, added), q₁ = q_free − K̂⁻¹s into the lanes' q₁·q₁ sums `sq`, and the next free response
/// ξ₂ = A·ξ₁ + D·s in place.
#[inline(always)]
fn commit_coordinate(
    fg: &[Lanes; 4],
    p: [f64; 4],
    more: Option<&Lanes>,
    f: &[f64; 8],
    x: &mut [Lanes; 2],
    sq: &mut Lanes,
) {
    let mut s = weighted_sum4(fg, p);
    if let Some(e) = more {
        s = lanes(|l| e[l] + s[l]);
    }
    let [q, v] = *x;
    let w = f[INV];
    let q1 = lanes(|l| q[l] - w * s[l]);
    *sq = lanes(|l| sq[l] + q1[l] * q1[l]);
    let (b11, b12, e1) = (f[A11], f[A12], f[D1]);
    let (b21, b22, e2) = (f[A21], f[A22], f[D2]);
    *x = [
        lanes(|l| b11 * q[l] + b12 * v[l] + e1 * s[l]),
        lanes(|l| b21 * q[l] + b22 * v[l] + e2 * s[l]),
    ];
}

/// Σ_c f_c·φ_c of four rows at coordinate k, per lane, in the single road's order
/// (`kernels::sub_weighted4`).
#[inline(always)]
fn weighted_sum4(f: &[Lanes; 4], p: [f64; 4]) -> Lanes {
    lanes(|l| ((f[0][l] * p[0] + f[1][l] * p[1]) + f[2][l] * p[2]) + f[3][l] * p[3])
}

impl ReducedLanes {
    /// φ of every contact at `places` (step `at`) into `phi`, and the shared G, H into `out`.
    #[inline(always)]
    fn shared_response(
        &mut self,
        at: Step,
        places: &[ContactPlace],
        out: &mut LaneResponse,
    ) -> Result<()> {
        let nb = self.x.len();
        let nc = places.len();
        let ReducedLanes {
            basis,
            map,
            tracks,
            phi,
            zeros,
            consts,
            ..
        } = self;
        let m = map
            .as_ref()
            .ok_or_else(|| HbrError::invalid("reduced road", "predict before start"))?;
        if tracks.len() != nc || out.d0.len() != nc || out.g.len() != nc * nc {
            return Err(HbrError::invalid(
                "reduced road",
                format!("{nc} contacts in a pass started with {}", tracks.len()),
            ));
        }
        contact_phis(basis, tracks, places, at, phi)?;
        diagonal_gram(phi, nb, &m.inv, zeros, consts[1], &mut out.g, &mut out.h);
        Ok(())
    }

    #[inline(always)]
    fn predict_body(
        &mut self,
        at: Step,
        places: &[ContactPlace],
        out: &mut LaneResponse,
    ) -> Result<()> {
        self.step = at.index;
        self.shared_response(at, places, out)?;
        let (nb, nc) = (self.x.len(), places.len());
        for c0 in (0..nc).step_by(4) {
            let r = four_rows(&self.phi, nb, nc, c0, &self.zeros);
            let dv = free_dots4(&self.x, r);
            for (k, (d, w)) in dv.iter().enumerate().take(nc - c0) {
                out.d0[c0 + k] = lanes(|l| -d[l]);
                out.v0[c0 + k] = lanes(|l| -w[l]);
            }
        }
        Ok(())
    }

    /// Lanes whose q₁·q₁ (`sq`) is not finite get their error in `failed` (a retired lane is zero).
    fn report_non_finite(&self, sq: Lanes, failed: &mut [Option<HbrError>]) {
        for (l, slot) in failed.iter_mut().enumerate().take(ROAD_LANES) {
            if !sq[l].is_finite() && !self.retired[l] {
                let i = self
                    .x
                    .iter()
                    .position(|x| !x[0][l].is_finite())
                    .unwrap_or(0);
                *slot = Some(HbrError::Simulation {
                    step: self.step,
                    time: self.step as f64 * self.dt,
                    message: format!(
                        "reduced road coordinate {i} is not finite (or beyond 1e154: diverged), value {}",
                        self.x[i][0][l]
                    ),
                });
            }
        }
    }

    /// The step's load s = Σ P_c φ_c group by group (all but the last group into `load`), then in one
    /// sweep with the last group: q₁ = q_free − K̂⁻¹s (its q₁·q₁ per lane) and the next free response
    /// ξ₂ = A·ξ₁ + D·s.
    #[inline(always)]
    fn commit_body(&mut self, forces: &[Lanes], failed: &mut [Option<HbrError>]) -> Result<()> {
        let nb = self.x.len();
        let nc = forces.len();
        let Some(m) = &self.map else {
            return Err(HbrError::invalid("reduced road", "commit before start"));
        };
        let group = |c0: usize| -> [Lanes; 4] {
            std::array::from_fn(|k| forces.get(c0 + k).copied().unwrap_or([0.0; ROAD_LANES]))
        };
        let last = (nc.max(1) - 1) / 4 * 4;
        let many = last > 0;
        if many {
            self.load.iter_mut().for_each(|x| *x = [0.0; ROAD_LANES]);
        }
        for c0 in (0..last).step_by(4) {
            let fg = group(c0);
            let r = four_rows(&self.phi, nb, nc, c0, &self.zeros);
            let (r0, r1, r2, r3) = (&r[0][..nb], &r[1][..nb], &r[2][..nb], &r[3][..nb]);
            for (k, x) in self.load[..nb].iter_mut().enumerate() {
                let s = weighted_sum4(&fg, [r0[k], r1[k], r2[k], r3[k]]);
                *x = lanes(|l| x[l] + s[l]);
            }
        }
        let fg = group(last);
        let r = four_rows(&self.phi, nb, nc, last, &self.zeros);
        let (r0, r1, r2, r3) = (&r[0][..nb], &r[1][..nb], &r[2][..nb], &r[3][..nb]);
        let (packed, x) = (&m.packed[..nb], &mut self.x[..nb]);
        let mut sq = [0.0; ROAD_LANES];
        for k in 0..nb {
            let more = many.then(|| &self.load[k]);
            let p = [r0[k], r1[k], r2[k], r3[k]];
            commit_coordinate(&fg, p, more, &packed[k], &mut x[k], &mut sq);
        }
        self.report_non_finite(sq, failed);
        Ok(())
    }

    #[inline(always)]
    fn commit_and_predict_body(
        &mut self,
        forces: &[Lanes],
        failed: &mut [Option<HbrError>],
        next: Step,
        places: &[ContactPlace],
        out: &mut LaneResponse,
    ) -> Result<bool> {
        if forces.len() > 4 || places.len() != forces.len() {
            self.commit(forces, failed)?;
            return Ok(false);
        }
        std::mem::swap(&mut self.phi, &mut self.phi_next);
        let formed = self.shared_response(next, places, out);
        // self.phi now holds the next step's φ (or is partly written), self.phi_next this step's.
        std::mem::swap(&mut self.phi, &mut self.phi_next);
        if formed.is_err() {
            self.commit(forces, failed)?;
            return Ok(false);
        }
        self.commit_then_next_dots(forces, failed, out);
        std::mem::swap(&mut self.phi, &mut self.phi_next);
        self.step = next.index;
        Ok(true)
    }

    /// [`LaneRoad::commit_and_predict`]'s pass (≤ 4 contacts; `phi` this step's rows, `phi_next` the
    /// next step's): per block of [`DOT_BLOCK`] coordinates the commit, then the next step's dot
    /// products over the block.
    #[inline(always)]
    fn commit_then_next_dots(
        &mut self,
        forces: &[Lanes],
        failed: &mut [Option<HbrError>],
        out: &mut LaneResponse,
    ) {
        let nb = self.x.len();
        let nc = forces.len();
        let m = self.map.as_ref().expect("started: shared_response checked");
        let fg: [Lanes; 4] =
            std::array::from_fn(|k| forces.get(k).copied().unwrap_or([0.0; ROAD_LANES]));
        let r = four_rows(&self.phi, nb, nc, 0, &self.zeros);
        let rn = four_rows(&self.phi_next, nb, nc, 0, &self.zeros);
        let (r0, r1, r2, r3) = (&r[0][..nb], &r[1][..nb], &r[2][..nb], &r[3][..nb]);
        let (packed, x) = (&m.packed[..nb], &mut self.x[..nb]);
        let mut sq = [0.0; ROAD_LANES];
        let z = [0.0; ROAD_LANES];
        let (mut d, mut w) = ([z; 4], [z; 4]);
        for k0 in (0..nb).step_by(DOT_BLOCK) {
            let k1 = (k0 + DOT_BLOCK).min(nb);
            for k in k0..k1 {
                let p = [r0[k], r1[k], r2[k], r3[k]];
                commit_coordinate(&fg, p, None, &packed[k], &mut x[k], &mut sq);
            }
            free_dots4_block(x, rn, (k0, k1), &mut d, &mut w);
        }
        for c in 0..nc {
            out.d0[c] = lanes(|l| -d[c][l]);
            out.v0[c] = lanes(|l| -w[c][l]);
        }
        self.report_non_finite(sq, failed);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Double-double numbers (~32 significant digits, error-free transformations): the oracle's
    /// arithmetic.
    #[derive(Clone, Copy)]
    struct Dd(f64, f64);

    impl Dd {
        fn of(x: f64) -> Dd {
            Dd(x, 0.0)
        }
        fn norm(s: f64, e: f64) -> Dd {
            let hi = s + e;
            Dd(hi, e - (hi - s))
        }
        fn add(self, y: Dd) -> Dd {
            let s = self.0 + y.0;
            let bb = s - self.0;
            let e = (self.0 - (s - bb)) + (y.0 - bb) + self.1 + y.1;
            Dd::norm(s, e)
        }
        fn neg(self) -> Dd {
            Dd(-self.0, -self.1)
        }
        fn sub(self, y: Dd) -> Dd {
            self.add(y.neg())
        }
        fn mul(self, y: Dd) -> Dd {
            let p = self.0 * y.0;
            let e = self.0.mul_add(y.0, -p) + self.0 * y.1 + self.1 * y.0;
            Dd::norm(p, e)
        }
        fn div(self, y: Dd) -> Dd {
            let q1 = self.0 / y.0;
            let r = self.sub(y.mul(Dd::of(q1)));
            let q2 = r.0 / y.0;
            let r = r.sub(y.mul(Dd::of(q2)));
            Dd::norm(q1, q2).add(Dd::of(r.0 / y.0))
        }
    }

    /// The lanes' map against Newmark's step followed by the next free response (the single road's
    /// recursion) carried out in double-double arithmetic: a loaded coordinate, 2 000 steps, for
    /// stiff, soft, damped and undamped coordinates and two Newmark rules. The map's free responses
    /// agree with the oracle to 1e-12 of their size (measured at most 2e-13, on the softest
    /// coordinate, where the f64 recursion of (q, q̇, q̈) itself is off by 1.6–1.9e-10: Newmark's
    /// a0·(q₁ − q₀) cancels there).
    #[test]
    fn free_response_map_equals_newmark_then_prediction() {
        let omega2 = [0.0, 1.0, 620.0, 4.0e4, 1.8e6, 4.0e7];
        let c = [0.0, 0.05, 1.2, 40.0, 900.0, 2.0e4];
        for (dt, beta, gamma) in [(1e-3, 0.25, 0.5), (2e-3, 0.3025, 0.6)] {
            let nm = Newmark::new(dt, beta, gamma).unwrap();
            let a = nm.constants();
            let m = free_response_map(&omega2, &c, &a);
            // Newmark's constants in double-double from the same dt, β, γ.
            let (d, b, g, one) = (Dd::of(dt), Dd::of(beta), Dd::of(gamma), Dd::of(1.0));
            let two = Dd::of(2.0);
            let e = [
                one.div(b.mul(d).mul(d)),
                g.div(b.mul(d)),
                one.div(b.mul(d)),
                one.div(two.mul(b)).sub(one),
                g.div(b).sub(one),
                d.div(two).mul(g.div(b).sub(two)),
                d.mul(one.sub(g)),
                g.mul(d),
            ];
            let velocity = |q1: Dd, q0: Dd, v0: Dd, acc0: Dd| {
                e[1].mul(q1.sub(q0)).sub(e[4].mul(v0)).sub(e[5].mul(acc0))
            };
            for k in 0..omega2.len() {
                let (w2, ck) = (Dd::of(omega2[k]), Dd::of(c[k]));
                let i = one.div(w2.add(e[0]).add(e[1].mul(ck)));
                let f_q = e[0].add(e[1].mul(ck)).mul(i);
                let f_v = e[2].add(e[4].mul(ck)).mul(i);
                let f_a = e[3].add(e[5].mul(ck)).mul(i);
                let (mut q, mut v, mut acc) = (Dd::of(1e-4), Dd::of(0.0), Dd::of(0.0));
                let (mut xq, mut xv) = (m.f_q[k] * 1e-4, velocity(f_q.mul(q), q, v, acc).0);
                let (mut worst, mut scale) = (0.0_f64, 0.0_f64);
                for step in 0..2000 {
                    let s = 3e-3 * (0.013 * step as f64).sin() + 1e-3;
                    let qf = f_q.mul(q).add(f_v.mul(v)).add(f_a.mul(acc));
                    let q1 = qf.sub(i.mul(Dd::of(s)));
                    let acc1 = e[0].mul(q1.sub(q)).sub(e[2].mul(v)).sub(e[3].mul(acc));
                    v = v.add(e[6].mul(acc)).add(e[7].mul(acc1));
                    (q, acc) = (q1, acc1);
                    let want_q = f_q.mul(q).add(f_v.mul(v)).add(f_a.mul(acc));
                    let want_v = velocity(want_q, q, v, acc);
                    let f = &m.packed[k];
                    (xq, xv) = (
                        f[A11] * xq + f[A12] * xv + f[D1] * s,
                        f[A21] * xq + f[A22] * xv + f[D2] * s,
                    );
                    scale = scale.max(want_q.0.abs()).max(want_v.0.abs() * dt);
                    let err_q = Dd::of(xq).sub(want_q).0.abs();
                    let err_v = Dd::of(xv).sub(want_v).0.abs() * dt;
                    worst = worst.max(err_q).max(err_v);
                }
                assert!(
                    worst <= 1e-12 * scale,
                    "dt {dt}, coordinate {k}: {:e} of the size",
                    worst / scale
                );
            }
        }
    }
}

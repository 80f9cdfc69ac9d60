//! [`ReducedLanes`]: [`ROAD_LANES`] independent copies of one reduced road, stepped together for a
//! lockstep block of runs ([`crate::dynamics::lockstep`]) whose tyres are at the same places.
//!
//! The step is [`ReducedRoad`](super::ReducedRoad)'s with a diagonal K̂, split by what it depends on.
//! The contacts' φ_c (interpolated along their tracks) and G = φᵀK̂⁻¹φ depend on the places alone:
//! formed once per step for all lanes, by the single road's own code. The state's sweeps — free
//! response, d0 = −φᵀq_free and v0 = −φᵀq̇_free, q₁ = q_free − K̂⁻¹Σ_c P_c φ_c, Newmark's update —
//! run with the lanes side by side (coordinate-major, [f64; 8] per coordinate: two AVX2 registers),
//! each shared per-coordinate value (φ_c, 1/K̂, the free-response factors) read once for eight runs.
//! Per lane the arithmetic is the single road's except the order of the dot products' sums (d0 and
//! v0, and the deflection at t = 0: one running sum per lane here, four or eight partial sums there),
//! so a lane's forces and deflections equal its single pass's to round-off (tested), and a lane never
//! depends on the others.

use std::sync::Arc;

use crate::dynamics::lockstep::{LaneResponse, LaneRoad, Lanes, ROAD_LANES};
use crate::dynamics::newmark::{advance_lanes, at_rest, velocity, Newmark};
use crate::dynamics::road::{check_initial_state, ContactPlace, Step};
use crate::error::{HbrError, Result};
use crate::fe::surface::Weights;
use crate::reduced::basis::{ReducedBasis, ReducedDamping};
use crate::reduced::road::{
    check_wheel_paths, contact_phis, diagonal_factors, diagonal_gram, four_rows,
};
use crate::reduced::track::Track;

/// One value per lane from `f(lane)`.
#[inline(always)]
fn lanes(f: impl Fn(usize) -> f64) -> Lanes {
    std::array::from_fn(f)
}

pub struct ReducedLanes {
    basis: Arc<ReducedBasis>,
    /// 1/K̂ and the free-response factors (q_free = f_q·q + f_v·q̇ + f_a·q̈), per coordinate.
    factors: Option<[Vec<f64>; 4]>,
    consts: [f64; 8],
    dt: f64,
    /// Per coordinate, one value per lane.
    q: Vec<Lanes>,
    v: Vec<Lanes>,
    a: Vec<Lanes>,
    q_free: Vec<Lanes>,
    tracks: Vec<Track>,
    /// Per contact (row-major n_c × n_b): φ_c, shared by the lanes.
    phi: Vec<f64>,
    zeros: Vec<f64>,
    initial: Option<Vec<f64>>,
    retired: [bool; ROAD_LANES],
    step: usize,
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
        let z = || vec![[0.0; ROAD_LANES]; nb];
        Ok(ReducedLanes {
            factors: None,
            consts: [0.0; 8],
            dt: 0.0,
            q: z(),
            v: z(),
            a: z(),
            q_free: z(),
            tracks: Vec::new(),
            phi: Vec::new(),
            zeros: vec![0.0; nb],
            initial: None,
            retired: [false; ROAD_LANES],
            step: 0,
            basis,
        })
    }

    /// Every lane starts from the coordinates `q0` (a static state, e.g. the gravity preload) at rest.
    pub fn set_initial_coordinates(&mut self, q0: Vec<f64>) -> Result<()> {
        check_initial_state("reduced q0", &q0, self.q.len())?;
        self.initial = Some(q0);
        Ok(())
    }

    /// Lane `lane`'s coordinates.
    pub fn coordinates(&self, lane: usize) -> Vec<f64> {
        self.q.iter().map(|x| x[lane]).collect()
    }
}

impl LaneRoad for ReducedLanes {
    fn start(&mut self, places: &[ContactPlace], nm: &Newmark) -> Result<()> {
        check_wheel_paths(&self.basis, places)?;
        let a = nm.constants();
        let ReducedDamping::Diagonal(c) = &self.basis.damping else {
            unreachable!("refused in of_validated")
        };
        self.factors = Some(diagonal_factors(&self.basis.omega2, c, &a));
        self.consts = a;
        self.dt = nm.dt;
        let nb = self.q.len();
        let (mut q, mut v, mut acc) = (vec![0.0; nb], vec![0.0; nb], vec![0.0; nb]);
        at_rest(self.initial.as_deref(), &mut q, &mut v, &mut acc);
        for k in 0..nb {
            let live = |x: f64| lanes(|l| if self.retired[l] { 0.0 } else { x });
            (self.q[k], self.v[k], self.a[k]) = (live(q[k]), live(v[k]), live(acc[k]));
        }
        self.step = 0;
        let nc = places.len();
        self.tracks = (0..nc)
            .map(|_| Track::new(&self.basis.surface, nb))
            .collect();
        self.phi.resize(nc * nb, 0.0);
        Ok(())
    }

    fn deflection(&self, places: &[ContactPlace], out: &mut [Lanes]) -> Result<()> {
        let nb = self.q.len();
        let mut phi = vec![0.0; nb];
        let mut w = Weights::new();
        for (o, p) in out.iter_mut().zip(places) {
            p.surface_weights_into(&self.basis.surface, 0, 0.0, &mut w)?;
            self.basis.project(&w, &mut phi);
            let mut s = [0.0; ROAD_LANES];
            for (ph, q) in phi.iter().zip(&self.q) {
                s = lanes(|l| s[l] + ph * q[l]);
            }
            *o = lanes(|l| -s[l]);
        }
        Ok(())
    }

    fn predict(&mut self, at: Step, places: &[ContactPlace], out: &mut LaneResponse) -> Result<()> {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU supports AVX2 (checked just above).
            return unsafe { predict_avx2(self, at, places, out) };
        }
        self.predict_body(at, places, out)
    }

    fn commit(&mut self, forces: &[Lanes], failed: &mut [Option<HbrError>]) -> Result<()> {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU supports AVX2 (checked just above).
            return unsafe { commit_avx2(self, forces, failed) };
        }
        self.commit_body(forces, failed)
    }

    fn retire(&mut self, lane: usize) {
        if lane >= ROAD_LANES {
            return;
        }
        self.retired[lane] = true;
        for x in [&mut self.q, &mut self.v, &mut self.a, &mut self.q_free] {
            x.iter_mut().for_each(|c| c[lane] = 0.0);
        }
    }
}

/// The step's bodies compiled for AVX2 (two registers hold the eight lanes); no FMA contraction, so
/// bit-identical to the baseline path.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn predict_avx2(
    road: &mut ReducedLanes,
    at: Step,
    places: &[ContactPlace],
    out: &mut LaneResponse,
) -> Result<()> {
    road.predict_body(at, places, out)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn commit_avx2(
    road: &mut ReducedLanes,
    forces: &[Lanes],
    failed: &mut [Option<HbrError>],
) -> Result<()> {
    road.commit_body(forces, failed)
}

/// With `FIRST`, the free response q_free = f_q·q + f_v·q̇ + f_a·q̈ of every lane into `q_free`
/// (else read from it); and for four rows r of φ, per lane (φ_r·q_free, φ_r·q̇_free), q̇_free Newmark's
/// velocity of q_free. One sweep over the coordinates, the lanes side by side.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn free_dots4<const FIRST: bool>(
    a: &[f64; 8],
    f: &[Vec<f64>; 4],
    q: &[Lanes],
    v: &[Lanes],
    acc: &[Lanes],
    q_free: &mut [Lanes],
    r: [&[f64]; 4],
) -> [(Lanes, Lanes); 4] {
    let nb = q.len();
    let (fq, fv, fa) = (&f[1][..nb], &f[2][..nb], &f[3][..nb]);
    let (v, acc, q_free) = (&v[..nb], &acc[..nb], &mut q_free[..nb]);
    let (r0, r1, r2, r3) = (&r[0][..nb], &r[1][..nb], &r[2][..nb], &r[3][..nb]);
    let z = [0.0; ROAD_LANES];
    let (mut d0, mut d1, mut d2, mut d3) = (z, z, z, z);
    let (mut w0, mut w1, mut w2, mut w3) = (z, z, z, z);
    for k in 0..nb {
        let (qk, vk, ak) = (q[k], v[k], acc[k]);
        let qf = if FIRST {
            let (x, y, s) = (fq[k], fv[k], fa[k]);
            let qf = lanes(|l| x * qk[l] + y * vk[l] + s * ak[l]);
            q_free[k] = qf;
            qf
        } else {
            q_free[k]
        };
        let vf = lanes(|l| velocity(a, qf[l], qk[l], vk[l], ak[l]));
        let (p0, p1, p2, p3) = (r0[k], r1[k], r2[k], r3[k]);
        d0 = lanes(|l| d0[l] + p0 * qf[l]);
        w0 = lanes(|l| w0[l] + p0 * vf[l]);
        d1 = lanes(|l| d1[l] + p1 * qf[l]);
        w1 = lanes(|l| w1[l] + p1 * vf[l]);
        d2 = lanes(|l| d2[l] + p2 * qf[l]);
        w2 = lanes(|l| w2[l] + p2 * vf[l]);
        d3 = lanes(|l| d3[l] + p3 * qf[l]);
        w3 = lanes(|l| w3[l] + p3 * vf[l]);
    }
    [(d0, w0), (d1, w1), (d2, w2), (d3, w3)]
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
        let nb = self.q.len();
        let nc = places.len();
        let ReducedLanes {
            basis,
            factors,
            tracks,
            phi,
            zeros,
            consts,
            ..
        } = self;
        let f = factors
            .as_ref()
            .ok_or_else(|| HbrError::invalid("reduced road", "predict before start"))?;
        if tracks.len() != nc || out.d0.len() != nc || out.g.len() != nc * nc {
            return Err(HbrError::invalid(
                "reduced road",
                format!("{nc} contacts in a pass started with {}", tracks.len()),
            ));
        }
        contact_phis(basis, tracks, places, at, phi)?;
        diagonal_gram(phi, nb, &f[0], zeros, consts[1], &mut out.g, &mut out.h);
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
        let a = self.consts;
        let (nb, nc) = (self.q.len(), places.len());
        let ReducedLanes {
            factors,
            q,
            v,
            a: acc,
            q_free,
            phi,
            zeros,
            ..
        } = self;
        let f = factors
            .as_ref()
            .expect("formed by start (shared_response checked)");
        for c0 in (0..nc).step_by(4) {
            let r = four_rows(phi, nb, nc, c0, zeros);
            let dv = if c0 == 0 {
                free_dots4::<true>(&a, f, q, v, acc, q_free, r)
            } else {
                free_dots4::<false>(&a, f, q, v, acc, q_free, r)
            };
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
                let i = self.q.iter().position(|x| !x[l].is_finite()).unwrap_or(0);
                *slot = Some(HbrError::Simulation {
                    step: self.step,
                    time: self.step as f64 * self.dt,
                    message: format!(
                        "reduced road coordinate {i} is not finite (or beyond 1e154: diverged), value {}",
                        self.q[i][l]
                    ),
                });
            }
        }
    }

    /// q₁ = q_free − K̂⁻¹·Σ P_c φ_c group by group, the last group in the sweep of Newmark's update.
    #[inline(always)]
    fn commit_body(&mut self, forces: &[Lanes], failed: &mut [Option<HbrError>]) -> Result<()> {
        let a = self.consts;
        let nb = self.q.len();
        let nc = forces.len();
        let inv = match &self.factors {
            Some(f) => &f[0][..nb],
            None => return Err(HbrError::invalid("reduced road", "commit before start")),
        };
        let group = |c0: usize| -> [Lanes; 4] {
            std::array::from_fn(|k| forces.get(c0 + k).copied().unwrap_or([0.0; ROAD_LANES]))
        };
        // q_free −= K̂⁻¹·Σ P_c φ_c for every group of four contacts but the last, ...
        let last = (nc.max(1) - 1) / 4 * 4;
        for c0 in (0..last).step_by(4) {
            let fg = group(c0);
            if fg.iter().flatten().all(|&p| p == 0.0) {
                continue;
            }
            let r = four_rows(&self.phi, nb, nc, c0, &self.zeros);
            let (r0, r1, r2, r3) = (&r[0][..nb], &r[1][..nb], &r[2][..nb], &r[3][..nb]);
            for (k, x) in self.q_free[..nb].iter_mut().enumerate() {
                let s = weighted_sum4(&fg, [r0[k], r1[k], r2[k], r3[k]]);
                let w = inv[k];
                *x = lanes(|l| x[l] - w * s[l]);
            }
        }
        // ... and the last group in the sweep that takes Newmark's step and sums q₁·q₁ per lane.
        let fg = group(last);
        let r = four_rows(&self.phi, nb, nc, last, &self.zeros);
        let (r0, r1, r2, r3) = (&r[0][..nb], &r[1][..nb], &r[2][..nb], &r[3][..nb]);
        let (q, v, acc, q_free) = (
            &mut self.q[..nb],
            &mut self.v[..nb],
            &mut self.a[..nb],
            &self.q_free[..nb],
        );
        let mut sq = [0.0; ROAD_LANES];
        for k in 0..nb {
            let s = weighted_sum4(&fg, [r0[k], r1[k], r2[k], r3[k]]);
            let w = inv[k];
            let x = q_free[k];
            let q1 = lanes(|l| x[l] - w * s[l]);
            advance_lanes(&a, &q1, &mut q[k], &mut v[k], &mut acc[k]);
            sq = lanes(|l| sq[l] + q1[l] * q1[l]);
        }
        self.report_non_finite(sq, failed);
        Ok(())
    }
}

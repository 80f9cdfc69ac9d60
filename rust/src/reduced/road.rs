//! The reduced road behind the stepping loop's [`Road`] interface: the full road's Newmark step
//! projected on the basis (u = Ψ·q with Ψᵀ M Ψ = I, Ψᵀ K Ψ = diag(ω²)).
//!
//! Each step, with the vehicles' Newmark constants a0..a7 and K̂ = diag(ω²) + a0·I + a1·C_r:
//! 1. free response q_free = K̂⁻¹·[(a0q + a2q̇ + a3q̈) + C_r(a1q + a4q̇ + a5q̈)] and its Newmark
//!    velocity q̇_free;
//! 2. per contact its footprint weights w on the surface (the full road's, `footprint_weights`) and
//!    φ_c = Ψᵀw_c;
//! 3. d = d0 + G·P with d0 = −φᵀq_free, G = φᵀK̂⁻¹φ (symmetric); ḋ = v0 + a1·G·P, v0 = −φᵀq̇_free;
//! 4. after the loop solves P: q₁ = q_free − Σ P_c·K̂⁻¹φ_c, then Newmark's q̇, q̈.
//!
//! With Rayleigh damping K̂ is diagonal and the free response is three per-coordinate factors formed
//! at the start of the pass; K̂⁻¹ is then applied inside the sweeps (no K̂⁻¹φ_c is formed), and the
//! contacts go four at a time: d0 and v0 of four contacts in one sweep over their φ, the ten entries
//! of G in another, the commit's Σ P_c K̂⁻¹φ_c in a third (rust/src/reduced/kernels.rs), over buffers
//! allocated once. Otherwise K̂⁻¹ is a dense n_basis² matrix formed once and applied to each φ_c.

use std::sync::Arc;

use crate::dynamics::newmark::{advance, at_rest, history_vectors, velocity, Newmark};
use crate::dynamics::road::{check_initial_state, ContactPlace, Road, RoadResponse, Step};
use crate::error::{HbrError, Result};
use crate::fe::surface::Weights;
use crate::reduced::basis::{ReducedBasis, ReducedDamping};
use crate::reduced::kernels::{axpy, dot, dot2, dots2x4, sub_weighted4, wdot, weighted_gram4};
use crate::reduced::simd::Simd;
use crate::reduced::track::Track;

enum Effective {
    /// Per coordinate: 1 / K̂ and the free response q_free = f_q·q + f_v·q̇ + f_a·q̈.
    Diagonal {
        inv: Vec<f64>,
        fq: Vec<f64>,
        fv: Vec<f64>,
        fa: Vec<f64>,
    },
    /// K̂⁻¹ and C_r, row-major n_b × n_b.
    Dense { inv: Vec<f64>, c: Vec<f64> },
}

fn dense_times(a: &[f64], x: &[f64], y: &mut [f64]) {
    let n = x.len();
    for (i, yi) in y.iter_mut().enumerate() {
        *yi = dot(&a[i * n..(i + 1) * n], x);
    }
}

/// Rows c0..c0 + 4 of n_b values of `phi` (row-major, `nc` rows), `zeros` for those beyond nc.
#[inline(always)]
pub(super) fn four_rows<'a>(
    phi: &'a [f64],
    nb: usize,
    nc: usize,
    c0: usize,
    zeros: &'a [f64],
) -> [&'a [f64]; 4] {
    std::array::from_fn(|k| {
        let c = c0 + k;
        if c < nc {
            &phi[c * nb..(c + 1) * nb]
        } else {
            zeros
        }
    })
}

/// A diagonal K̂'s answer at the contacts whose φ are the rows of `phi`: d0 = −φᵀq_free,
/// v0 = −φᵀq̇_free ([`diagonal_gram`] for G and H). Four contacts a sweep.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn diagonal_response(
    phi: &[f64],
    nb: usize,
    inv: &[f64],
    q_free: &[f64],
    v_free: &[f64],
    zeros: &[f64],
    a1: f64,
    out: &mut RoadResponse,
) {
    let nc = out.d0.len();
    for c0 in (0..nc).step_by(4) {
        let r = four_rows(phi, nb, nc, c0, zeros);
        let dv = dots2x4(r, q_free, v_free);
        for k in 0..4 {
            if c0 + k < nc {
                out.d0[c0 + k] = -dv[k].0;
                out.v0[c0 + k] = -dv[k].1;
            }
        }
    }
    diagonal_gram(phi, nb, inv, zeros, a1, &mut out.g, &mut out.h);
}

/// A diagonal K̂'s flexibility between the contacts whose φ are the rows of `phi` (n_c of n_b values):
/// G = φᵀK̂⁻¹φ (`inv` = 1/K̂), H = a1·G, row-major. Four contacts a sweep (every pair of a group in
/// one), pairs across groups one weighted product each. What the places alone fix: a lockstep
/// block's lanes share it.
#[inline(always)]
pub(super) fn diagonal_gram(
    phi: &[f64],
    nb: usize,
    inv: &[f64],
    zeros: &[f64],
    a1: f64,
    g_out: &mut [f64],
    h_out: &mut [f64],
) {
    let nc = phi.len() / nb.max(1);
    for c0 in (0..nc).step_by(4) {
        let r = four_rows(phi, nb, nc, c0, zeros);
        let g = weighted_gram4(r, inv);
        let mut p = 0;
        for k in 0..4 {
            for l in k..4 {
                let (ci, cj) = (c0 + k, c0 + l);
                if cj < nc {
                    g_out[ci * nc + cj] = g[p];
                    g_out[cj * nc + ci] = g[p];
                }
                p += 1;
            }
        }
        for ci in c0..(c0 + 4).min(nc) {
            for cj in (c0 + 4)..nc {
                let g = wdot(
                    &phi[ci * nb..(ci + 1) * nb],
                    inv,
                    &phi[cj * nb..(cj + 1) * nb],
                );
                g_out[ci * nc + cj] = g;
                g_out[cj * nc + ci] = g;
            }
        }
    }
    for (h, g) in h_out.iter_mut().zip(g_out.iter()) {
        *h = a1 * g;
    }
}

/// The diagonal K̂'s per-coordinate factors for Newmark constants `a` and modal damping `c`:
/// (1/K̂, f_q, f_v, f_a) with q_free = f_q·q + f_v·q̇ + f_a·q̈.
pub(super) fn diagonal_factors(omega2: &[f64], c: &[f64], a: &[f64; 8]) -> [Vec<f64>; 4] {
    let nb = omega2.len();
    let inv: Vec<f64> = (0..nb)
        .map(|k| 1.0 / (omega2[k] + a[0] + a[1] * c[k]))
        .collect();
    let factor =
        |m: f64, d: f64| -> Vec<f64> { (0..nb).map(|k| (m + d * c[k]) * inv[k]).collect() };
    [
        inv.clone(),
        factor(a[0], a[1]),
        factor(a[2], a[4]),
        factor(a[3], a[5]),
    ]
}

/// φ_c of every contact of `places` (step `at`) from its track, into the rows of `phi` (n_c × n_b);
/// a footprint off the road is the contact's error at that step. Inlined, so that the interpolation
/// runs with the instructions of the step that calls it (as a function of its own it was compiled for
/// SSE2: ~24 % of a single reduced pass on the default mesh).
#[inline(always)]
pub(super) fn contact_phis(
    basis: &ReducedBasis,
    tracks: &mut [Track],
    places: &[ContactPlace],
    at: Step,
    phi: &mut [f64],
) -> Result<()> {
    let nb = basis.n_basis();
    for ((track, p), phi_c) in tracks.iter_mut().zip(places).zip(phi.chunks_exact_mut(nb)) {
        track
            .phi(basis, p.x, p.y, &p.footprint, phi_c)
            .map_err(|msg| p.off_road(at.index, at.time, msg))?;
    }
    Ok(())
}

/// Every contact of `places` on a wheel path the basis was built for, else an error naming it.
pub(super) fn check_wheel_paths(basis: &ReducedBasis, places: &[ContactPlace]) -> Result<()> {
    for p in places {
        if !basis.paths.iter().any(|w| w.carries(p.y, &p.footprint)) {
            let known: Vec<String> = basis
                .paths
                .iter()
                .map(|w| format!("y = {:.4} m ({:?})", w.y, w.footprint))
                .collect();
            return Err(HbrError::invalid(
                "reduced road",
                format!(
                    "vehicle {}, contact {} runs at y = {:.4} m with footprint {:?}, not on a wheel path \
                     of the reduced basis ({}); build the basis for these wheel paths",
                    p.vehicle,
                    p.contact,
                    p.y,
                    p.footprint,
                    known.join(", ")
                ),
            ));
        }
    }
    Ok(())
}

pub struct ReducedRoad {
    basis: Arc<ReducedBasis>,
    eff: Option<Effective>,
    consts: [f64; 8],
    dt: f64,
    q: Vec<f64>,
    v: Vec<f64>,
    a: Vec<f64>,
    q_free: Vec<f64>,
    v_free: Vec<f64>,
    scratch: [Vec<f64>; 2],
    /// Per contact: its footprint's φ along x (interpolated between break points).
    tracks: Vec<Track>,
    /// Per contact (row-major n_c × n_b): φ_c = Ψᵀw_c and, when K̂⁻¹ is dense, K̂⁻¹φ_c.
    phi: Vec<f64>,
    kphi: Vec<f64>,
    /// n_b zeros: the row that pads a group of fewer than four contacts in the diagonal sweeps.
    zeros: Vec<f64>,
    record: Vec<usize>,
    history: Vec<f64>,
    initial: Option<Vec<f64>>,
    step: usize,
    /// The step's instructions: one of [`Simd::available`].
    simd: Simd,
}

impl ReducedRoad {
    /// The road for `basis`; `record`: basis rows (surface vertical DOFs) whose displacement is kept
    /// at every step.
    pub fn new(basis: Arc<ReducedBasis>, record: Vec<usize>) -> Result<Self> {
        basis.validate()?;
        Self::of_validated(basis, record)
    }

    /// [`ReducedRoad::new`] for a basis the caller has validated ([`ReducedBasis::validate`]) since it
    /// last changed: a basis shared by many passes is not scanned again for each (its finiteness
    /// check reads every value, ~70 MB on the default mesh, ~5 % of a 5 000-step pass).
    pub fn of_validated(basis: Arc<ReducedBasis>, record: Vec<usize>) -> Result<Self> {
        let ns = basis.surface_dofs.len();
        if let Some(&r) = record.iter().find(|&&r| r >= ns) {
            return Err(HbrError::invalid(
                "record",
                format!("surface row {r} is not below the basis's {ns} surface DOFs"),
            ));
        }
        let nb = basis.n_basis();
        Ok(ReducedRoad {
            basis,
            eff: None,
            consts: [0.0; 8],
            dt: 0.0,
            q: vec![0.0; nb],
            v: vec![0.0; nb],
            a: vec![0.0; nb],
            q_free: vec![0.0; nb],
            v_free: vec![0.0; nb],
            scratch: [vec![0.0; nb], vec![0.0; nb]],
            tracks: Vec::new(),
            phi: Vec::new(),
            kphi: Vec::new(),
            zeros: vec![0.0; nb],
            record,
            history: Vec::new(),
            initial: None,
            step: 0,
            simd: Simd::available()[0],
        })
    }

    /// The same road stepping with `simd` instead of the widest path (to compare the paths); a path
    /// this CPU cannot run is refused.
    pub fn with_simd(mut self, simd: Simd) -> Result<Self> {
        self.simd = simd.supported("steps")?;
        Ok(self)
    }

    /// Start from the coordinates `q0` (a static state, e.g. the gravity preload) at rest.
    pub fn set_initial_coordinates(&mut self, q0: Vec<f64>) -> Result<()> {
        check_initial_state("reduced q0", &q0, self.q.len())?;
        self.initial = Some(q0);
        Ok(())
    }

    pub fn coordinates(&self) -> &[f64] {
        &self.q
    }

    /// Recorded surface displacements (m, up), row-major (sample, record row), samples 0..=steps.
    pub fn history(&self) -> &[f64] {
        &self.history
    }

    // Inlined: its dot products are compiled with the step's instructions.
    #[inline(always)]
    fn record_now(&mut self) {
        let nb = self.q.len();
        for &r in &self.record {
            let row = &self.basis.psi[r * nb..(r + 1) * nb];
            self.history.push(dot(row, &self.q));
        }
    }

    fn weights_into(
        basis: &ReducedBasis,
        p: &ContactPlace,
        step: usize,
        t: f64,
        w: &mut Weights,
    ) -> Result<()> {
        p.surface_weights_into(&basis.surface, step, t, w)
    }
}

impl Road for ReducedRoad {
    fn is_rigid(&self) -> bool {
        false
    }

    /// Forms K̂ for the pass's Newmark constants and checks that every contact runs on a wheel path
    /// the basis was built for.
    fn start(&mut self, places: &[ContactPlace], _static: &[f64], nm: &Newmark) -> Result<()> {
        check_wheel_paths(&self.basis, places)?;
        let a = nm.constants();
        let nb = self.q.len();
        let w2 = &self.basis.omega2;
        self.eff = Some(match &self.basis.damping {
            ReducedDamping::Diagonal(c) => {
                let [inv, fq, fv, fa] = diagonal_factors(w2, c, &a);
                Effective::Diagonal { inv, fq, fv, fa }
            }
            ReducedDamping::Dense(c) => {
                let khat = nalgebra::DMatrix::from_fn(nb, nb, |i, j| {
                    a[1] * c[i * nb + j] + if i == j { w2[i] + a[0] } else { 0.0 }
                });
                let chol = nalgebra::Cholesky::new(khat).ok_or_else(|| {
                    HbrError::Factorization(
                        "the reduced road's effective matrix is not positive definite".into(),
                    )
                })?;
                let inv = chol.inverse();
                Effective::Dense {
                    inv: (0..nb * nb).map(|e| inv[(e / nb, e % nb)]).collect(),
                    c: c.clone(),
                }
            }
        });
        self.consts = a;
        self.dt = nm.dt;
        at_rest(
            self.initial.as_deref(),
            &mut self.q,
            &mut self.v,
            &mut self.a,
        );
        self.history.clear();
        self.step = 0;
        let nc = places.len();
        self.tracks = (0..nc)
            .map(|_| Track::new(&self.basis.surface, nb))
            .collect();
        self.phi.resize(nc * nb, 0.0);
        self.kphi.resize(nc * nb, 0.0);
        self.record_now();
        Ok(())
    }

    fn deflection(&self, places: &[ContactPlace], out: &mut [f64]) -> Result<()> {
        let mut phi = vec![0.0; self.q.len()];
        let mut w = Weights::new();
        for (o, p) in out.iter_mut().zip(places) {
            Self::weights_into(&self.basis, p, 0, 0.0, &mut w)?;
            self.basis.project(&w, &mut phi);
            *o = -dot(&phi, &self.q);
        }
        Ok(())
    }

    fn predict(&mut self, at: Step, places: &[ContactPlace], out: &mut RoadResponse) -> Result<()> {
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

    fn commit(&mut self, _places: &[ContactPlace], forces: &[f64]) -> Result<()> {
        match self.simd {
            // SAFETY: `simd` is one of `Simd::available()`: the CPU has these instructions.
            #[cfg(target_arch = "x86_64")]
            Simd::Avx512 => unsafe { avx512::commit(self, forces) },
            // SAFETY: as above.
            #[cfg(target_arch = "x86_64")]
            Simd::Avx2 => unsafe { avx2::commit(self, forces) },
            _ => self.commit_body(forces),
        }
    }
}

/// The step's bodies compiled for one instruction set ([`Simd`]: 8, 4 or 2 doubles a register), a
/// module each; without FMA contraction every path gives the same bits. Their functions are
/// `unsafe`: the caller makes sure the CPU has the feature.
#[cfg(target_arch = "x86_64")]
macro_rules! compiled_for {
    ($module:ident, $feature:literal) => {
        mod $module {
            use super::*;

            #[target_feature(enable = $feature)]
            pub(super) unsafe fn predict(
                road: &mut ReducedRoad,
                at: Step,
                places: &[ContactPlace],
                out: &mut RoadResponse,
            ) -> Result<()> {
                road.predict_body(at, places, out)
            }

            #[target_feature(enable = $feature)]
            pub(super) unsafe fn commit(road: &mut ReducedRoad, forces: &[f64]) -> Result<()> {
                road.commit_body(forces)
            }
        }
    };
}

#[cfg(target_arch = "x86_64")]
compiled_for!(avx512, "avx512f");
#[cfg(target_arch = "x86_64")]
compiled_for!(avx2, "avx2");

impl ReducedRoad {
    #[inline(always)]
    fn predict_body(
        &mut self,
        at: Step,
        places: &[ContactPlace],
        out: &mut RoadResponse,
    ) -> Result<()> {
        self.step = at.index;
        let a = self.consts;
        let nb = self.q.len();
        let nc = places.len();
        let ReducedRoad {
            basis,
            eff,
            q,
            v,
            a: acc,
            q_free,
            v_free,
            scratch,
            tracks,
            phi,
            kphi,
            zeros,
            ..
        } = self;
        let eff = eff
            .as_ref()
            .ok_or_else(|| HbrError::invalid("reduced road", "predict before start"))?;
        if tracks.len() != nc || phi.len() != nc * nb || kphi.len() != nc * nb {
            return Err(HbrError::invalid(
                "reduced road",
                format!("{nc} contacts in a pass started with {}", tracks.len()),
            ));
        }
        contact_phis(basis, tracks, places, at, phi)?;
        // K̂⁻¹φ_c is kept only when K̂⁻¹ is dense; a diagonal one is applied inside the sweeps.
        if let Effective::Dense { inv, .. } = eff {
            for (phi_c, kphi_c) in phi.chunks_exact(nb).zip(kphi.chunks_exact_mut(nb)) {
                dense_times(inv, phi_c, kphi_c);
            }
        }
        // Free response (M = I in these coordinates) and its Newmark velocity. (Slices of length
        // n_b, not the Vecs: the loops then vectorise without bounds checks or reloads.)
        let (q, v, acc) = (&q[..nb], &v[..nb], &acc[..nb]);
        let (q_free, v_free) = (&mut q_free[..nb], &mut v_free[..nb]);
        match eff {
            Effective::Diagonal { inv, fq, fv, fa } => {
                // q_free and its velocity in one sweep, then the contacts' answer from φ alone.
                let (fq, fv, fa) = (&fq[..nb], &fv[..nb], &fa[..nb]);
                for i in 0..nb {
                    let qf = fq[i] * q[i] + fv[i] * v[i] + fa[i] * acc[i];
                    q_free[i] = qf;
                    v_free[i] = velocity(&a, qf, q[i], v[i], acc[i]);
                }
                diagonal_response(phi, nb, inv, q_free, v_free, zeros, a[1], out);
                return Ok(());
            }
            Effective::Dense { inv, c } => {
                let [xm, xc] = scratch;
                let (xm, xc) = (&mut xm[..nb], &mut xc[..nb]);
                history_vectors(&a, q, v, acc, xm, xc);
                dense_times(c, xc, q_free);
                for (x, h) in xm.iter_mut().zip(q_free.iter()) {
                    *x += h;
                }
                dense_times(inv, xm, q_free);
            }
        }
        for i in 0..nb {
            v_free[i] = velocity(&a, q_free[i], q[i], v[i], acc[i]);
        }
        for ci in 0..nc {
            let phi_i = &phi[ci * nb..(ci + 1) * nb];
            let (d0, v0) = dot2(phi_i, q_free, v_free);
            out.d0[ci] = -d0;
            out.v0[ci] = -v0;
            for cj in ci..nc {
                let g = dot(phi_i, &kphi[cj * nb..(cj + 1) * nb]);
                out.g[ci * nc + cj] = g;
                out.g[cj * nc + ci] = g;
                out.h[ci * nc + cj] = a[1] * g;
                out.h[cj * nc + ci] = a[1] * g;
            }
        }
        Ok(())
    }

    #[inline(always)]
    fn commit_body(&mut self, forces: &[f64]) -> Result<()> {
        let a = self.consts;
        let nb = self.q.len();
        match &self.eff {
            Some(Effective::Diagonal { inv, .. }) => {
                // q₁ = q_free − K̂⁻¹·Σ_c P_c φ_c, four contacts a sweep. (Fusing Newmark's advance
                // into this sweep was measured slower: 28 against 23 µs a step on the default mesh.)
                let nc = forces.len();
                for c0 in (0..nc).step_by(4) {
                    let f: [f64; 4] =
                        std::array::from_fn(|k| forces.get(c0 + k).copied().unwrap_or(0.0));
                    if f.iter().all(|&p| p == 0.0) {
                        continue;
                    }
                    let r = four_rows(&self.phi, nb, nc, c0, &self.zeros);
                    sub_weighted4(r, f, inv, &mut self.q_free);
                }
            }
            _ => {
                for (kphi, &p) in self.kphi.chunks_exact(nb).zip(forces) {
                    if p != 0.0 {
                        axpy(-p, kphi, &mut self.q_free);
                    }
                }
            }
        }
        let (q1, q, v, acc) = (
            &self.q_free[..nb],
            &self.q[..nb],
            &mut self.v[..nb],
            &mut self.a[..nb],
        );
        for i in 0..nb {
            (v[i], acc[i]) = advance(&a, q1[i], q[i], v[i], acc[i]);
        }
        std::mem::swap(&mut self.q, &mut self.q_free);
        // One vectorised sweep: q·q is finite unless a coordinate is not (or beyond 1e154 m, a
        // divergence too); only then look for which.
        if !dot(&self.q, &self.q).is_finite() {
            let i = self.q.iter().position(|x| !x.is_finite()).unwrap_or(0);
            return Err(HbrError::Simulation {
                step: self.step,
                time: self.step as f64 * self.dt,
                message: format!(
                    "reduced road coordinate {i} is not finite (or beyond 1e154: diverged), value {}",
                    self.q[i]
                ),
            });
        }
        self.record_now();
        Ok(())
    }
}

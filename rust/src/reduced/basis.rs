//! The reduced road's basis: load-dependent Ritz vectors from the wheel-path surface loads.
//!
//! 1. **Load space.** For each wheel path (a lateral position y and a footprint) the surface weights
//!    of the footprint are sampled at every position along the road where they change form (each grid
//!    line ± half the footprint length) and three points between; the span of these samples (an
//!    eigen-decomposition of their Gram matrix, rank-revealing) is every load a tyre on that path can
//!    apply — exactly, since between break points the weights are polynomials of degree ≤ 3.
//! 2. **Krylov blocks.** V₁ = K⁻¹E, V_{j+1} = K⁻¹M·V_j (the load-dependent Ritz recurrence), each block
//!    M-orthonormalised against all previous ones (block classical Gram–Schmidt, twice) and within
//!    itself (eigen-decomposition of its M-Gram matrix, dropping directions the earlier blocks already
//!    hold, then once more on the result), the M-orthogonality measured (`orthogonality_error`). K is
//!    factorised once with hbr's sparse Cholesky. The first block makes the static response to every
//!    wheel-path load exact.
//! 3. **A-posteriori estimate.** After block j+1 a probe — a unit footprint load moving along each
//!    wheel path over the whole road at `probe_speed` — is run on the reduced models of j and of j+1
//!    blocks (cheap); η_j = max over paths of the relative r.m.s. difference of the deflection under
//!    the load. The build stops at the first j with η_j ≤ `tol` and keeps the j+1 blocks (η_j, the
//!    change the last block made, is then a conservative estimate of their error).
//! 4. **Diagonal form.** The reduced K (Vᵀ K V, with Vᵀ M V = I) is eigen-decomposed: in the new
//!    coordinates M = I, K = diag(ω²), and C = diag when the damping is Rayleigh-proportional (dense
//!    otherwise, e.g. Lysmer dashpots or per-layer damping). Only the rows of the transformed basis on
//!    the surface's vertical DOFs are kept: what tyres load and what is recorded.

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering as AtomicOrdering};
use std::sync::Arc;
use std::time::Instant;

use faer::sparse::SparseColMat;
use faer::{Accum, Mat, Par};

use crate::dynamics::linear_road::check_road_matrices;
use crate::dynamics::road::Footprint;
use crate::error::{HbrError, Result};
use crate::fe::surface::{Surface, Weights};
use crate::memory::Budget;
use crate::reduced::dense::{eigen, gram_deviation, orthonormalise_block, sparse_times};
use crate::reduced::load_space::{path_loads, surface_rows};
use crate::reduced::probe::{modal, moving_load_deflection, rel_rms_difference};
use crate::sparse::{linear_combination, Ordering, SparseCholesky};

/// Bumped whenever the method changes what a basis contains (caches keyed on it rebuild).
pub const MODEL_VERSION: u32 = 2;

/// Where tyres load the road: every contact of a pass must run on one of these (its lateral position
/// y, m, and its footprint).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WheelPath {
    pub y: f64,
    pub footprint: Footprint,
}

impl WheelPath {
    /// Whether a contact at lateral position `y` (m) with footprint `fp` runs on this path.
    pub fn carries(&self, y: f64, fp: &Footprint) -> bool {
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-9 * (1.0 + a.abs().max(b.abs()));
        close(self.y, y)
            && close(self.footprint.length, fp.length)
            && close(self.footprint.width, fp.width)
            && close(self.footprint.spacing, fp.spacing)
            && self.footprint.count == fp.count
    }
}

/// Settings of the build.
#[derive(Debug, Clone)]
pub struct BasisOptions {
    /// Accuracy target of the a-posteriori estimate (relative, e.g. 0.005).
    pub tol: f64,
    /// Upper limit on the Krylov blocks.
    pub max_blocks: usize,
    /// Speed (m/s) and time step (s) of the estimate's moving-load probe.
    pub probe_speed: f64,
    pub probe_dt: f64,
    /// Shift σ ((rad/s)²): the recurrence uses K + σM (needed when K is singular, e.g. a free bottom
    /// with Lysmer dashpots); 0 otherwise.
    pub shift: f64,
    /// Bytes the build may use (None: MemAvailable).
    pub memory_limit: Option<usize>,
    pub parallel: bool,
}

impl Default for BasisOptions {
    fn default() -> Self {
        BasisOptions {
            tol: 0.005,
            max_blocks: 8,
            probe_speed: 30.0,
            probe_dt: 1e-3,
            shift: 0.0,
            memory_limit: None,
            parallel: true,
        }
    }
}

impl BasisOptions {
    pub fn validate(&self) -> Result<()> {
        if !(self.tol.is_finite() && self.tol > 0.0 && self.tol < 1.0) {
            return Err(HbrError::invalid(
                "reduced_tol",
                format!("must be a relative accuracy in (0, 1), got {}", self.tol),
            ));
        }
        if !(2..=50).contains(&self.max_blocks) {
            return Err(HbrError::invalid(
                "max_blocks",
                format!(
                    "must be 2..50 (the estimate compares two block counts), got {}",
                    self.max_blocks
                ),
            ));
        }
        for (name, v, unit) in [
            ("probe_speed", self.probe_speed, "m/s"),
            ("probe_dt", self.probe_dt, "s"),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(HbrError::invalid(
                    name,
                    format!("must be positive in {unit}, got {v}"),
                ));
            }
        }
        if !(self.shift.is_finite() && self.shift >= 0.0) {
            return Err(HbrError::invalid(
                "shift",
                format!("must be >= 0 ((rad/s)^2), got {}", self.shift),
            ));
        }
        Ok(())
    }
}

/// The reduced damping in the diagonal coordinates.
#[derive(Debug, Clone, PartialEq)]
pub enum ReducedDamping {
    /// Rayleigh-proportional damping: one coefficient per coordinate (1/s).
    Diagonal(Vec<f64>),
    /// Row-major n_b × n_b (1/s).
    Dense(Vec<f64>),
}

/// What the build did, for `Result.info["reduced_road"]`.
#[derive(Debug, Clone, Default)]
pub struct BuildReport {
    pub n_dof: usize,
    pub n_basis: usize,
    pub block_sizes: Vec<usize>,
    /// η_j after each block j ≥ 1 compared (see the module docs).
    pub estimates: Vec<f64>,
    /// The estimate of the kept basis (η of the last comparison).
    pub estimate: f64,
    /// Largest relative error of the static deflection under sampled footprints, reduced vs full
    /// (independent solves with the full factor; NaN when the recurrence was shifted).
    pub static_error: f64,
    /// Largest entry of |VᵀMV − I| measured within each block and between consecutive blocks (the
    /// basis V is meant to be M-orthonormal; round-off level, ~1e-13, when it is).
    pub orthogonality_error: f64,
    pub build_s: f64,
    pub factor_s: f64,
    pub n_solves: usize,
    pub nnz_l: usize,
    /// Peak memory estimate of the build (factor + basis + work), bytes.
    pub peak_bytes: usize,
}

/// The reduced road model: M = I, K = diag(ω²), C (diagonal or dense) in its coordinates, and the
/// basis rows on the surface's vertical DOFs.
#[derive(Debug, Clone)]
pub struct ReducedBasis {
    pub omega2: Vec<f64>,
    pub damping: ReducedDamping,
    /// The surface with cells numbered by basis row (the rows of `psi`).
    pub surface: Surface,
    /// Full-model DOF of each basis row.
    pub surface_dofs: Vec<usize>,
    /// Row-major (surface rows × n_basis): the surface vertical displacement (m) per unit coordinate.
    pub psi: Vec<f64>,
    pub paths: Vec<WheelPath>,
    pub report: BuildReport,
}

impl ReducedBasis {
    pub fn n_basis(&self) -> usize {
        self.omega2.len()
    }

    /// Check the arrays fit together (a basis read back from a file).
    pub fn validate(&self) -> Result<()> {
        let nb = self.n_basis();
        let ns = self.surface_dofs.len();
        if nb == 0 {
            return Err(HbrError::invalid("reduced basis", "has no vectors"));
        }
        if self.psi.len() != ns * nb {
            return Err(HbrError::shape(
                "reduced psi",
                format!("{ns} x {nb}"),
                self.psi.len().to_string(),
            ));
        }
        match &self.damping {
            ReducedDamping::Diagonal(c) if c.len() != nb => {
                return Err(HbrError::shape(
                    "reduced damping",
                    nb.to_string(),
                    c.len().to_string(),
                ))
            }
            ReducedDamping::Dense(c) if c.len() != nb * nb => {
                return Err(HbrError::shape(
                    "reduced damping",
                    format!("{nb} x {nb}"),
                    c.len().to_string(),
                ))
            }
            _ => {}
        }
        let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
        let c = match &self.damping {
            ReducedDamping::Diagonal(c) | ReducedDamping::Dense(c) => c,
        };
        if !(finite(&self.omega2) && finite(&self.psi) && finite(c)) {
            return Err(HbrError::invalid("reduced basis", "contains NaN or inf"));
        }
        if self.omega2.iter().any(|&w| w < 0.0) {
            return Err(HbrError::invalid(
                "reduced omega2",
                "has a negative stiffness",
            ));
        }
        self.surface.validate(ns)?;
        Ok(())
    }

    /// φ = Σ_r w_r·Ψ[r, :] for weights w on basis rows (a footprint's load in the basis coordinates).
    pub fn project(&self, w: &[(usize, f64)], out: &mut [f64]) {
        let nb = self.n_basis();
        out.fill(0.0);
        for &(row, wt) in w {
            let r = &self.psi[row * nb..(row + 1) * nb];
            for (o, &p) in out.iter_mut().zip(r) {
                *o += wt * p;
            }
        }
    }
}

/// Build the reduced basis of the road (M, C, K on the free DOFs, full symmetric storage; its top
/// `surface`) for tyres on `paths`. `progress` counts finished blocks; `cancel` stops the build
/// between blocks.
#[allow(clippy::too_many_arguments)]
pub fn build_basis(
    m: &SparseColMat<usize, f64>,
    c: &SparseColMat<usize, f64>,
    k: &SparseColMat<usize, f64>,
    surface: &Surface,
    paths: &[WheelPath],
    ordering: &Ordering,
    opts: &BasisOptions,
    progress: Option<Arc<AtomicUsize>>,
    cancel: Option<Arc<AtomicBool>>,
) -> Result<ReducedBasis> {
    let t_start = Instant::now();
    opts.validate()?;
    let n = check_road_matrices(m, c, k)?;
    surface.validate(n)?;
    if paths.is_empty() {
        return Err(HbrError::invalid(
            "wheel paths",
            "the basis needs at least one wheel path",
        ));
    }
    for (i, p) in paths.iter().enumerate() {
        p.footprint
            .validate(&format!("wheel_paths[{i}].footprint"))?;
    }
    let (local, surface_dofs) = surface_rows(surface);
    let loads = paths
        .iter()
        .map(|p| path_loads(&local, p))
        .collect::<Result<Vec<_>>>()?;
    let n_e: usize = loads.iter().map(|l| l.rank).sum();

    // The matrix of the recurrence and its factor; refuse before allocating when it would not fit.
    let k_s = if opts.shift > 0.0 {
        linear_combination(&[(k, 1.0), (m, opts.shift)], "K + shift M")?
    } else {
        k.clone()
    };
    let solver = if opts.parallel {
        SparseCholesky::parallel()
    } else {
        SparseCholesky::sequential()
    };
    let solver = match opts.memory_limit {
        Some(b) => solver.with_memory_limit(b),
        None => solver,
    };
    let symbolic = solver.analyse(k_s.as_ref().symbolic(), ordering)?;
    let max_vectors = n_e * opts.max_blocks;
    let basis_bytes = 8 * n * (max_vectors + 4 * n_e);
    let peak = symbolic.memory_bytes() + basis_bytes;
    if let Some(budget) = Budget::new(opts.memory_limit) {
        budget.scaled(0.9, "90 % of the memory available").check(
            &format!(
                "the reduced road's build (factor {:.2} GB + up to {max_vectors} basis vectors of {n} \
                 DOFs, {:.2} GB)",
                symbolic.memory_bytes() as f64 / 1e9,
                basis_bytes as f64 / 1e9
            ),
            peak,
            "use a coarser mesh or fewer wheel paths",
        )?;
    }
    let factor = solver.factorize(&symbolic, k_s.as_ref())?;
    drop(k_s);
    let par = if opts.parallel {
        Par::rayon(0)
    } else {
        Par::Seq
    };

    // E: the load vectors on the full DOFs.
    let mut rhs = Mat::<f64>::zeros(n, n_e);
    let mut col = 0;
    for l in &loads {
        let nb = l.band.len();
        for r in 0..l.rank {
            for (i, &row) in l.band.iter().enumerate() {
                rhs[(surface_dofs[row], col)] = l.vectors[r * nb + i];
            }
            col += 1;
        }
    }
    let mut n_solves = 0usize;
    let mut v = Mat::<f64>::zeros(n, 0);
    v.reserve(n, max_vectors);
    let mut kr = Mat::<f64>::zeros(0, 0);
    let mut cr = Mat::<f64>::zeros(0, 0);
    let mut block_sizes = Vec::new();
    let mut estimates = Vec::new();
    let mut previous: Option<Vec<Vec<f64>>> = None;
    let mut mb = Mat::<f64>::zeros(n, 0);
    let mut ortho_error = 0.0f64;
    for block in 0..opts.max_blocks {
        if cancel
            .as_ref()
            .is_some_and(|c| c.load(AtomicOrdering::Relaxed))
        {
            return Err(HbrError::Simulation {
                step: 0,
                time: 0.0,
                message: "the reduced road's build was cancelled".into(),
            });
        }
        // R = K⁻¹·(E or M·V_previous)
        let mut r = if block == 0 {
            std::mem::replace(&mut rhs, Mat::zeros(0, 0))
        } else {
            mb.clone()
        };
        factor.solve_many(r.as_mut())?;
        n_solves += r.ncols();
        // Orthogonalise against V (M-inner product), twice; then within the block.
        let mut mr = Mat::<f64>::zeros(n, 0);
        sparse_times(m, r.as_ref(), &mut mr);
        let pre: f64 = (0..r.ncols())
            .map(|j| (0..n).map(|i| r[(i, j)] * mr[(i, j)]).sum::<f64>())
            .fold(0.0, f64::max);
        for _ in 0..2 {
            if v.ncols() > 0 {
                let h = v.transpose() * mr.as_ref();
                faer::linalg::matmul::matmul(
                    r.as_mut(),
                    Accum::Add,
                    v.as_ref(),
                    h.as_ref(),
                    -1.0,
                    par,
                );
                sparse_times(m, r.as_ref(), &mut mr);
            }
        }
        let (b, mb1) = orthonormalise_block(r.as_ref(), mr.as_ref(), pre)?;
        drop((r, mr));
        if b.ncols() == 0 {
            break; // the Krylov space is invariant: the basis is exact for these loads
        }
        // Once more on the result (its Gram matrix is I up to round-off amplified by the first pass's
        // smallest kept directions): M-orthonormal to round-off.
        let (b, mb1) = orthonormalise_block(b.as_ref(), mb1.as_ref(), 1.0)?;
        ortho_error = ortho_error.max(gram_deviation(b.as_ref(), mb1.as_ref(), true));
        if let Some(&last) = block_sizes.last() {
            let prev = v.as_ref().subcols(v.ncols() - last, last);
            ortho_error = ortho_error.max(gram_deviation(prev, mb1.as_ref(), false));
        }
        mb = mb1;
        // Extend the reduced K and C by the new block.
        let mut kb = Mat::<f64>::zeros(n, 0);
        sparse_times(k, b.as_ref(), &mut kb);
        let mut cb = Mat::<f64>::zeros(n, 0);
        sparse_times(c, b.as_ref(), &mut cb);
        let old = v.ncols();
        let nb_new = old + b.ncols();
        v.resize_with(n, nb_new, |_, _| 0.0);
        v.as_mut().subcols_mut(old, b.ncols()).copy_from(b.as_ref());
        drop(b);
        let kcol = v.transpose() * kb.as_ref();
        let ccol = v.transpose() * cb.as_ref();
        drop((kb, cb));
        let grow = |a: &Mat<f64>, col: &Mat<f64>| {
            Mat::from_fn(nb_new, nb_new, |i, j| {
                if i < old && j < old {
                    a[(i, j)]
                } else if j >= old {
                    col[(i, j - old)]
                } else {
                    col[(j, i - old)]
                }
            })
        };
        kr = grow(&kr, &kcol);
        cr = grow(&cr, &ccol);
        block_sizes.push(nb_new - old);
        // The estimate: the moving-load probe on each path with this basis vs the previous one.
        let vs = Mat::from_fn(surface_dofs.len(), nb_new, |i, j| v[(surface_dofs[i], j)]);
        let reduced = modal(kr.as_ref(), cr.as_ref())?;
        let h = loads
            .iter()
            .zip(paths)
            .map(|(l, p)| {
                moving_load_deflection(
                    &reduced,
                    vs.as_ref(),
                    &l.band,
                    &local,
                    p,
                    opts.probe_speed,
                    opts.probe_dt,
                )
            })
            .collect::<Result<Vec<_>>>()?;
        if let Some(prev) = &previous {
            let eta = h
                .iter()
                .zip(prev)
                .map(|(a, b)| rel_rms_difference(a, b))
                .fold(0.0f64, f64::max);
            estimates.push(eta);
        }
        previous = Some(h);
        if let Some(pr) = &progress {
            pr.fetch_add(1, AtomicOrdering::Relaxed);
        }
        if estimates.last().is_some_and(|&e| e <= opts.tol) {
            break;
        }
    }
    drop(mb);

    // Diagonal form: Kr = Φ Λ Φᵀ; Ψ = V Φ on the surface rows.
    let (lam, phi) = eigen(kr.as_ref(), "the reduced K")?;
    let nb = lam.len();
    // With VᵀMV = I every Ritz value is at least the road's lowest ω² (> 0 for a supported road, the
    // recurrence's shift making up for a free one); one at round-off level of the largest means the
    // basis is not M-orthonormal or the road has a near-mechanism. Refuse rather than hide it.
    let lam_max = lam.last().copied().unwrap_or(0.0).max(f64::MIN_POSITIVE);
    let floor = 1e-10 * lam_max;
    if let Some(&bad) = lam
        .iter()
        .find(|&&l| l <= floor && !(opts.shift > 0.0 && l.abs() <= floor))
    {
        return Err(HbrError::Simulation {
            step: 0,
            time: 0.0,
            message: format!(
                "the reduced road's basis has a Ritz value omega^2 = {bad:.3e} (rad/s)^2, at most \
                 1e-10 of the largest ({lam_max:.3e}): a mode without stiffness (an unsupported body \
                 or an interface without stiffness) or a basis that lost M-orthogonality (measured \
                 |V^T M V - I| = {ortho_error:.1e})"
            ),
        });
    }
    let cphi = cr.as_ref() * phi.as_ref();
    let ct = phi.transpose() * cphi.as_ref();
    let dmax = (0..nb).map(|i| ct[(i, i)].abs()).fold(0.0f64, f64::max);
    let offd = (0..nb)
        .flat_map(|i| (0..nb).filter(move |&j| j != i).map(move |j| (i, j)))
        .map(|(i, j)| ct[(i, j)].abs())
        .fold(0.0f64, f64::max);
    // Rayleigh damping gives a diagonal up to round-off (~1e-9 of the diagonal after several blocks:
    // the eigenvectors of a reduced K with a wide spread of ω²); non-proportional damping couples the
    // coordinates at the 1e-2 level or more.
    let damping = if offd <= 1e-7 * dmax.max(f64::MIN_POSITIVE) {
        ReducedDamping::Diagonal((0..nb).map(|i| ct[(i, i)]).collect())
    } else {
        ReducedDamping::Dense((0..nb * nb).map(|e| ct[(e / nb, e % nb)]).collect())
    };
    let vs = Mat::from_fn(surface_dofs.len(), v.ncols(), |i, j| {
        v[(surface_dofs[i], j)]
    });
    let psi_m = vs.as_ref() * phi.as_ref();
    let ns = surface_dofs.len();
    let mut psi = Vec::with_capacity(ns * nb);
    for i in 0..ns {
        psi.extend((0..nb).map(|j| psi_m[(i, j)]));
    }
    // A free road's rigid-body modes (shifted recurrence): exactly zero, not round-off.
    let omega2: Vec<f64> = lam
        .iter()
        .map(|&l| if l.abs() <= floor { 0.0 } else { l })
        .collect();
    let mut basis = ReducedBasis {
        omega2,
        damping,
        surface: local,
        surface_dofs,
        psi,
        paths: paths.to_vec(),
        report: BuildReport::default(),
    };

    // Static check against the full model: a few footprints per path, solved with the full factor.
    let mut static_error = f64::NAN;
    if opts.shift == 0.0 {
        let picks: Vec<&Weights> = loads
            .iter()
            .flat_map(|l| {
                let ns = l.samples.len();
                (1..=4).map(move |q| &l.samples[q * ns / 5])
            })
            .collect();
        let mut f = Mat::<f64>::zeros(n, picks.len());
        for (j, w) in picks.iter().enumerate() {
            for &(row, wt) in w.iter() {
                f[(basis.surface_dofs[row], j)] += wt;
            }
        }
        factor.solve_many(f.as_mut())?;
        n_solves += picks.len();
        let mut phi_c = vec![0.0; nb];
        static_error = 0.0;
        for (j, w) in picks.iter().enumerate() {
            let full: f64 = w
                .iter()
                .map(|&(row, wt)| wt * f[(basis.surface_dofs[row], j)])
                .sum();
            basis.project(w, &mut phi_c);
            let red: f64 = phi_c
                .iter()
                .zip(&basis.omega2)
                .map(|(p, w2)| if *w2 > 0.0 { p * p / w2 } else { 0.0 })
                .sum();
            static_error = static_error.max((red - full).abs() / full.abs());
        }
    }
    basis.report = BuildReport {
        n_dof: n,
        n_basis: nb,
        block_sizes,
        estimate: estimates.last().copied().unwrap_or(f64::NAN),
        estimates,
        static_error,
        orthogonality_error: ortho_error,
        build_s: t_start.elapsed().as_secs_f64(),
        factor_s: factor.factor_seconds(),
        n_solves,
        nnz_l: factor.symbolic().nnz_l(),
        peak_bytes: symbolic.memory_bytes() + 8 * n * (nb + 4 * n_e),
    };
    Ok(basis)
}

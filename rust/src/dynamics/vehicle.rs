//! A vehicle as the core sees it: a linear subsystem M q̈ + C q̇ + K q = f with tyre contacts.
//!
//! q is the displacement from static equilibrium on a smooth rigid road (m, rad). Each contact is a
//! tyre spring k_t and damper c_t between one DOF (a wheel) and the road surface under it. The
//! vehicle's matrices are built in Python (hbr.vehicle); the tyre terms are added here, once.

use nalgebra::DMatrix;

use crate::dynamics::newmark::Newmark;
use crate::dynamics::road::Footprint;
use crate::error::{HbrError, Result};

/// One tyre contact of a vehicle.
#[derive(Debug, Clone, PartialEq)]
pub struct Contact {
    /// The DOF the tyre acts on (a wheel's vertical displacement).
    pub dof: usize,
    /// Tyre stiffness (N/m) and damping (N s/m).
    pub k: f64,
    pub c: f64,
    /// Position in the vehicle frame: ahead of the reference point (m) and to the left (m).
    pub x: f64,
    pub y: f64,
    /// Roughness track this contact runs on.
    pub track: usize,
    /// Static compressive force (N) in equilibrium under gravity.
    pub static_force: f64,
    /// Footprint on a flexible road (a point by default).
    pub footprint: Footprint,
}

/// Matrices (row-major, n × n) and contacts of one vehicle.
#[derive(Debug, Clone)]
pub struct VehicleModel {
    pub n: usize,
    pub m: Vec<f64>,
    pub c: Vec<f64>,
    pub k: Vec<f64>,
    pub contacts: Vec<Contact>,
}

/// A vehicle on its way: model, where its reference point is at t = 0 (m along the road), its lateral
/// offset (m), its speed (m/s; negative drives towards −x), and its initial state.
#[derive(Debug, Clone)]
pub struct VehicleRun {
    pub model: VehicleModel,
    pub x0: f64,
    pub y0: f64,
    pub speed: f64,
    pub q0: Vec<f64>,
    pub v0: Vec<f64>,
}

impl VehicleModel {
    pub fn validate(&self, name: &str) -> Result<()> {
        let n = self.n;
        for (label, a) in [("M", &self.m), ("C", &self.c), ("K", &self.k)] {
            if a.len() != n * n {
                return Err(HbrError::shape(
                    format!("{name}.{label}"),
                    format!("{n}x{n}"),
                    a.len().to_string(),
                ));
            }
            if a.iter().any(|v| !v.is_finite()) {
                return Err(HbrError::invalid(
                    format!("{name}.{label}"),
                    "contains NaN or inf",
                ));
            }
        }
        for (i, ct) in self.contacts.iter().enumerate() {
            if ct.dof >= n {
                return Err(HbrError::invalid(
                    format!("{name}.contacts[{i}].dof"),
                    format!("{} is not a DOF of a {n}-DOF vehicle", ct.dof),
                ));
            }
            if !(ct.k > 0.0 && ct.k.is_finite()) || !(ct.c >= 0.0 && ct.c.is_finite()) {
                return Err(HbrError::invalid(
                    format!("{name}.contacts[{i}]"),
                    format!(
                        "tyre stiffness must be > 0 and damping >= 0, got k = {}, c = {}",
                        ct.k, ct.c
                    ),
                ));
            }
            ct.footprint
                .validate(&format!("{name}.contacts[{i}].footprint"))?;
        }
        Ok(())
    }

    /// K and C with the tyre springs and dampers added on their DOFs.
    pub fn with_tyres(&self) -> (DMatrix<f64>, DMatrix<f64>) {
        let n = self.n;
        let mut k = DMatrix::from_row_slice(n, n, &self.k);
        let mut c = DMatrix::from_row_slice(n, n, &self.c);
        for ct in &self.contacts {
            k[(ct.dof, ct.dof)] += ct.k;
            c[(ct.dof, ct.dof)] += ct.c;
        }
        (k, c)
    }
}

/// Precomputed Newmark update of one vehicle:
/// q₁ = P·[q₀; q̇₀; q̈₀] + S·f, with f the road input forces k_t·u_g + c_t·u̇_g on the contacts.
/// P = K̂⁻¹[a0M + a1C, a2M + a4C, a3M + a5C] and S = K̂⁻¹E, K̂ = K + a0M + a1C (tyres included):
/// the effective matrix is factorised once and the whole step is two small dense products.
#[derive(Debug, Clone)]
pub struct VehicleStepper {
    pub n: usize,
    pub nc: usize,
    /// Leading dimension of `p` and `s`: n rounded up to a multiple of 4 (zero rows below n), so each
    /// column is whole SIMD lanes and the fixed-size kernels below apply.
    ld: usize,
    /// [P | S]: n × (3n + nc), column-major, padded to `ld` rows (P's 3n columns, then S's nc).
    ps: Vec<f64>,
    /// The step in equilibrium form [A | B | S₀ | S]: n × (2n + 2nc), column-major, padded to `ld`
    /// rows ([`equilibrium_step`](Self::equilibrium_step)).
    pe: Vec<f64>,
    /// Per-contact (DOF, k, c, static force).
    pub dof: Vec<usize>,
    pub k: Vec<f64>,
    pub c: Vec<f64>,
    pub p_static: Vec<f64>,
    /// nc × nc: contact-DOF rows of S (how the contacts' own DOFs respond to f).
    pub a_q: Vec<f64>,
    /// Mass matrix factor and the C, K with tyres (for the initial acceleration).
    m_chol: nalgebra::Cholesky<f64, nalgebra::Dyn>,
    c_t: DMatrix<f64>,
    k_t: DMatrix<f64>,
    pub consts: [f64; 8],
}

impl VehicleStepper {
    pub fn new(model: &VehicleModel, nm: &Newmark, name: &str) -> Result<Self> {
        model.validate(name)?;
        let n = model.n;
        let nc = model.contacts.len();
        let m = DMatrix::from_row_slice(n, n, &model.m);
        let (k_t, c_t) = model.with_tyres();
        let a = nm.constants();
        let m_chol = m.clone().cholesky().ok_or_else(|| {
            HbrError::invalid(
                format!("{name}.M"),
                "mass matrix is not symmetric positive definite",
            )
        })?;
        let k_hat = &k_t + &m * a[0] + &c_t * a[1];
        let k_hat_lu = k_hat.lu();
        let blocks = [
            &m * a[0] + &c_t * a[1],
            &m * a[2] + &c_t * a[4],
            &m * a[3] + &c_t * a[5],
        ];
        let mut rhs = DMatrix::<f64>::zeros(n, 3 * n);
        for (b, blk) in blocks.iter().enumerate() {
            rhs.view_mut((0, b * n), (n, n)).copy_from(blk);
        }
        let p_mat = k_hat_lu.solve(&rhs).ok_or_else(|| {
            HbrError::invalid(name.to_string(), "Newmark effective matrix is singular")
        })?;
        let mut e = DMatrix::<f64>::zeros(n, nc);
        for (j, ct) in model.contacts.iter().enumerate() {
            e[(ct.dof, j)] = 1.0;
        }
        let s_mat = k_hat_lu.solve(&e).expect("LU solved above");
        // The equilibrium form: M q̈₀ = E f₀ − C q̇₀ − K q₀ holds at the start of every step, so P's q̈
        // columns fold into the others: with H = a3M + a5C, A = K̂⁻¹[(a0M + a1C) − H M⁻¹K],
        // B = K̂⁻¹[(a2M + a4C) − H M⁻¹C] and S₀ = K̂⁻¹ H M⁻¹E (2n + 2nc columns instead of 3n + nc).
        let h = &blocks[2];
        let folded = [
            &blocks[0] - h * m_chol.solve(&k_t),
            &blocks[1] - h * m_chol.solve(&c_t),
            h * m_chol.solve(&e),
        ];
        let mut rhs_e = DMatrix::<f64>::zeros(n, 2 * n + nc);
        rhs_e.view_mut((0, 0), (n, n)).copy_from(&folded[0]);
        rhs_e.view_mut((0, n), (n, n)).copy_from(&folded[1]);
        rhs_e.view_mut((0, 2 * n), (n, nc)).copy_from(&folded[2]);
        let pe_mat = k_hat_lu.solve(&rhs_e).expect("LU solved above");
        let mut a_q = vec![0.0; nc * nc];
        for i in 0..nc {
            for j in 0..nc {
                a_q[i * nc + j] = s_mat[(model.contacts[i].dof, j)];
            }
        }
        let ld = n.div_ceil(4) * 4;
        let padded = |x: &DMatrix<f64>| -> Vec<f64> {
            let mut v = vec![0.0; ld * x.ncols()];
            for j in 0..x.ncols() {
                for i in 0..x.nrows() {
                    v[j * ld + i] = x[(i, j)];
                }
            }
            v
        };
        Ok(VehicleStepper {
            n,
            nc,
            ld,
            ps: [padded(&p_mat), padded(&s_mat)].concat(),
            pe: [padded(&pe_mat), padded(&s_mat)].concat(),
            dof: model.contacts.iter().map(|c| c.dof).collect(),
            k: model.contacts.iter().map(|c| c.k).collect(),
            c: model.contacts.iter().map(|c| c.c).collect(),
            p_static: model.contacts.iter().map(|c| c.static_force).collect(),
            a_q,
            m_chol,
            c_t,
            k_t,
            consts: a,
        })
    }

    /// q̈ from the equation of motion at a given state and road input f: M q̈ = E f − C q̇ − K q.
    pub fn acceleration(&self, q: &[f64], v: &[f64], f: &[f64]) -> Vec<f64> {
        let n = self.n;
        let qv = nalgebra::DVector::from_column_slice(q);
        let vv = nalgebra::DVector::from_column_slice(v);
        let mut r = -(&self.k_t * qv) - &self.c_t * vv;
        for (j, &d) in self.dof.iter().enumerate() {
            r[d] += f[j];
        }
        let a = self.m_chol.solve(&r);
        (0..n).map(|i| a[i]).collect()
    }

    /// Compressive force (N) of tyre `j`: P = P_s + k(u_g − z) + c(u̇_g − ż), written with the road
    /// input f = k·u_g + c·u̇_g on the tyre and its wheel DOF's displacement z = q[dof], velocity ż = v[dof].
    #[inline(always)]
    pub fn tyre_force(&self, j: usize, f: f64, q: &[f64], v: &[f64]) -> f64 {
        let dof = self.dof[j];
        self.p_static[j] + f - self.k[j] * q[dof] - self.c[j] * v[dof]
    }

    /// The step matrix [P | S] of [`step_displacement`](Self::step_displacement): column-major, its
    /// leading dimension (n rounded up to a multiple of 4, zero rows below n) and its values.
    pub fn step_matrix(&self) -> (usize, &[f64]) {
        (self.ld, &self.ps)
    }

    /// The step matrix in equilibrium form [A | B | S₀ | S] of [`equilibrium_step`](Self::equilibrium_step),
    /// laid out as [`step_matrix`](Self::step_matrix).
    pub fn equilibrium_step_matrix(&self) -> (usize, &[f64]) {
        (self.ld, &self.pe)
    }

    /// The whole step's displacement from a state in equilibrium (M q̈ = E f₀ − C q̇ − K q, as every
    /// step of a pass on a rigid road without loss of contact leaves it): q₁ = [A | B | S₀ | S]·
    /// [q; q̇; f₀; f₁], f₀ the road input the state is in equilibrium with, f₁ the step's (`x` has
    /// 2n + 2nc values; written to `out`). Equal to [`step_displacement`](Self::step_displacement) up to
    /// round-off, with 2n + 2nc columns instead of 3n + nc.
    #[inline]
    pub fn equilibrium_step(&self, x: &[f64], out: &mut [f64]) {
        out.fill(0.0);
        gemv_acc(self.ld, &self.pe, x, out);
    }

    /// Displacement part of the free step: q_free = P·[q; q̇; q̈] (written to `out`).
    #[inline]
    pub fn free_displacement(&self, state: &[f64], out: &mut [f64]) {
        out.fill(0.0);
        gemv_acc(self.ld, &self.ps[..self.ld * 3 * self.n], state, out);
    }

    /// Add S·f to q.
    #[inline]
    pub fn add_input(&self, f: &[f64], q: &mut [f64]) {
        gemv_acc(self.ld, &self.ps[self.ld * 3 * self.n..], f, q);
    }

    /// The whole step's displacement in one product: q₁ = [P | S]·[q; q̇; q̈; f] (`x` has 3n + nc
    /// values; written to `out`).
    #[inline]
    pub fn step_displacement(&self, x: &[f64], out: &mut [f64]) {
        out.fill(0.0);
        gemv_acc(self.ld, &self.ps, x, out);
    }
}

/// out += A·x for a column-major A with leading dimension `ld` (a multiple of 4, rows ≥ out.len()
/// zero-padded). Small vehicles dominate: fixed-size kernels for ld ≤ 64 unroll and vectorise; a
/// generic loop serves the rest. This product is the whole cost of a rigid-road step.
#[inline]
fn gemv_acc(ld: usize, a: &[f64], x: &[f64], out: &mut [f64]) {
    macro_rules! fixed {
        ($($n:literal)*) => {
            match ld {
                $($n => return gemv_fixed::<$n>(a, x, out),)*
                _ => {}
            }
        };
    }
    fixed!(4 8 12 16 20 24 28 32 36 40 44 48 52 56 60 64);
    let mut acc = vec![0.0; ld];
    for (col, &xj) in a.chunks_exact(ld).zip(x) {
        for (o, &aij) in acc.iter_mut().zip(col) {
            *o += aij * xj;
        }
    }
    for (o, v) in out.iter_mut().zip(&acc) {
        *o += v;
    }
}

#[inline]
fn gemv_fixed<const N: usize>(a: &[f64], x: &[f64], out: &mut [f64]) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU supports AVX2 (checked just above).
        return unsafe { gemv_fixed_avx2::<N>(a, x, out) };
    }
    gemv_fixed_body::<N>(a, x, out)
}

/// The same kernel compiled for AVX2 (4 doubles a lane instead of SSE2's 2). No FMA contraction:
/// separate multiply and add, so the result is bit-identical to the baseline path.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn gemv_fixed_avx2<const N: usize>(a: &[f64], x: &[f64], out: &mut [f64]) {
    gemv_fixed_body::<N>(a, x, out)
}

#[inline(always)]
fn gemv_fixed_body<const N: usize>(a: &[f64], x: &[f64], out: &mut [f64]) {
    let mut acc = [0.0f64; N];
    for (col, &xj) in a.chunks_exact(N).zip(x) {
        let col: &[f64; N] = col.try_into().expect("chunks_exact yields N values");
        for i in 0..N {
            acc[i] += col[i] * xj;
        }
    }
    for (o, v) in out.iter_mut().zip(&acc) {
        *o += v;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn simd_kernels_match_the_plain_product_bit_for_bit() {
        let (n, ld, cols) = (13, 16, 39);
        let mut a = vec![0.0; ld * cols];
        let mut next = crate::test_util::uniform(12345);
        for j in 0..cols {
            for i in 0..n {
                a[j * ld + i] = next();
            }
        }
        let x: Vec<f64> = (0..cols).map(|_| next()).collect();
        let mut fast = vec![0.0; n];
        gemv_acc(ld, &a, &x, &mut fast);
        let mut plain = vec![0.0; n];
        gemv_fixed_body::<16>(&a, &x, &mut plain);
        assert_eq!(fast, plain);
        for i in 0..n {
            let reference: f64 = (0..cols).map(|j| a[j * ld + i] * x[j]).sum();
            assert!((fast[i] - reference).abs() < 1e-12);
        }
    }

    /// From a state in equilibrium with f₀ (q̈₀ from the equation of motion), the equilibrium form
    /// [A | B | S₀ | S]·[q; q̇; f₀; f₁] is the general step [P | S]·[q; q̇; q̈; f₁] up to round-off, for
    /// both Newmark rules (with γ ≠ ½ the damping terms of H = a3M + a5C do not vanish).
    #[test]
    fn equilibrium_form_is_the_general_step() {
        let mut next = crate::test_util::uniform(5);
        let model = crate::test_util::quarter_car(150.0);
        for (beta, gamma) in [(0.25, 0.5), (0.3025, 0.6)] {
            let nm = Newmark::new(1e-3, beta, gamma).unwrap();
            let st = VehicleStepper::new(&model, &nm, "v").unwrap();
            let (n, nc) = (st.n, st.nc);
            for _ in 0..20 {
                let q: Vec<f64> = (0..n).map(|_| 1e-2 * next()).collect();
                let v: Vec<f64> = (0..n).map(|_| 0.1 * next()).collect();
                let (f0, f1): (Vec<f64>, Vec<f64>) =
                    (0..nc).map(|_| (500.0 * next(), 500.0 * next())).unzip();
                let acc = st.acceleration(&q, &v, &f0);
                let general: Vec<f64> = [&q[..], &v, &acc, &f1].concat();
                let folded: Vec<f64> = [&q[..], &v, &f0, &f1].concat();
                let (mut want, mut got) = (vec![0.0; n], vec![0.0; n]);
                st.step_displacement(&general, &mut want);
                st.equilibrium_step(&folded, &mut got);
                let scale = want.iter().fold(0.0f64, |m, w| m.max(w.abs()));
                for (g, w) in got.iter().zip(&want) {
                    assert!(
                        (g - w).abs() <= 1e-13 * scale,
                        "{g} vs {w} (β {beta}, γ {gamma})"
                    );
                }
            }
        }
    }
}

//! Newmark-β time-stepping coefficients.

use crate::error::{HbrError, Result};

/// Newmark-β with constant step `dt` (s). Average acceleration (β = 1/4, γ = 1/2) is the default:
/// unconditionally stable, second-order accurate, no numerical damping.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Newmark {
    pub dt: f64,
    pub beta: f64,
    pub gamma: f64,
}

impl Newmark {
    pub fn new(dt: f64, beta: f64, gamma: f64) -> Result<Self> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(HbrError::invalid(
                "dt",
                format!("must be a positive finite time step in s, got {dt}"),
            ));
        }
        if !(gamma.is_finite() && gamma >= 0.5) {
            return Err(HbrError::invalid(
                "gamma",
                format!("Newmark gamma must be >= 0.5 (0.5: no numerical damping), got {gamma}"),
            ));
        }
        let beta_min = 0.25 * (0.5 + gamma).powi(2);
        if !(beta.is_finite() && beta >= beta_min - 1e-15) {
            return Err(HbrError::invalid(
                "beta",
                format!(
                    "Newmark beta must be >= (gamma + 1/2)^2 / 4 = {beta_min} for unconditional stability, got {beta}"
                ),
            ));
        }
        Ok(Newmark { dt, beta, gamma })
    }

    pub fn average_acceleration(dt: f64) -> Result<Self> {
        Self::new(dt, 0.25, 0.5)
    }

    /// The classic integration constants a0..a7 (Bathe's notation):
    /// q̈₁ = a0 (q₁ − q₀) − a2 q̇₀ − a3 q̈₀,  q̇₁ = q̇₀ + a6 q̈₀ + a7 q̈₁.
    pub fn constants(&self) -> [f64; 8] {
        let (dt, b, g) = (self.dt, self.beta, self.gamma);
        let a0 = 1.0 / (b * dt * dt);
        let a1 = g / (b * dt);
        let a2 = 1.0 / (b * dt);
        let a3 = 1.0 / (2.0 * b) - 1.0;
        let a4 = g / b - 1.0;
        let a5 = dt / 2.0 * (g / b - 2.0);
        let a6 = dt * (1.0 - g);
        let a7 = g * dt;
        [a0, a1, a2, a3, a4, a5, a6, a7]
    }
}

/// Newmark's update of one DOF from its new displacement `q1` (constants `a` of
/// [`Newmark::constants`], state `q0`, `v0`, `acc0` of the step's start): returns (q̇₁, q̈₁), with
/// q̈₁ = a0 (q₁ − q₀) − a2 q̇₀ − a3 q̈₀ and q̇₁ = q̇₀ + a6 q̈₀ + a7 q̈₁. The one place the vehicles and the
/// roads advance their rates.
#[inline(always)]
pub fn advance(a: &[f64; 8], q1: f64, q0: f64, v0: f64, acc0: f64) -> (f64, f64) {
    let acc1 = a[0] * (q1 - q0) - a[2] * v0 - a[3] * acc0;
    (v0 + (a[6] * acc0 + a[7] * acc1), acc1)
}

/// The velocity q̇₁ that a trial displacement `q1` implies: q̇₁ = a1 (q₁ − q₀) − a4 q̇₀ − a5 q̈₀ (the same
/// q̇₁ as [`advance`], in the form the contact predictors use: affine in q₁ with slope a1).
#[inline(always)]
pub fn velocity(a: &[f64; 8], q1: f64, q0: f64, v0: f64, acc0: f64) -> f64 {
    a[1] * (q1 - q0) - a[4] * v0 - a[5] * acc0
}

/// The two history vectors of Newmark's effective load, per DOF: xm = a0 q + a2 q̇ + a3 q̈ (to be
/// multiplied by M) and xc = a1 q + a4 q̇ + a5 q̈ (by C); the free response is K̂⁻¹(M·xm + C·xc).
pub fn history_vectors(
    a: &[f64; 8],
    q: &[f64],
    v: &[f64],
    acc: &[f64],
    xm: &mut [f64],
    xc: &mut [f64],
) {
    for i in 0..q.len() {
        (xm[i], xc[i]) = history_terms(a, q[i], v[i], acc[i]);
    }
}

/// [`history_vectors`] of one DOF (state `q`, `v`, `acc`): (xm, xc).
#[inline(always)]
pub fn history_terms(a: &[f64; 8], q: f64, v: f64, acc: f64) -> (f64, f64) {
    (
        a[0] * q + a[2] * v + a[3] * acc,
        a[1] * q + a[4] * v + a[5] * acc,
    )
}

/// Put a state at rest: displacement `initial` (zero when None), velocity and acceleration zero.
pub fn at_rest(initial: Option<&[f64]>, q: &mut [f64], v: &mut [f64], acc: &mut [f64]) {
    match initial {
        Some(q0) => q.copy_from_slice(q0),
        None => q.fill(0.0),
    }
    v.fill(0.0);
    acc.fill(0.0);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rejects_bad_parameters() {
        assert!(Newmark::new(0.0, 0.25, 0.5).is_err());
        assert!(Newmark::new(f64::NAN, 0.25, 0.5).is_err());
        assert!(Newmark::new(1e-3, 0.25, 0.4).is_err());
        assert!(Newmark::new(1e-3, 0.1, 0.5).is_err());
        assert!(Newmark::new(1e-3, 0.3025, 0.6).is_ok());
    }

    /// `advance` and `velocity` agree (two forms of one q̇₁), and a constant acceleration is kept exactly
    /// by the average-acceleration rule (q₁ = q₀ + v₀ dt + a dt²/2).
    #[test]
    fn advance_and_velocity_are_one_update() {
        for (b, g) in [(0.25, 0.5), (0.3025, 0.6)] {
            let a = Newmark::new(1e-3, b, g).unwrap().constants();
            let (q0, v0, acc0, q1) = (0.01, -0.2, 3.0, 0.0099);
            let (v1, _) = advance(&a, q1, q0, v0, acc0);
            let v1b = velocity(&a, q1, q0, v0, acc0);
            assert!(
                (v1 - v1b).abs() < 1e-12 * v1.abs().max(1.0),
                "{v1} vs {v1b}"
            );
        }
        let dt = 1e-3;
        let a = Newmark::average_acceleration(dt).unwrap().constants();
        let (q0, v0, acc) = (0.01, -0.2, 3.0);
        let q1 = q0 + v0 * dt + acc * dt * dt / 2.0;
        let (v1, acc1) = advance(&a, q1, q0, v0, acc);
        assert!((acc1 - acc).abs() < 1e-6, "{acc1}");
        assert!((v1 - (v0 + acc * dt)).abs() < 1e-12, "{v1}");
    }

    #[test]
    fn constants_average_acceleration() {
        let n = Newmark::average_acceleration(0.01).unwrap();
        let a = n.constants();
        assert!((a[0] - 4.0e4).abs() < 1e-9);
        assert!((a[1] - 200.0).abs() < 1e-12);
        assert!((a[6] - 0.005).abs() < 1e-15 && (a[7] - 0.005).abs() < 1e-15);
    }
}

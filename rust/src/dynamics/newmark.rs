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
    let acc1 = acceleration(a, q1, q0, v0, acc0);
    (velocity_from(a, v0, acc0, acc1), acc1)
}

/// [`advance`]'s q̈₁ = a0 (q₁ − q₀) − a2 q̇₀ − a3 q̈₀.
#[inline(always)]
fn acceleration(a: &[f64; 8], q1: f64, q0: f64, v0: f64, acc0: f64) -> f64 {
    a[0] * (q1 - q0) - a[2] * v0 - a[3] * acc0
}

/// [`advance`]'s q̇₁ = q̇₀ + a6 q̈₀ + a7 q̈₁.
#[inline(always)]
fn velocity_from(a: &[f64; 8], v0: f64, acc0: f64, acc1: f64) -> f64 {
    v0 + (a[6] * acc0 + a[7] * acc1)
}

/// [`advance`] of L independent DOFs (the runs of a lockstep block) in place: (q, q̇, q̈) ← (q₁, q̇₁,
/// q̈₁), each the scalar's value bit for bit. One array operation at a time, so that it compiles to
/// SIMD across the DOFs.
#[inline(always)]
pub fn advance_lanes<const L: usize>(
    a: &[f64; 8],
    q1: &[f64; L],
    q: &mut [f64; L],
    v: &mut [f64; L],
    acc: &mut [f64; L],
) {
    let acc1: [f64; L] = std::array::from_fn(|w| acceleration(a, q1[w], q[w], v[w], acc[w]));
    let v1: [f64; L] = std::array::from_fn(|w| velocity_from(a, v[w], acc[w], acc1[w]));
    (*q, *v, *acc) = (*q1, v1, acc1);
}

/// [`advance`] of every DOF of `q` in place, (q, q̇, q̈) ← (q₁, q̇₁, q̈₁), each the scalar's value bit for
/// bit, also written to the history rows `rec` = (q, q̇, q̈): four DOFs at a time through
/// [`advance_lanes`] (SIMD; fixed-size copies, no library call per row), the rest one by one.
#[inline(always)]
pub fn advance_all(
    a: &[f64; 8],
    q1: &[f64],
    q: &mut [f64],
    v: &mut [f64],
    acc: &mut [f64],
    rec: (&mut [f64], &mut [f64], &mut [f64]),
) {
    fn quad(s: &mut [f64]) -> &mut [f64; 4] {
        s.try_into().expect("chunks of 4")
    }
    let n = q.len();
    let (q1, v, acc) = (&q1[..n], &mut v[..n], &mut acc[..n]);
    let (qo, vo, ao) = (&mut rec.0[..n], &mut rec.1[..n], &mut rec.2[..n]);
    let state = q
        .chunks_exact_mut(4)
        .zip(v.chunks_exact_mut(4))
        .zip(acc.chunks_exact_mut(4))
        .zip(q1.chunks_exact(4));
    let rows = qo
        .chunks_exact_mut(4)
        .zip(vo.chunks_exact_mut(4))
        .zip(ao.chunks_exact_mut(4));
    for ((((q, v), acc), q1), ((qo, vo), ao)) in state.zip(rows) {
        let (q, v, acc) = (quad(q), quad(v), quad(acc));
        advance_lanes(a, q1.try_into().expect("chunks of 4"), q, v, acc);
        // One copy each, from the registers (assigned as a tuple, the three went through the stack).
        *quad(qo) = *q;
        *quad(vo) = *v;
        *quad(ao) = *acc;
    }
    for i in n - n % 4..n {
        let (v1, a1) = advance(a, q1[i], q[i], v[i], acc[i]);
        (q[i], v[i], acc[i]) = (q1[i], v1, a1);
        (qo[i], vo[i], ao[i]) = (q1[i], v1, a1);
    }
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

    /// The SIMD forms (`advance_lanes` on 8 lanes, `advance_all` on 1–13 DOFs: whole quads and the
    /// rest) give `advance`'s values bit for bit, state and history rows alike.
    #[test]
    fn lane_and_slice_updates_equal_the_scalar_one_bit_for_bit() {
        let mut next = crate::test_util::uniform(11);
        let a = Newmark::new(1e-3, 0.3025, 0.6).unwrap().constants();
        for n in 1..=13usize {
            let vals = |next: &mut dyn FnMut() -> f64, scale: f64| -> Vec<f64> {
                (0..n).map(|_| scale * next()).collect()
            };
            let (q1, q, v, acc) = (
                vals(&mut next, 1e-2),
                vals(&mut next, 1e-2),
                vals(&mut next, 1.0),
                vals(&mut next, 50.0),
            );
            let want: Vec<(f64, f64)> = (0..n)
                .map(|i| advance(&a, q1[i], q[i], v[i], acc[i]))
                .collect();
            let (mut qs, mut vs, mut accs) = (q.clone(), v.clone(), acc.clone());
            let (mut qo, mut vo, mut ao) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
            advance_all(
                &a,
                &q1,
                &mut qs,
                &mut vs,
                &mut accs,
                (&mut qo, &mut vo, &mut ao),
            );
            for i in 0..n {
                let (v1, a1) = want[i];
                for (got, want) in [
                    (qs[i], q1[i]),
                    (vs[i], v1),
                    (accs[i], a1),
                    (qo[i], q1[i]),
                    (vo[i], v1),
                    (ao[i], a1),
                ] {
                    assert_eq!(got.to_bits(), want.to_bits(), "n = {n}, DOF {i}");
                }
            }
            if n == 8 {
                let arr = |s: &[f64]| -> [f64; 8] { s.try_into().unwrap() };
                let (mut ql, mut vl, mut al) = (arr(&q), arr(&v), arr(&acc));
                advance_lanes(&a, &arr(&q1), &mut ql, &mut vl, &mut al);
                for i in 0..8 {
                    assert_eq!(vl[i].to_bits(), want[i].0.to_bits());
                    assert_eq!(al[i].to_bits(), want[i].1.to_bits());
                    assert_eq!(ql[i].to_bits(), q1[i].to_bits());
                }
            }
        }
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

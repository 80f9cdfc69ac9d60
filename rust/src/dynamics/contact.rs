//! The contact forces of one step: the vehicles' Newmark steps and the road's affine answer solved
//! together — exactly (the monolithic step, with an active set for loss of contact) or by the paper's
//! stepwise iteration.

use crate::dynamics::road::RoadResponse;
use crate::dynamics::vehicle::VehicleStepper;

/// y = A·x for a row-major n × n matrix A.
fn mat_vec(n: usize, a: &[f64], x: &[f64], y: &mut [f64]) {
    for (i, yi) in y[..n].iter_mut().enumerate() {
        *yi = a[i * n..(i + 1) * n]
            .iter()
            .zip(x)
            .map(|(aij, xj)| aij * xj)
            .sum();
    }
}

/// Solve A·x = b in place (A row-major n × n, overwritten by its LU factors; b becomes x) by Gaussian
/// elimination with partial pivoting; Err when a pivot is exactly zero (A singular; a NaN propagates to
/// x, which the caller's finiteness check reports).
fn lu_solve(n: usize, a: &mut [f64], b: &mut [f64]) -> std::result::Result<(), String> {
    for k in 0..n {
        let p = (k..n)
            .max_by(|&i, &j| a[i * n + k].abs().total_cmp(&a[j * n + k].abs()))
            .unwrap_or(k);
        if a[p * n + k] == 0.0 {
            return Err("the contact system is singular".into());
        }
        if p != k {
            for j in 0..n {
                a.swap(k * n + j, p * n + j);
            }
            b.swap(k, p);
        }
        let pivot = a[k * n + k];
        for i in k + 1..n {
            let m = a[i * n + k] / pivot;
            if m != 0.0 {
                for j in k + 1..n {
                    a[i * n + j] -= m * a[k * n + j];
                }
                b[i] -= m * b[k];
            }
        }
    }
    for k in (0..n).rev() {
        let s: f64 = (k + 1..n).map(|j| a[k * n + j] * b[j]).sum();
        b[k] = (b[k] - s) / a[k * n + k];
    }
    Ok(())
}

/// y = c + A·x (`plus`) or y = c − A·x for a row-major n × n matrix A.
fn affine(n: usize, c: &[f64], plus: bool, a: &[f64], x: &[f64], y: &mut [f64]) {
    mat_vec(n, a, x, y);
    for (yi, ci) in y[..n].iter_mut().zip(c) {
        *yi = if plus { ci + *yi } else { ci - *yi };
    }
}

/// ‖new − old‖ / ‖new‖ (Euclidean; the denominator at least the smallest normal f64).
fn relative_change(new: &[f64], old: &[f64]) -> f64 {
    let norm = |x: &mut dyn Iterator<Item = f64>| x.map(|v| v * v).sum::<f64>().sqrt();
    norm(&mut new.iter().zip(old).map(|(a, b)| a - b))
        / norm(&mut new.iter().copied()).max(f64::MIN_POSITIVE)
}

/// The contact problem of one step (see road.rs for d = d0 + G·P, ḋ = v0 + H·P), in buffers sized
/// once per pass and refilled every step ([`ContactSystem::set`]): a step allocates nothing.
///
/// Per vehicle the compressive tyre forces are P = P0 + B·f, with B = I − diag(k + a1·c)·A_q and
/// P0 = P_s − k∘z_free − c∘ż_free, where f is the road input k∘u_g + c∘u̇_g on the wheel DOFs. On the road
/// f = f_known − (K·G + C·H)·P with f_known = k∘(r − d0) + c∘(ṙ − v0). A lifted tyre (loss of contact)
/// carries P = 0 instead, its f being whatever makes its force vanish. Matrices are row-major nt × nt.
pub(super) struct ContactSystem {
    nt: usize,
    p0: Vec<f64>,
    b: Vec<f64>,
    kg_ch: Vec<f64>,
    f_known: Vec<f64>,
    g: Vec<f64>,
    d0: Vec<f64>,
    /// The tyres' stiffness (N/m) and damping (N·s/m), per contact.
    k_t: Vec<f64>,
    c_t: Vec<f64>,
    // Work of the solves.
    kb: Vec<f64>,
    kp0: Vec<f64>,
    lhs: Vec<f64>,
    fv: Vec<f64>,
    pv: Vec<f64>,
    tmp: Vec<f64>,
    d: Vec<f64>,
    d_prev: Vec<f64>,
    lifted: Vec<bool>,
}

impl ContactSystem {
    /// Buffers for `nt` contacts.
    pub(super) fn new(nt: usize) -> Self {
        let v = || vec![0.0; nt];
        let m = || vec![0.0; nt * nt];
        ContactSystem {
            nt,
            p0: v(),
            b: m(),
            kg_ch: m(),
            f_known: v(),
            g: m(),
            d0: v(),
            k_t: v(),
            c_t: v(),
            kb: m(),
            kp0: v(),
            lhs: m(),
            fv: v(),
            pv: v(),
            tmp: v(),
            d: v(),
            d_prev: v(),
            lifted: vec![false; nt],
        }
    }

    /// This step's contact problem; `vehicles` gives each vehicle's stepper and the index of its first
    /// contact among all the pass's contacts.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn set<'a>(
        &mut self,
        vehicles: impl Iterator<Item = (&'a VehicleStepper, usize)>,
        resp: &RoadResponse,
        r: &[f64],
        rdot: &[f64],
        z_free: &[f64],
        zd_free: &[f64],
        a1: f64,
    ) {
        let nt = self.nt;
        self.b.fill(0.0);
        self.p0.fill(0.0);
        let (kd, cd) = (&mut self.k_t, &mut self.c_t);
        kd.fill(0.0);
        cd.fill(0.0);
        for (st, o) in vehicles {
            for i in 0..st.nc {
                kd[o + i] = st.k[i];
                cd[o + i] = st.c[i];
                self.p0[o + i] =
                    st.p_static[i] - st.k[i] * z_free[o + i] - st.c[i] * zd_free[o + i];
                for j in 0..st.nc {
                    self.b[(o + i) * nt + o + j] = f64::from(u8::from(i == j))
                        - (st.k[i] + a1 * st.c[i]) * st.a_q[i * st.nc + j];
                }
            }
        }
        self.g.copy_from_slice(&resp.g[..nt * nt]);
        for i in 0..nt {
            for j in 0..nt {
                self.kg_ch[i * nt + j] = kd[i] * resp.g[i * nt + j] + cd[i] * resp.h[i * nt + j];
            }
            self.f_known[i] = kd[i] * (r[i] - resp.d0[i]) + cd[i] * (rdot[i] - resp.v0[i]);
        }
        self.d0.copy_from_slice(&resp.d0[..nt]);
    }

    /// Exact solve with the tyres of `self.lifted` lifted: f into `self.fv`, P into `self.pv`
    /// (`self.kb` = (KG + CH)·B and `self.kp0` = (KG + CH)·P0 formed by the caller, once a step).
    fn solve_active(&mut self) -> std::result::Result<(), String> {
        let nt = self.nt;
        // Unknown f. Attached rows: f + (KG + CH)(P0 + B f) = f_known. Lifted rows: (P0 + B f)_i = 0.
        for i in 0..nt {
            let row = i * nt..(i + 1) * nt;
            if self.lifted[i] {
                self.lhs[row.clone()].copy_from_slice(&self.b[row]);
                self.fv[i] = -self.p0[i];
            } else {
                for j in 0..nt {
                    self.lhs[i * nt + j] = self.kb[i * nt + j] + f64::from(u8::from(i == j));
                }
                self.fv[i] = self.f_known[i] - self.kp0[i];
            }
        }
        lu_solve(nt, &mut self.lhs, &mut self.fv)?;
        affine(nt, &self.p0, true, &self.b, &self.fv, &mut self.pv);
        if self.fv.iter().chain(self.pv.iter()).any(|v| !v.is_finite()) {
            return Err("contact forces are not finite".into());
        }
        Ok(())
    }

    /// The monolithic step; with `contact_loss`, an active-set loop over lifted tyres. Returns 1.
    pub(super) fn solve(
        &mut self,
        contact_loss: bool,
        f: &mut [f64],
        p: &mut [f64],
    ) -> std::result::Result<usize, String> {
        let nt = self.nt;
        // (KG + CH)·B and (KG + CH)·P0: the same for every active set of the step.
        for i in 0..nt {
            for j in 0..nt {
                self.kb[i * nt + j] = (0..nt)
                    .map(|k| self.kg_ch[i * nt + k] * self.b[k * nt + j])
                    .sum();
            }
        }
        mat_vec(nt, &self.kg_ch, &self.p0, &mut self.kp0);
        self.lifted.fill(false);
        for _ in 0..=2 * nt + 1 {
            self.solve_active()?;
            if !contact_loss {
                f.copy_from_slice(&self.fv);
                p.copy_from_slice(&self.pv);
                return Ok(1);
            }
            // Force the tyre law would give on the road's input: attach where it compresses.
            for (t, pv) in self.tmp.iter_mut().zip(&self.pv) {
                *t = pv.max(0.0);
            }
            // The road's input under those forces (into d).
            affine(
                nt,
                &self.f_known,
                false,
                &self.kg_ch,
                &self.tmp,
                &mut self.d,
            );
            let mut changed = false;
            for i in 0..nt {
                let would = if self.lifted[i] {
                    self.pv[i] + (self.d[i] - self.fv[i])
                } else {
                    self.pv[i]
                };
                let lift = would < 0.0;
                changed |= lift != self.lifted[i];
                self.lifted[i] = lift;
            }
            if !changed {
                f.copy_from_slice(&self.fv);
                p.copy_from_slice(&self.pv);
                return Ok(1);
            }
        }
        Err("the loss-of-contact active set did not settle".into())
    }

    /// The paper's stepwise iteration: road displacement from the current forces, vehicle response to
    /// that displacement, new forces; until both relative changes are <= eps. Returns the iteration count.
    pub(super) fn iterate(
        &mut self,
        eps: f64,
        max_iter: usize,
        contact_loss: bool,
        f: &mut [f64],
        p: &mut [f64],
    ) -> std::result::Result<usize, String> {
        let nt = self.nt;
        // Start from the forces of the previous step: d_prev = d0 + G·P.
        self.pv.copy_from_slice(p);
        affine(nt, &self.d0, true, &self.g, &self.pv, &mut self.d_prev);
        for it in 1..=max_iter {
            // f = f_known − (KG + CH)·P, P_new = P0 + B·f (into tmp), d = d0 + G·P_new.
            affine(
                nt,
                &self.f_known,
                false,
                &self.kg_ch,
                &self.pv,
                &mut self.fv,
            );
            affine(nt, &self.p0, true, &self.b, &self.fv, &mut self.tmp);
            if contact_loss {
                for pn in self.tmp.iter_mut() {
                    *pn = pn.max(0.0);
                }
            }
            affine(nt, &self.d0, true, &self.g, &self.tmp, &mut self.d);
            let dp = relative_change(&self.tmp, &self.pv);
            let dd = relative_change(&self.d, &self.d_prev);
            if !(dp.is_finite() && dd.is_finite()) {
                return Err(format!(
                    "the coupling iteration produced non-finite values at iteration {it}"
                ));
            }
            std::mem::swap(&mut self.pv, &mut self.tmp);
            std::mem::swap(&mut self.d_prev, &mut self.d);
            if dp <= eps && dd <= eps {
                affine(
                    nt,
                    &self.f_known,
                    false,
                    &self.kg_ch,
                    &self.pv,
                    &mut self.fv,
                );
                f.copy_from_slice(&self.fv);
                p.copy_from_slice(&self.pv);
                return Ok(it);
            }
        }
        Err(format!(
            "the coupling iteration did not converge to eps = {eps:e} in {max_iter} iterations \
             (use coupling=\"monolithic\", a smaller dt, or a larger eps or max_iter)"
        ))
    }
}

#[cfg(test)]
mod tests {
    use crate::dynamics::newmark::Newmark;
    use crate::dynamics::pass::{simulate_pass, PassOptions};
    use crate::dynamics::profile::RoughnessProfile;
    use crate::dynamics::road::{ContactPlace, Road, RoadResponse, Step};
    use crate::error::Result;
    use crate::test_util::{
        quarter_car, rigid_pass, run_from_rest, sine_profile, QuarterCar, LIGHT_CAR,
    };

    /// The small LU against a product it must invert: x from A·x = b equals the x that made b, for
    /// a matrix that needs pivoting (a zero leading entry) and an ill-scaled one; a singular matrix is
    /// refused.
    #[test]
    fn lu_solve_inverts_and_refuses_a_singular_matrix() {
        for (n, scale) in [(1, 1.0), (4, 1.0), (7, 1e-9)] {
            let mut a: Vec<f64> = (0..n * n)
                .map(|e| {
                    let (i, j) = (e / n, e % n);
                    let dominant = if i == j { 2.0 * n as f64 } else { 0.0 };
                    scale * (((i * 7 + j * 3) as f64 * 0.37).sin() + dominant)
                })
                .collect();
            if n > 1 {
                a[0] = 0.0; // the first pivot must come from another row
            }
            let x: Vec<f64> = (0..n).map(|i| 1.0 - 0.3 * i as f64).collect();
            let mut b = vec![0.0; n];
            super::mat_vec(n, &a, &x, &mut b);
            let a0 = a.clone();
            super::lu_solve(n, &mut a, &mut b).unwrap();
            let mut back = vec![0.0; n];
            super::mat_vec(n, &a0, &b, &mut back);
            let mut want = vec![0.0; n];
            super::mat_vec(n, &a0, &x, &mut want);
            for i in 0..n {
                assert!(
                    (b[i] - x[i]).abs() < 1e-9,
                    "n = {n}: x[{i}] = {} not {}",
                    b[i],
                    x[i]
                );
                assert!((back[i] - want[i]).abs() <= 1e-13 * (1.0 + want[i].abs()));
            }
        }
        // Two equal rows.
        let mut a = vec![1.0, 2.0, 3.0, 1.0, 2.0, 3.0, 0.0, 1.0, 5.0];
        let mut b = vec![1.0, 1.0, 1.0];
        assert!(super::lu_solve(3, &mut a, &mut b)
            .unwrap_err()
            .contains("singular"));
    }

    /// A massless spring road, preloaded by the static loads (it deflects by (P − P_s)/k), under an
    /// undamped tyre is a softer tyre in series on a rigid road.
    struct SpringRoad {
        k: f64,
        statics: Vec<f64>,
    }
    impl Road for SpringRoad {
        fn is_rigid(&self) -> bool {
            false
        }
        fn start(&mut self, _: &[ContactPlace], statics: &[f64], _: &Newmark) -> Result<()> {
            self.statics = statics.to_vec();
            Ok(())
        }
        fn predict(
            &mut self,
            _: Step,
            places: &[ContactPlace],
            out: &mut RoadResponse,
        ) -> Result<()> {
            let n = places.len();
            for i in 0..n {
                out.d0[i] = -self.statics[i] / self.k;
            }
            out.v0.fill(0.0);
            out.h.fill(0.0);
            out.g.fill(0.0);
            for i in 0..n {
                out.g[i * n + i] = 1.0 / self.k;
            }
            Ok(())
        }
        fn commit(&mut self, _: &[ContactPlace], _: &[f64]) -> Result<()> {
            Ok(())
        }
    }

    #[test]
    fn flexible_contact_solve_matches_series_spring() {
        let (kt, kr) = (2.0e5, 3.0e5);
        let prof = sine_profile(0.01, 5.0, 300.0, 0.05);
        let nm = Newmark::average_acceleration(1e-3).unwrap();
        let opts = PassOptions {
            n_steps: 5000,
            ..Default::default()
        };
        let mk = |k: f64| {
            let mut m = quarter_car(0.0);
            m.contacts[0].k = k;
            run_from_rest(m, 10.0, 0.0, 15.0)
        };
        let flex = simulate_pass(
            &[mk(kt)],
            &mut SpringRoad {
                k: kr,
                statics: vec![],
            },
            &prof,
            &nm,
            &opts,
        )
        .unwrap();
        let series = rigid_pass(&mk(kt * kr / (kt + kr)), &prof, &nm, &opts).unwrap();
        let (a, b) = (flex.vehicles[0].q(), series.vehicles[0].q());
        let scale = b.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let err = a
            .iter()
            .zip(b)
            .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
        assert!(scale > 1e-3, "the test must excite the car");
        assert!(
            err < 1e-9 * scale.max(1.0),
            "flexible vs series: max error {err}, scale {scale}"
        );
        // The spring's deflection is the dynamic force over its stiffness; forces agree with the series tyre.
        let v = &flex.vehicles[0];
        let ps = v.contact_force()[0];
        for s in 1..v.contact_force().len() {
            assert!((v.road_deflection()[s] * kr - (v.contact_force()[s] - ps)).abs() < 1e-6 * ps);
            assert!(
                (v.contact_force()[s] - series.vehicles[0].contact_force()[s]).abs() < 1e-6 * ps
            );
        }
    }

    #[test]
    fn loss_of_contact_keeps_tyre_forces_non_negative_and_frees_the_wheel() {
        // A 6 cm drop at 20 m/s: the wheel leaves the road, flies, lands.
        let dx = 0.01;
        let z: Vec<f64> = (0..40_000)
            .map(|i| if (i as f64) * dx < 30.0 { 0.0 } else { -0.06 })
            .collect();
        let prof = RoughnessProfile::new(0.0, dx, vec![z]).unwrap();
        let nm = Newmark::average_acceleration(2.5e-4).unwrap();
        let run = run_from_rest(quarter_car(100.0), 5.0, 0.0, 20.0);
        let base = PassOptions {
            n_steps: 8000,
            ..Default::default()
        };
        let free = rigid_pass(&run, &prof, &nm, &base).unwrap();
        assert!(
            free.vehicles[0].contact_force().iter().any(|&p| p < 0.0),
            "without contact loss the tyre pulls"
        );
        let opts = PassOptions {
            contact_loss: true,
            ..base
        };
        let out = rigid_pass(&run, &prof, &nm, &opts).unwrap();
        let v = &out.vehicles[0];
        assert!(v.contact_force().iter().all(|&p| p >= 0.0));
        let lifted: Vec<usize> = (0..out.n_samples)
            .filter(|&s| v.contact_force()[s] == 0.0)
            .collect();
        assert!(
            lifted.len() > 20,
            "the wheel must fly for a while, lifted {} samples",
            lifted.len()
        );
        // In flight the wheel obeys its equation without the tyre: mu·a = ks(zs − zu) + cs(ż_s − ż_u) − P_s.
        let QuarterCar { mu, ks, cs, .. } = LIGHT_CAR;
        let ps = LIGHT_CAR.weight();
        for &s in lifted.iter().filter(|&&s| s > 0) {
            let (zs, zu) = (v.q()[2 * s], v.q()[2 * s + 1]);
            let (vs, vu) = (v.v()[2 * s], v.v()[2 * s + 1]);
            let res = mu * v.a()[2 * s + 1] - (ks * (zs - zu) + cs * (vs - vu) - ps);
            assert!(res.abs() < 1e-6 * ps, "sample {s}: residual {res}");
        }
    }
}

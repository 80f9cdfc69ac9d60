//! The contact forces of one step: the vehicles' Newmark steps and the road's affine answer solved
//! together — exactly (the monolithic step, with an active set for loss of contact) or by the paper's
//! stepwise iteration.

use nalgebra::{DMatrix, DVector};

use crate::dynamics::road::RoadResponse;
use crate::dynamics::vehicle::VehicleStepper;

/// The contact problem of one step (see road.rs for d = d0 + G·P, ḋ = v0 + H·P).
///
/// Per vehicle the compressive tyre forces are P = P0 + B·f, with B = I − diag(k + a1·c)·A_q and
/// P0 = P_s − k∘z_free − c∘ż_free, where f is the road input k∘u_g + c∘u̇_g on the wheel DOFs. On the road
/// f = f_known − (K·G + C·H)·P with f_known = k∘(r − d0) + c∘(ṙ − v0). A lifted tyre (loss of contact)
/// carries P = 0 instead, its f being whatever makes its force vanish.
pub(super) struct ContactSystem {
    nt: usize,
    p0: DVector<f64>,
    b: DMatrix<f64>,
    kg_ch: DMatrix<f64>,
    f_known: DVector<f64>,
    g: DMatrix<f64>,
    d0: DVector<f64>,
}

impl ContactSystem {
    /// The step's contact problem; `vehicles` gives each vehicle's stepper and the index of its first
    /// contact among all the pass's contacts.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn new<'a>(
        vehicles: impl Iterator<Item = (&'a VehicleStepper, usize)>,
        resp: &RoadResponse,
        r: &[f64],
        rdot: &[f64],
        z_free: &[f64],
        zd_free: &[f64],
        a1: f64,
    ) -> Self {
        let nt = r.len();
        let mut kd = vec![0.0; nt];
        let mut cd = vec![0.0; nt];
        let mut p0 = DVector::<f64>::zeros(nt);
        let mut b = DMatrix::<f64>::zeros(nt, nt);
        for (st, o) in vehicles {
            for i in 0..st.nc {
                kd[o + i] = st.k[i];
                cd[o + i] = st.c[i];
                p0[o + i] = st.p_static[i] - st.k[i] * z_free[o + i] - st.c[i] * zd_free[o + i];
                for j in 0..st.nc {
                    b[(o + i, o + j)] = f64::from(u8::from(i == j))
                        - (st.k[i] + a1 * st.c[i]) * st.a_q[i * st.nc + j];
                }
            }
        }
        let g = DMatrix::from_row_slice(nt, nt, &resp.g);
        let h = DMatrix::from_row_slice(nt, nt, &resp.h);
        let kg_ch = DMatrix::from_fn(nt, nt, |i, j| kd[i] * g[(i, j)] + cd[i] * h[(i, j)]);
        let f_known = DVector::from_fn(nt, |i, _| {
            kd[i] * (r[i] - resp.d0[i]) + cd[i] * (rdot[i] - resp.v0[i])
        });
        let d0 = DVector::from_column_slice(&resp.d0);
        ContactSystem {
            nt,
            p0,
            b,
            kg_ch,
            f_known,
            g,
            d0,
        }
    }

    /// Exact solve with the given tyres lifted; returns (f, P).
    fn solve_active(
        &self,
        lifted: &[bool],
    ) -> std::result::Result<(DVector<f64>, DVector<f64>), String> {
        let nt = self.nt;
        // Unknown f. Attached rows: f + (KG + CH)(P0 + B f) = f_known. Lifted rows: (P0 + B f)_i = 0.
        let kb = &self.kg_ch * &self.b;
        let kp0 = &self.kg_ch * &self.p0;
        let mut lhs = DMatrix::<f64>::zeros(nt, nt);
        let mut rhs = DVector::<f64>::zeros(nt);
        for i in 0..nt {
            if lifted[i] {
                lhs.set_row(i, &self.b.row(i));
                rhs[i] = -self.p0[i];
            } else {
                for j in 0..nt {
                    lhs[(i, j)] = kb[(i, j)] + f64::from(u8::from(i == j));
                }
                rhs[i] = self.f_known[i] - kp0[i];
            }
        }
        let f = lhs
            .lu()
            .solve(&rhs)
            .ok_or("the contact system is singular")?;
        let p = &self.p0 + &self.b * &f;
        if f.iter().chain(p.iter()).any(|v| !v.is_finite()) {
            return Err("contact forces are not finite".into());
        }
        Ok((f, p))
    }

    /// The monolithic step; with `contact_loss`, an active-set loop over lifted tyres. Returns 1.
    pub(super) fn solve(
        &self,
        contact_loss: bool,
        f: &mut [f64],
        p: &mut [f64],
    ) -> std::result::Result<usize, String> {
        let mut lifted = vec![false; self.nt];
        for _ in 0..=2 * self.nt + 1 {
            let (fv, pv) = self.solve_active(&lifted)?;
            if !contact_loss {
                f.copy_from_slice(fv.as_slice());
                p.copy_from_slice(pv.as_slice());
                return Ok(1);
            }
            // Force the tyre law would give on the road's input: attach where it compresses.
            let road_f = &self.f_known - &self.kg_ch * pv.map(|v| v.max(0.0));
            let mut changed = false;
            for i in 0..self.nt {
                let would = if lifted[i] {
                    pv[i] + (road_f[i] - fv[i])
                } else {
                    pv[i]
                };
                let lift = would < 0.0;
                changed |= lift != lifted[i];
                lifted[i] = lift;
            }
            if !changed {
                f.copy_from_slice(fv.as_slice());
                p.copy_from_slice(pv.as_slice());
                return Ok(1);
            }
        }
        Err("the loss-of-contact active set did not settle".into())
    }

    /// The paper's stepwise iteration: road displacement from the current forces, vehicle response to
    /// that displacement, new forces; until both relative changes are <= eps. Returns the iteration count.
    pub(super) fn iterate(
        &self,
        eps: f64,
        max_iter: usize,
        contact_loss: bool,
        f: &mut [f64],
        p: &mut [f64],
    ) -> std::result::Result<usize, String> {
        // Start from the forces of the previous step.
        let mut pv = DVector::from_column_slice(p);
        let mut d_prev = &self.d0 + &self.g * &pv;
        for it in 1..=max_iter {
            let fv = &self.f_known - &self.kg_ch * &pv;
            let mut p_new = &self.p0 + &self.b * &fv;
            if contact_loss {
                p_new.apply(|v| *v = v.max(0.0));
            }
            let d = &self.d0 + &self.g * &p_new;
            let dp = (&p_new - &pv).norm() / p_new.norm().max(f64::MIN_POSITIVE);
            let dd = (&d - &d_prev).norm() / d.norm().max(f64::MIN_POSITIVE);
            if !(dp.is_finite() && dd.is_finite()) {
                return Err(format!(
                    "the coupling iteration produced non-finite values at iteration {it}"
                ));
            }
            pv = p_new;
            d_prev = d;
            if dp <= eps && dd <= eps {
                let fv = &self.f_known - &self.kg_ch * &pv;
                f.copy_from_slice(fv.as_slice());
                p.copy_from_slice(pv.as_slice());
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

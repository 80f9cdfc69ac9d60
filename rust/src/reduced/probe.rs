//! The probe of the basis build's a-posteriori estimate (step 3, [`crate::reduced::basis`]): a unit
//! footprint load moving along a wheel path over the whole road, run on a reduced model, and the
//! relative r.m.s. difference of two such runs.

use std::collections::HashMap;

use faer::{Mat, MatRef};

use crate::error::{HbrError, Result};
use crate::fe::surface::{footprint_weights, Surface};
use crate::reduced::basis::WheelPath;
use crate::reduced::dense::eigen;

/// A reduced model (Kr, Cr) in M-orthonormal coordinates in its modal form: ω² (ascending), the
/// eigenvectors Φ of Kr, and the modal diagonal of Cr (non-proportional damping enters by it).
pub(super) struct Modal {
    lam: Vec<f64>,
    phi: Mat<f64>,
    c: Vec<f64>,
}

/// The modal form of (Kr, Cr), once per basis size for every path's probe.
pub(super) fn modal(kr: MatRef<'_, f64>, cr: MatRef<'_, f64>) -> Result<Modal> {
    let (lam, phi) = eigen(kr, "the reduced K")?;
    let cphi = cr * phi.as_ref();
    let c = (0..lam.len())
        .map(|k| (0..lam.len()).map(|i| phi[(i, k)] * cphi[(i, k)]).sum())
        .collect();
    Ok(Modal { lam, phi, c })
}

/// The probe of the a-posteriori estimate: the downward deflection (m) under a unit footprint load
/// (1 N) moving at `speed` along `path` over the whole road, Newmark average acceleration with step
/// `dt`, on the reduced model `modal` whose surface rows (before the modal transformation) are `vs`
/// (rows of basis-row index, n_s × n_b).
#[allow(clippy::too_many_arguments)]
pub(super) fn moving_load_deflection(
    modal: &Modal,
    vs: MatRef<'_, f64>,
    rows: &[usize],
    surface: &Surface,
    path: &WheelPath,
    speed: f64,
    dt: f64,
) -> Result<Vec<f64>> {
    let Modal { lam, phi, c } = modal;
    let nb = lam.len();
    // Ψ on the rows the path loads.
    let band = Mat::from_fn(rows.len(), vs.ncols(), |i, j| vs[(rows[i], j)]);
    let psi = band.as_ref() * phi.as_ref();
    let at: HashMap<usize, usize> = rows.iter().enumerate().map(|(i, &r)| (r, i)).collect();
    let nm = crate::dynamics::Newmark::average_acceleration(dt)?;
    let a = nm.constants();
    let inv: Vec<f64> = (0..nb)
        .map(|k| 1.0 / (lam[k] + a[0] + a[1] * c[k]))
        .collect();
    let (x0, x1) = (surface.xs[0], surface.xs[surface.xs.len() - 1]);
    let half = path.footprint.length / 2.0;
    let n_steps = ((x1 - x0 + 2.0 * half) / (speed * dt)).ceil() as usize;
    let (mut q, mut v, mut acc) = (vec![0.0; nb], vec![0.0; nb], vec![0.0; nb]);
    let mut p = vec![0.0; nb];
    let mut out = Vec::with_capacity(n_steps);
    for s in 1..=n_steps {
        let x = x0 - half + speed * dt * s as f64;
        let w = footprint_weights(surface, x, path.y, &path.footprint)
            .map_err(|m| HbrError::invalid("wheel path", m))?;
        p.fill(0.0);
        for &(row, wt) in &w {
            let i = at[&row];
            for k in 0..nb {
                p[k] += wt * psi[(i, k)];
            }
        }
        let mut d = 0.0;
        for k in 0..nb {
            let rhs = a[0] * q[k]
                + a[2] * v[k]
                + a[3] * acc[k]
                + c[k] * (a[1] * q[k] + a[4] * v[k] + a[5] * acc[k])
                - p[k];
            let q1 = rhs * inv[k];
            (v[k], acc[k]) = crate::dynamics::newmark::advance(&a, q1, q[k], v[k], acc[k]);
            q[k] = q1;
            d -= p[k] * q1;
        }
        out.push(d);
    }
    Ok(out)
}

/// ‖a − b‖ / ‖b‖ (r.m.s. over the samples).
pub(super) fn rel_rms_difference(a: &[f64], b: &[f64]) -> f64 {
    let num: f64 = a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum();
    let den: f64 = b.iter().map(|y| y * y).sum();
    (num / den.max(f64::MIN_POSITIVE)).sqrt()
}

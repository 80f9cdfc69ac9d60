//! Tests of the hexahedral elements: stiffness against BᵀDB, rigid modes, patch test, mass, shape
//! functions, Rayleigh fit.

use super::*;
use crate::test_util::voigt_strain;

fn distorted<const N: usize>() -> [[f64; 3]; N] {
    // A skewed, non-affine hexahedron (corners perturbed; hex20 mid-edge nodes at edge midpoints).
    let corners = [
        [0.0, 0.0, 0.0],
        [1.2, 0.1, -0.05],
        [1.1, 0.9, 0.1],
        [-0.1, 1.0, 0.0],
        [0.05, -0.1, 0.8],
        [1.0, 0.0, 1.1],
        [1.3, 1.2, 0.9],
        [0.0, 0.95, 1.0],
    ];
    let mut x = [[0.0; 3]; N];
    for a in 0..N {
        let (n, _) = shape::<8>(HEX20_NAT[a]);
        for (c, corner) in corners.iter().enumerate() {
            for i in 0..3 {
                x[a][i] += n[c] * corner[i];
            }
        }
    }
    x
}

/// The element's volume (m³): det J by a high-order rule (exact for these polynomial maps).
fn volume<const N: usize>(x: &[[f64; 3]; N]) -> f64 {
    gauss_3d(4)
        .into_iter()
        .map(|(p, w)| w * gradients::<N>(x, &shape::<N>(p).1).1)
        .sum()
}

fn mat() -> Material {
    Material {
        e: 1.0e9,
        nu: 0.3,
        rho: 2000.0,
        a0: 0.0,
        a1: 0.0,
    }
}

fn block_formula_equals_btdb<const N: usize, const D: usize>(order: usize) {
    let x = distorted::<N>();
    let rf = Reference::<N>::new(order);
    let k = stiffness::<N, D>(&x, &mat(), &rf).unwrap();
    let d = mat().d_matrix();
    let mut k2 = SMatrix::<f64, D, D>::zeros();
    for (p, w) in gauss_3d(order) {
        let b = b_matrix::<N, D>(&x, p);
        let (_, dn) = shape::<N>(p);
        let (_, det) = gradients::<N>(&x, &dn);
        k2 += b.transpose() * d * b * (w * det);
    }
    let err = (k - k2).norm() / k.norm();
    assert!(err < 1e-12, "block formula vs BtDB: {err}");
}

#[test]
fn stiffness_formula_equals_btdb() {
    block_formula_equals_btdb::<8, 24>(2);
    block_formula_equals_btdb::<20, 60>(3);
}

fn rigid_body_modes_free<const N: usize, const D: usize>(order: usize) {
    let x = distorted::<N>();
    let rf = Reference::<N>::new(order);
    let k = stiffness::<N, D>(&x, &mat(), &rf).unwrap();
    let scale = k.norm();
    // three translations and three infinitesimal rotations
    for m in 0..6 {
        let mut u = SVector::<f64, D>::zeros();
        for a in 0..N {
            let p = Vector3::new(x[a][0], x[a][1], x[a][2]);
            let v = if m < 3 {
                let mut t = Vector3::zeros();
                t[m] = 1.0;
                t
            } else {
                let mut w = Vector3::zeros();
                w[m - 3] = 1.0;
                w.cross(&p)
            };
            for i in 0..3 {
                u[3 * a + i] = v[i];
            }
        }
        let f = k * u;
        assert!(
            f.norm() / scale < 1e-12,
            "rigid mode {m} force {}",
            f.norm() / scale
        );
    }
}

fn constant_strain_on_distorted_element<const N: usize, const D: usize>(order: usize) {
    // Single-element patch test on a skewed element: a linear field gives its constant strain at
    // any point, and uᵀ K u equals εᵀ D ε V (twice the strain energy).
    let x = distorted::<N>();
    let a = [
        [1e-3, 2e-4, -3e-4],
        [5e-4, -2e-3, 1e-4],
        [-1e-4, 3e-4, 7e-4],
    ];
    let ue = SVector::<f64, D>::from_fn(|r, _| {
        let (n, i) = (r / 3, r % 3);
        (0..3).map(|j| a[i][j] * x[n][j]).sum::<f64>() + 1e-3
    });
    let eps = voigt_strain(&a);
    for p in [[0.3, -0.7, 0.1], [-1.0, 1.0, -1.0], [0.9, 0.2, -0.4]] {
        let (_, e, _) = recover::<N, D>(&x, &ue, &mat(), p);
        for c in 0..6 {
            assert!(
                (e[c] - eps[c]).abs() < 1e-14,
                "strain {c}: {} vs {}",
                e[c],
                eps[c]
            );
        }
    }
    let rf = Reference::<N>::new(order);
    let k = stiffness::<N, D>(&x, &mat(), &rf).unwrap();
    let energy = (ue.transpose() * k * ue)[0];
    let ev = SVector::<f64, 6>::from_row_slice(&eps);
    let vol = volume(&x);
    let want = (ev.transpose() * mat().d_matrix() * ev)[0] * vol;
    assert!((energy - want).abs() < 1e-10 * want, "{energy} vs {want}");
}

#[test]
fn patch_test_distorted_single_element() {
    constant_strain_on_distorted_element::<8, 24>(2);
    constant_strain_on_distorted_element::<20, 60>(3);
}

#[test]
fn rigid_body_modes_give_zero_force() {
    rigid_body_modes_free::<8, 24>(2);
    rigid_body_modes_free::<20, 60>(3);
}

fn mass_sums<const N: usize, const D: usize>(order: usize) {
    let x = distorted::<N>();
    let rf = Reference::<N>::new(order);
    let m = mass::<N, D>(&x, 2000.0, &rf);
    let vol = volume(&x);
    let total: f64 = m.iter().sum::<f64>() / 3.0;
    assert!(
        (total - 2000.0 * vol).abs() / (2000.0 * vol) < 1e-12,
        "{total} vs {}",
        2000.0 * vol
    );
}

#[test]
fn mass_sums_to_element_mass() {
    mass_sums::<8, 24>(2);
    mass_sums::<20, 60>(3);
}

#[test]
fn shape_functions_partition_of_unity_and_kronecker() {
    for a in 0..20 {
        let (n, d) = shape::<20>(HEX20_NAT[a]);
        for b in 0..20 {
            let want = if a == b { 1.0 } else { 0.0 };
            assert!((n[b] - want).abs() < 1e-14);
        }
        let sd: [f64; 3] = [0, 1, 2].map(|i| d.iter().map(|r| r[i]).sum());
        assert!(sd.iter().all(|v| v.abs() < 1e-14));
    }
    let (n8, _) = shape::<8>([0.3, -0.2, 0.7]);
    assert!((n8.iter().sum::<f64>() - 1.0).abs() < 1e-14);
}

#[test]
fn rayleigh_fit_hits_both_frequencies() {
    let (a0, a1) = rayleigh_coefficients(0.05, 4.0, 20.0);
    for f in [4.0, 20.0] {
        let w = 2.0 * std::f64::consts::PI * f;
        assert!((a0 / (2.0 * w) + a1 * w / 2.0 - 0.05).abs() < 1e-14);
    }
}

//! Tests of the road model: patch tests, rigid motion and total mass, interface bonding, dashpots,
//! memory refusal.

use super::*;
use crate::test_util::voigt_strain;
use faer::sparse::SparseColMat;

fn lines(a: f64, b: f64, n: usize) -> Vec<f64> {
    (0..=n).map(|i| a + (b - a) * i as f64 / n as f64).collect()
}

fn spec(kind: ElementKind, interfaces: Vec<(usize, f64)>) -> ModelSpec {
    let soft = Material {
        e: 40e6,
        nu: 0.4,
        rho: 1900.0,
        a0: 0.5,
        a1: 1e-3,
    };
    let stiff = Material {
        e: 1.2e9,
        nu: 0.25,
        rho: 2500.0,
        a0: 0.4,
        a1: 2e-3,
    };
    ModelSpec {
        kind,
        xs: vec![0.0, 0.7, 1.5, 2.0],
        ys: vec![0.0, 0.6, 1.2],
        zs: vec![-2.0, -1.2, -0.5, -0.3, 0.0],
        cell_layer: vec![0, 0, 1, 1],
        materials: vec![soft, stiff],
        interfaces,
        constraints: crate::fe::model::ROLLER_SIDES_FIXED_BASE,
        absorbing: [false; 6],
    }
}

fn dense(a: &SparseColMat<usize, f64>) -> Vec<Vec<f64>> {
    let n = a.nrows();
    let mut d = vec![vec![0.0; n]; n];
    let (sym, v) = a.parts();
    for c in 0..n {
        for p in sym.col_ptr()[c]..sym.col_ptr()[c + 1] {
            d[sym.row_idx()[p]][c] = v[p];
        }
    }
    d
}

/// Patch test: nodal values of a linear field u = A x + b give K u = 0 at every interior DOF and
/// the recovered strain equals sym(A) everywhere (no constraints, all nodes free).
fn patch_test(kind: ElementKind) {
    let mut s = spec(kind, vec![]);
    s.constraints = [[false; 3]; 6];
    s.materials[1] = s.materials[0];
    // spec()'s grid lines are unequally spaced: boxes of unequal sizes.
    let model = FeModel::new(s).unwrap();
    let k = model.stiffness().unwrap();
    let a = [
        [1e-3, 2e-4, -3e-4],
        [5e-4, -2e-3, 1e-4],
        [-1e-4, 3e-4, 7e-4],
    ];
    let b = [1e-3, -2e-3, 5e-4];
    let mut u = vec![0.0; model.n_free()];
    for (n, p) in model.node_xyz().iter().enumerate() {
        for i in 0..3 {
            u[model.dof_map()[n][i]] = b[i] + (0..3).map(|j| a[i][j] * p[j]).sum::<f64>();
        }
    }
    let d = dense(&k);
    let f: Vec<f64> = d
        .iter()
        .map(|row| row.iter().zip(&u).map(|(x, y)| x * y).sum())
        .collect();
    let scale = d.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs())) * 1e-3;
    let (x1, y1, z0, z1) = (2.0, 1.2, -2.0, 0.0);
    for (n, p) in model.node_xyz().iter().enumerate() {
        let boundary =
            p[0] == 0.0 || p[0] == x1 || p[1] == 0.0 || p[1] == y1 || p[2] == z0 || p[2] == z1;
        if !boundary {
            for i in 0..3 {
                assert!(
                    f[model.dof_map()[n][i]].abs() < 1e-10 * scale,
                    "interior force {}",
                    f[model.dof_map()[n][i]]
                );
            }
        }
    }
    // total force of the self-equilibrated boundary tractions is zero
    for i in 0..3 {
        let tot: f64 = model.dof_map().iter().map(|d| f[d[i]]).sum();
        assert!(tot.abs() < 1e-10 * scale);
    }
    let eps_exact = voigt_strain(&a);
    let pts = [[0.3, 0.2, -1.9], [1.7, 1.1, -0.1], [1.0, 0.6, -0.4]];
    for r in model.evaluate(&u, &pts, &[None, None, None]).unwrap() {
        for c in 0..6 {
            assert!(
                (r.strain[c] - eps_exact[c]).abs() < 1e-12,
                "strain {c}: {} vs {}",
                r.strain[c],
                eps_exact[c]
            );
        }
    }
}

#[test]
fn patch_test_hex8() {
    patch_test(ElementKind::Hex8);
}

#[test]
fn patch_test_hex20() {
    patch_test(ElementKind::Hex20);
}

#[test]
fn assembled_rigid_translation_free_and_mass_total() {
    for kind in [ElementKind::Hex8, ElementKind::Hex20] {
        let mut s = spec(kind, vec![(2, 3e8)]);
        s.constraints = [[false; 3]; 6];
        let model = FeModel::new(s.clone()).unwrap();
        let k = dense(&model.stiffness().unwrap());
        let m = dense(&model.mass().unwrap());
        for c in 0..3 {
            let mut u = vec![0.0; model.n_free()];
            for d in model.dof_map() {
                u[d[c]] = 1.0;
            }
            let f: f64 = k
                .iter()
                .map(|row| row.iter().zip(&u).map(|(x, y)| x * y).sum::<f64>().abs())
                .sum();
            let kmax = k.iter().flatten().fold(0.0f64, |a, v| a.max(v.abs()));
            assert!(f < 1e-12 * kmax, "translation {c} force {f}");
            // u^T M u = total mass
            let mu: f64 = m
                .iter()
                .zip(&u)
                .map(|(row, ui)| ui * row.iter().zip(&u).map(|(x, y)| x * y).sum::<f64>())
                .sum();
            let total = 2.0 * 1.2 * (1.5 * 1900.0 + 0.5 * 2500.0);
            assert!((mu - total).abs() / total < 1e-12, "{mu} vs {total}");
        }
        // symmetric
        let n = k.len();
        for i in 0..n {
            for j in 0..n {
                assert!((k[i][j] - k[j][i]).abs() <= 1e-9 * k[i][i].abs().max(1.0));
            }
        }
    }
}

#[test]
fn full_bond_equals_monolithic_as_ks_grows() {
    // With shared u_z and k_s → ∞ the split mesh tends to the monolithic one: compare the
    // surface deflection under a pressure patch.
    let solve = |m: &FeModel| -> f64 {
        let k = dense(&m.stiffness().unwrap());
        let f = m
            .pressure_load(&[Patch::Rect {
                x: 1.0,
                y: 0.6,
                hx: 0.3,
                hy: 0.3,
                q: 1e5,
            }])
            .unwrap();
        let u = gauss_solve(k, f);
        m.evaluate(&u, &[[1.0, 0.6, 0.0]], &[None]).unwrap()[0].u[2]
    };
    let mono = solve(&FeModel::new(spec(ElementKind::Hex8, vec![])).unwrap());
    let slip = solve(&FeModel::new(spec(ElementKind::Hex8, vec![(3, 0.0)])).unwrap());
    let stiff = solve(&FeModel::new(spec(ElementKind::Hex8, vec![(3, 1e16)])).unwrap());
    assert!(
        slip.abs() > mono.abs() * 1.001,
        "no bond deflects more: {slip} vs {mono}"
    );
    assert!(
        (stiff - mono).abs() < 1e-5 * mono.abs(),
        "k_s→∞ tends to full bond: {stiff} vs {mono}"
    );
}

fn gauss_solve(mut a: Vec<Vec<f64>>, mut b: Vec<f64>) -> Vec<f64> {
    let n = b.len();
    for c in 0..n {
        let p = (c..n)
            .max_by(|&i, &j| a[i][c].abs().total_cmp(&a[j][c].abs()))
            .unwrap();
        a.swap(c, p);
        b.swap(c, p);
        for r in c + 1..n {
            let f = a[r][c] / a[c][c];
            if f != 0.0 {
                for k in c..n {
                    a[r][k] -= f * a[c][k];
                }
                b[r] -= f * b[c];
            }
        }
    }
    let mut x = vec![0.0; n];
    for r in (0..n).rev() {
        let s: f64 = (r + 1..n).map(|k| a[r][k] * x[k]).sum();
        x[r] = (b[r] - s) / a[r][r];
    }
    x
}

#[test]
fn dashpot_total_equals_rho_vp_area() {
    let mut s = spec(ElementKind::Hex20, vec![]);
    s.constraints[4] = [false; 3];
    s.absorbing[4] = true;
    for m in s.materials.iter_mut() {
        m.a0 = 0.0;
        m.a1 = 0.0;
    }
    let model = FeModel::new(s.clone()).unwrap();
    let c = dense(&model.damping().unwrap());
    // uniform vertical velocity of the bottom nodes only: force = ρ Vp · area
    let mut v = vec![0.0; model.n_free()];
    for (n, p) in model.node_xyz().iter().enumerate() {
        if p[2] == -2.0 {
            v[model.dof_map()[n][2]] = 1.0;
        }
    }
    let f: f64 = c
        .iter()
        .zip(&v)
        .map(|(row, vi)| vi * row.iter().zip(&v).map(|(x, y)| x * y).sum::<f64>())
        .sum();
    let (vp, _) = s.materials[0].wave_speeds();
    let want = 1900.0 * vp * 2.0 * 1.2;
    assert!((f - want).abs() / want < 1e-12, "{f} vs {want}");
}

#[test]
fn refuses_model_too_large() {
    let mut s = spec(ElementKind::Hex20, vec![]);
    s.xs = lines(0.0, 100.0, 20000);
    s.ys = lines(0.0, 22.5, 4500);
    match FeModel::new(s) {
        Err(HbrError::Memory(msg)) => assert!(msg.contains("GB")),
        Err(e) => panic!("wrong error {e}"),
        Ok(_) => panic!("accepted a huge model"),
    }
}

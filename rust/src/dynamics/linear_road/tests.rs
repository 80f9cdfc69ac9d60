//! Tests of the linear road: snapshots, and the coupled step against the monolithic system.

use super::*;
use crate::dynamics::pass::{simulate_pass, PassOptions};
use crate::dynamics::profile::RoughnessProfile;
use crate::dynamics::road::{Footprint, RigidRoad};
use crate::dynamics::vehicle::{VehicleModel, VehicleRun};
use crate::test_util::{QuarterCar, LIGHT_CAR};
use faer::sparse::Triplet;

fn diag(n: usize, v: &[f64]) -> SparseColMat<usize, f64> {
    let t: Vec<_> = (0..n).map(|i| Triplet::new(i, i, v[i])).collect();
    SparseColMat::try_new_from_triplets(n, n, &t).unwrap()
}

/// [`LIGHT_CAR`] with tyre stiffness `kt` (N/m) and damping `ct` (N·s/m), no static tyre force.
fn quarter_car(kt: f64, ct: f64) -> VehicleModel {
    QuarterCar {
        kt,
        ct,
        ..LIGHT_CAR
    }
    .model(0.0, Footprint::POINT)
}

/// Snapshots every k-th step are the recorded history at those steps (all DOFs, or the DOFs
/// asked for), and bad requests are refused before the pass.
#[test]
fn snapshots_are_the_history_every_kth_step() {
    let nm = Newmark::average_acceleration(1e-3).unwrap();
    let surface =
        Surface::from_node_grid(vec![-1.0, 0.0, 50.0, 200.0], vec![-2.0, 2.0], &[Some(0); 8])
            .unwrap();
    let new_road = || {
        LinearRoad::new(
            diag(2, &[300.0, 100.0]),
            diag(2, &[2.0e3, 50.0]),
            diag(2, &[5.0e5, 1.0e5]),
            surface.clone(),
            &nm,
            &Ordering::Natural,
            SparseCholesky::sequential(),
            vec![0, 1],
        )
        .unwrap()
    };
    let prof = RoughnessProfile::new(
        -5.0,
        0.05,
        vec![(0..2000)
            .map(|i| 0.003 * ((i as f64) * 0.065).sin())
            .collect()],
    )
    .unwrap();
    let run = VehicleRun {
        model: quarter_car(2.0e5, 300.0),
        x0: 0.5,
        y0: 0.0,
        speed: 10.0,
        q0: vec![0.01, 0.0],
        v0: vec![0.0, 0.0],
    };
    let n_steps = 100;
    let opts = PassOptions {
        n_steps,
        ..Default::default()
    };
    for (every, dofs) in [(7, None), (1, Some(vec![1])), (100, Some(vec![1, 0]))] {
        let mut road = new_road();
        road.set_initial_displacement(vec![0.0, 1e-3]).unwrap();
        let snaps = Snapshots::new(every, dofs.clone(), 2, n_steps).unwrap();
        road.keep_snapshots(snaps).unwrap();
        simulate_pass(std::slice::from_ref(&run), &mut road, &prof, &nm, &opts).unwrap();
        let kept = dofs.unwrap_or(vec![0, 1]);
        let s = road.snapshots().unwrap();
        assert_eq!(s.width(), kept.len());
        assert_eq!(s.data().len(), (n_steps / every + 1) * kept.len());
        let hist = road.history();
        for (row, step) in (0..=n_steps).step_by(every).enumerate() {
            for (j, &d) in kept.iter().enumerate() {
                assert_eq!(s.data()[row * kept.len() + j], hist[step * 2 + d]);
            }
        }
        // DOF 1 carries no load: it oscillates from its initial offset (the snapshots are not
        // all zeros).
        assert!(hist.iter().skip(1).step_by(2).any(|&v| v != 1e-3));
    }
    assert!(Snapshots::new(0, None, 2, 10).is_err());
    assert!(Snapshots::new(1, Some(vec![2]), 2, 10).is_err());
    let HbrError::Memory(msg) = Snapshots::new(1, None, usize::MAX / 16, 10).err().unwrap() else {
        panic!("not a memory error")
    };
    assert!(msg.contains("the road snapshots"), "{msg}");
    let mut road = new_road();
    assert!(road
        .keep_snapshots(Snapshots::new(1, None, 3, 10).unwrap())
        .is_err());
}

/// A quarter car on a one-DOF road (every surface node is the same DOF: a mass on a spring and
/// damper) equals, step for step, a three-DOF vehicle on a rigid road whose third mass is the road.
#[test]
fn coupled_step_equals_the_extended_monolithic_system() {
    let (mr, kr, cr, kt, ct) = (300.0, 5.0e5, 2.0e3, 2.0e5, 300.0);
    let nm = Newmark::average_acceleration(1e-3).unwrap();
    let surface =
        Surface::from_node_grid(vec![-1.0, 0.0, 50.0, 200.0], vec![-2.0, 2.0], &[Some(0); 8])
            .unwrap();
    let mut road = LinearRoad::new(
        diag(1, &[mr]),
        diag(1, &[cr]),
        diag(1, &[kr]),
        surface,
        &nm,
        &Ordering::Natural,
        SparseCholesky::sequential(),
        vec![0],
    )
    .unwrap();
    let prof = RoughnessProfile::new(
        -5.0,
        0.05,
        vec![(0..5000)
            .map(|i| {
                0.003 * ((i as f64) * 0.05 * 1.3).sin() + 0.002 * ((i as f64) * 0.05 * 4.1).cos()
            })
            .collect()],
    )
    .unwrap();
    // The road starts at rest: start with zero tyre force (z_u = r, ż_u = ṙ) so both systems start
    // from the same consistent accelerations.
    let (r0, slope0) = prof.sample(0, 0.5).unwrap();
    let q0 = vec![0.01, r0];
    let v0 = vec![0.0, slope0 * 10.0];
    let run = VehicleRun {
        model: quarter_car(kt, ct),
        x0: 0.5,
        y0: 0.0,
        speed: 10.0,
        q0: q0.clone(),
        v0: v0.clone(),
    };
    let opts = PassOptions {
        n_steps: 3000,
        ..Default::default()
    };
    let flex = simulate_pass(std::slice::from_ref(&run), &mut road, &prof, &nm, &opts).unwrap();

    // The extended system [ms, mu, mr] with the road spring to ground on mr, written in the
    // coordinates (z_s, y = z_u − z_r, z_r) so that the tyre is a contact on one DOF (y) with input r.
    let QuarterCar { ms, mu, ks, cs, .. } = LIGHT_CAR;
    // T maps (z_s, y, z_r) to (z_s, z_u, z_r).
    let t = [[1.0, 0.0, 0.0], [0.0, 1.0, 1.0], [0.0, 0.0, 1.0]];
    let m_phys = [[ms, 0.0, 0.0], [0.0, mu, 0.0], [0.0, 0.0, mr]];
    let k_phys = [[ks, -ks, 0.0], [-ks, ks, 0.0], [0.0, 0.0, kr]];
    let c_phys = [[cs, -cs, 0.0], [-cs, cs, 0.0], [0.0, 0.0, cr]];
    let tr = |a: &[[f64; 3]; 3]| -> Vec<f64> {
        let mut out = vec![0.0; 9];
        for i in 0..3 {
            for j in 0..3 {
                out[i * 3 + j] = (0..3)
                    .map(|p| (0..3).map(|q| t[p][i] * a[p][q] * t[q][j]).sum::<f64>())
                    .sum();
            }
        }
        out
    };
    let ext = VehicleModel {
        n: 3,
        m: tr(&m_phys),
        c: tr(&c_phys),
        k: tr(&k_phys),
        ..quarter_car(kt, ct)
    };
    // Same initial physical state: road at rest, so y = z_u.
    let run_ext = VehicleRun {
        model: ext,
        x0: 0.5,
        y0: 0.0,
        speed: 10.0,
        q0: vec![q0[0], q0[1], 0.0],
        v0: vec![v0[0], v0[1], 0.0],
    };
    let rigid = simulate_pass(&[run_ext], &mut RigidRoad, &prof, &nm, &opts).unwrap();
    let (f, r) = (&flex.vehicles[0], &rigid.vehicles[0]);
    let hist = road.history();
    let mut err: f64 = 0.0;
    let mut scale: f64 = 0.0;
    for s in 0..flex.n_samples {
        let zr = r.q()[s * 3 + 2];
        let zu = r.q()[s * 3 + 1] + zr;
        err = err
            .max((f.q()[s * 2] - r.q()[s * 3]).abs())
            .max((f.q()[s * 2 + 1] - zu).abs())
            .max((hist[s] - zr).abs());
        // The road's deflection under the wheel is −z_r; forces agree too.
        err = err.max((f.road_deflection()[s] + zr).abs());
        scale = scale.max(zu.abs());
        assert!((f.contact_force()[s] - r.contact_force()[s]).abs() < 1e-6 * kt * scale.max(1e-6));
    }
    assert!(scale > 1e-3);
    assert!(
        err < 1e-12 * scale.max(1.0),
        "max difference {err} (scale {scale})"
    );
    // One free-response solve per step plus the single column: the cache works.
    assert_eq!(road.n_solves, 3000 + 1);

    // The paper's iteration converges to the exact step as eps -> 0.
    let mut last = f64::INFINITY;
    for eps in [1e-2, 1e-4, 1e-8] {
        let mut road_it = LinearRoad::new(
            diag(1, &[mr]),
            diag(1, &[cr]),
            diag(1, &[kr]),
            Surface::from_node_grid(vec![-1.0, 0.0, 50.0, 200.0], vec![-2.0, 2.0], &[Some(0); 8])
                .unwrap(),
            &nm,
            &Ordering::Natural,
            SparseCholesky::sequential(),
            vec![0],
        )
        .unwrap();
        let it_opts = PassOptions {
            coupling: crate::dynamics::pass::Coupling::Iterative { eps, max_iter: 100 },
            ..opts.clone()
        };
        let it = simulate_pass(
            std::slice::from_ref(&run),
            &mut road_it,
            &prof,
            &nm,
            &it_opts,
        )
        .unwrap();
        let e = it.vehicles[0]
            .q()
            .iter()
            .zip(f.q())
            .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
        assert!(
            e < last || e < 1e-14,
            "eps {eps}: error {e} did not fall below {last}"
        );
        assert!(it.iterations[1..].iter().all(|&n| (1..=100).contains(&n)));
        last = e;
    }
    assert!(
        last < 1e-9 * scale,
        "iteration at eps 1e-8 is {last} from the exact step"
    );
}

//! The reduced road against the full FE road (LinearRoad) it is built from.

use std::sync::Arc;

use crate::dynamics::profile::RoughnessProfile;
use crate::dynamics::road::Footprint;
use crate::dynamics::vehicle::VehicleRun;
use crate::dynamics::{simulate_pass, Coupling, PassOptions, PassOutput};
use crate::dynamics::{LinearRoad, Newmark, Road};
use crate::fe::{rayleigh_coefficients, ElementKind, FeModel, Material, ModelSpec};
use crate::reduced::{
    build_basis, BasisOptions, ReducedBasis, ReducedDamping, ReducedRoad, WheelPath,
};
use crate::sparse::{Ordering, SparseCholesky};
use crate::test_util::{run_from_rest, QuarterCar};

fn lines(a: f64, b: f64, n: usize) -> Vec<f64> {
    (0..=n).map(|i| a + (b - a) * i as f64 / n as f64).collect()
}

/// A 12 m × 3 m road: a stiff 0.3 m layer on 2.7 m of soft soil (the paper's contrast), bottom fixed,
/// sides normal-constrained. `per_layer_damping`: a different damping ratio in each layer (C is then
/// not proportional to M and K).
fn model(per_layer_damping: bool) -> FeModel {
    let (a0, a1) = rayleigh_coefficients(0.05, 4.0, 20.0);
    let (b0, b1) = rayleigh_coefficients(0.02, 4.0, 20.0);
    let soil = Material {
        e: 40e6,
        nu: 0.4,
        rho: 1900.0,
        a0,
        a1,
    };
    let top = Material {
        e: 1.2e9,
        nu: 0.25,
        rho: 2400.0,
        a0: if per_layer_damping { b0 } else { a0 },
        a1: if per_layer_damping { b1 } else { a1 },
    };
    FeModel::new(ModelSpec {
        kind: ElementKind::Hex8,
        xs: lines(0.0, 12.0, 24),
        ys: lines(0.0, 3.0, 6),
        zs: vec![-3.0, -2.0, -1.2, -0.6, -0.3, -0.15, 0.0],
        cell_layer: vec![0, 0, 0, 0, 1, 1],
        materials: vec![soil, top],
        interfaces: vec![],
        constraints: crate::fe::model::ROLLER_SIDES_FIXED_BASE,
        absorbing: [false; 6],
    })
    .unwrap()
}

const FOOTPRINT: Footprint = Footprint {
    length: 0.2,
    width: 0.25,
    count: 1,
    spacing: 0.0,
};

/// A quarter car (3.35 t on one tyre) on lateral position `y`.
fn quarter_car(y: f64, x0: f64, speed: f64) -> VehicleRun {
    let car = QuarterCar {
        ms: 3000.0,
        mu: 350.0,
        ks: 3.0e5,
        cs: 1.0e4,
        kt: 1.2e6,
        ct: 500.0,
    };
    run_from_rest(car.model(car.weight(), FOOTPRINT), x0, y, speed)
}

fn profile() -> RoughnessProfile {
    profile_scaled(1.0)
}

fn profile_scaled(amp: f64) -> RoughnessProfile {
    let dx = 0.02;
    let z = (0..2000)
        .map(|i| {
            let x = -8.0 + i as f64 * dx;
            let ramp = (x + 8.0).min(1.0);
            amp * ramp * (0.004 * (x * 2.1).sin() + 0.002 * (x * 7.3 + 0.5).sin())
        })
        .collect();
    RoughnessProfile::new(-8.0, dx, vec![z]).unwrap()
}

fn full_road(fe: &FeModel, nm: &Newmark) -> LinearRoad {
    let ordering = Ordering::nested_dissection(fe.node_xyz(), &fe.free_dof_node()).unwrap();
    LinearRoad::new(
        fe.mass().unwrap(),
        fe.damping().unwrap(),
        fe.stiffness().unwrap(),
        fe.surface(),
        nm,
        &ordering,
        SparseCholesky::parallel(),
        vec![],
    )
    .unwrap()
}

fn basis(fe: &FeModel, ys: &[f64], tol: f64) -> ReducedBasis {
    let ordering = Ordering::nested_dissection(fe.node_xyz(), &fe.free_dof_node()).unwrap();
    let paths: Vec<WheelPath> = ys
        .iter()
        .map(|&y| WheelPath {
            y,
            footprint: FOOTPRINT,
        })
        .collect();
    build_basis(
        &fe.mass().unwrap(),
        &fe.damping().unwrap(),
        &fe.stiffness().unwrap(),
        &fe.surface(),
        &paths,
        &ordering,
        &BasisOptions {
            tol,
            ..Default::default()
        },
        None,
        None,
    )
    .unwrap()
}

fn rel_rms(a: &[f64], b: &[f64]) -> f64 {
    let num: f64 = a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum();
    let den: f64 = b.iter().map(|y| y * y).sum();
    (num / den).sqrt()
}

fn run(
    road: &mut dyn Road,
    runs: &[VehicleRun],
    coupling: Coupling,
    loss: bool,
    steps: usize,
) -> PassOutput {
    run_on(road, runs, coupling, loss, steps, &profile())
}

fn run_on(
    road: &mut dyn Road,
    runs: &[VehicleRun],
    coupling: Coupling,
    loss: bool,
    steps: usize,
    prof: &RoughnessProfile,
) -> PassOutput {
    let nm = Newmark::average_acceleration(1e-3).unwrap();
    let opts = PassOptions {
        n_steps: steps,
        coupling,
        contact_loss: loss,
        ..Default::default()
    };
    simulate_pass(runs, road, prof, &nm, &opts).unwrap()
}

/// Two vehicles on two wheel paths cross the road from the rigid approach at 20 m/s: the reduced
/// road's deflection under each tyre and contact force follow the full road's.
#[test]
fn reduced_road_follows_the_full_road_under_moving_vehicles() {
    let fe = model(false);
    let nm = Newmark::average_acceleration(1e-3).unwrap();
    let b = basis(&fe, &[1.0, 2.0], 0.005);
    assert!(matches!(b.damping, ReducedDamping::Diagonal(_)));
    assert!(b.report.estimate <= 0.005, "{:?}", b.report);
    // The first block holds every static wheel-path response: exact against independent full solves.
    assert!(b.report.static_error < 1e-9, "{}", b.report.static_error);
    let n_b = b.n_basis();
    assert!(
        n_b < fe.n_free() / 5,
        "{n_b} vectors for {} DOFs",
        fe.n_free()
    );
    let runs = [quarter_car(1.0, -1.0, 20.0), quarter_car(2.0, -4.0, 20.0)];
    let steps = 800; // 16 m: on, across and off the road
    let full = run(
        &mut full_road(&fe, &nm),
        &runs,
        Coupling::Monolithic,
        false,
        steps,
    );
    let mut red_road = ReducedRoad::new(Arc::new(b), vec![]).unwrap();
    let red = run(&mut red_road, &runs, Coupling::Monolithic, false, steps);
    for v in 0..2 {
        let (f, r) = (&full.vehicles[v], &red.vehicles[v]);
        let ed = rel_rms(r.road_deflection(), f.road_deflection());
        let ef = rel_rms(r.contact_force(), f.contact_force());
        let ps = runs[v].model.contacts[0].static_force;
        let dyn_f: Vec<f64> = f.contact_force().iter().map(|x| x - ps).collect();
        let dyn_r: Vec<f64> = r.contact_force().iter().map(|x| x - ps).collect();
        let edyn = rel_rms(&dyn_r, &dyn_f);
        let peak = f.road_deflection().iter().fold(0.0f64, |m, x| m.max(*x));
        assert!(peak > 1e-4, "the road deflects {peak} m");
        assert!(ed < 0.01, "vehicle {v}: deflection error {ed}");
        assert!(
            ef < 0.005 && edyn < 0.02,
            "vehicle {v}: contact force error {ef} (dynamic part {edyn})"
        );
    }
}

/// The paper's iteration and loss of contact behave on the reduced road as on the full one.
#[test]
fn reduced_road_iterative_and_contact_loss_match_the_full_road() {
    let fe = model(false);
    let nm = Newmark::average_acceleration(1e-3).unwrap();
    let b = Arc::new(basis(&fe, &[1.5], 0.005));
    let runs = [quarter_car(1.5, 2.0, 15.0)];
    for (coupling, loss) in [
        (
            Coupling::Iterative {
                eps: 1e-6,
                max_iter: 100,
            },
            false,
        ),
        (Coupling::Monolithic, true),
    ] {
        // With loss of contact: roughness large enough to lift the tyre off.
        let prof = profile_scaled(if loss { 15.0 } else { 1.0 });
        let full = run_on(&mut full_road(&fe, &nm), &runs, coupling, loss, 500, &prof);
        let mut red_road = ReducedRoad::new(Arc::clone(&b), vec![]).unwrap();
        let red = run_on(&mut red_road, &runs, coupling, loss, 500, &prof);
        let (f, r) = (&full.vehicles[0], &red.vehicles[0]);
        let ef = rel_rms(r.contact_force(), f.contact_force());
        let ed = rel_rms(r.road_deflection(), f.road_deflection());
        assert!(
            ef < 0.005 && ed < 0.01,
            "{coupling:?}, loss {loss}: force {ef}, deflection {ed}"
        );
        if loss {
            let lost_f = f.contact_force().iter().filter(|&&p| p <= 0.0).count();
            let lost_r = r.contact_force().iter().filter(|&&p| p <= 0.0).count();
            assert!(lost_f > 10, "no contact loss in the check ({lost_f} steps)");
            // Each lift-off and touch-down may fall one step apart (the force crosses zero between steps).
            let events = f
                .contact_force()
                .windows(2)
                .filter(|w| (w[0] <= 0.0) != (w[1] <= 0.0))
                .count();
            let diff = (lost_f as i64 - lost_r as i64).unsigned_abs() as usize;
            assert!(
                diff <= events,
                "{lost_f} vs {lost_r} steps without contact ({events} events)"
            );
        }
    }
}

/// Non-proportional damping (another damping ratio in the top layer) keeps a dense reduced C, and the
/// reduced road still follows the full one.
#[test]
fn dense_damping_and_off_path_contacts() {
    let fe = model(true);
    let nm = Newmark::average_acceleration(1e-3).unwrap();
    let b = Arc::new(basis(&fe, &[1.5], 0.005));
    assert!(matches!(b.damping, ReducedDamping::Dense(_)));
    // Runs in lockstep need a per-coordinate damping: refused before any work, saying why.
    let err = crate::reduced::ReducedLanes::of_validated(Arc::clone(&b))
        .err()
        .expect("a dense damping is refused")
        .to_string();
    assert!(err.contains("diagonal reduced damping"), "{err}");
    let runs = [quarter_car(1.5, -1.0, 25.0)];
    let full = run(
        &mut full_road(&fe, &nm),
        &runs,
        Coupling::Monolithic,
        false,
        500,
    );
    let red = run(
        &mut ReducedRoad::new(Arc::clone(&b), vec![]).unwrap(),
        &runs,
        Coupling::Monolithic,
        false,
        500,
    );
    let ed = rel_rms(
        red.vehicles[0].road_deflection(),
        full.vehicles[0].road_deflection(),
    );
    assert!(ed < 0.01, "deflection error {ed}");
    // A contact off the basis's wheel paths is refused, naming the contact and the paths.
    let off = [quarter_car(1.2, -1.0, 25.0)];
    let nm_opts = PassOptions {
        n_steps: 10,
        ..Default::default()
    };
    let err = simulate_pass(
        &off,
        &mut ReducedRoad::new(b, vec![]).unwrap(),
        &profile(),
        &nm,
        &nm_opts,
    )
    .unwrap_err()
    .to_string();
    assert!(
        err.contains("not on a wheel path") && err.contains("y = 1.5000"),
        "{err}"
    );
}

/// The same basis with its diagonal reduced damping written as a dense matrix: the dense step
/// (K̂ factorised, K̂⁻¹φ formed per contact) on the very same road.
fn with_dense_damping(b: &ReducedBasis) -> ReducedBasis {
    let ReducedDamping::Diagonal(c) = &b.damping else {
        panic!("a Rayleigh-damped road has a diagonal reduced damping")
    };
    let nb = b.n_basis();
    let mut dense = vec![0.0; nb * nb];
    for (k, ck) in c.iter().enumerate() {
        dense[k * nb + k] = *ck;
    }
    ReducedBasis {
        damping: ReducedDamping::Dense(dense),
        ..b.clone()
    }
}

/// Five quarter cars one behind the other on the two wheel paths at 20 m/s: a group of four contacts
/// and one more.
fn five_tyres() -> [VehicleRun; 5] {
    [
        quarter_car(1.0, -1.0, 20.0),
        quarter_car(2.0, -2.5, 20.0),
        quarter_car(1.0, -4.0, 20.0),
        quarter_car(2.0, -5.5, 20.0),
        quarter_car(1.0, -7.0, 20.0),
    ]
}

/// The diagonal step's fused sweeps (K̂⁻¹ applied inside them, four contacts a sweep, pairs across
/// groups one by one) against the dense step on the same basis (the damping written as a dense
/// matrix: K̂ factorised, K̂⁻¹φ formed per contact): five tyres (a group of four and one), with and
/// without loss of contact, agree to round-off.
#[test]
fn diagonal_sweeps_equal_the_dense_step() {
    let fe = model(false);
    let b = basis(&fe, &[1.0, 2.0], 0.005);
    let b_dense = with_dense_damping(&b);
    let (b, b_dense) = (Arc::new(b), Arc::new(b_dense));
    let runs = five_tyres();
    for (amp, loss) in [(1.0, false), (15.0, true)] {
        let prof = profile_scaled(amp);
        let diag = run_on(
            &mut ReducedRoad::new(Arc::clone(&b), vec![3, 40]).unwrap(),
            &runs,
            Coupling::Monolithic,
            loss,
            900,
            &prof,
        );
        let full = run_on(
            &mut ReducedRoad::new(Arc::clone(&b_dense), vec![3, 40]).unwrap(),
            &runs,
            Coupling::Monolithic,
            loss,
            900,
            &prof,
        );
        let mut lifted = 0;
        for (d, f) in diag.vehicles.iter().zip(&full.vehicles) {
            let ed = rel_rms(d.road_deflection(), f.road_deflection());
            let ef = rel_rms(d.contact_force(), f.contact_force());
            assert!(
                ed < 1e-10 && ef < 1e-12,
                "loss {loss}: deflection {ed}, force {ef}"
            );
            lifted += d.contact_force().iter().filter(|&&p| p == 0.0).count();
        }
        assert_eq!(
            loss,
            lifted > 0,
            "loss {loss}: {lifted} steps without contact"
        );
    }
}

/// The build refuses bad settings and a memory budget it cannot meet, before allocating.
#[test]
fn build_refuses_bad_input() {
    let fe = model(false);
    let ordering = Ordering::Amd;
    // Three paths: 75 vectors per block, so the blocks' Gram matrices take the eigen-solver's
    // divide-and-conquer branch (n >= 64), where the scale mattered.
    let paths = [0.75, 1.5, 2.25].map(|y| WheelPath {
        y,
        footprint: FOOTPRINT,
    });
    let (m, c, k, s) = (
        fe.mass().unwrap(),
        fe.damping().unwrap(),
        fe.stiffness().unwrap(),
        fe.surface(),
    );
    let bad = BasisOptions {
        tol: 0.0,
        ..Default::default()
    };
    let e = build_basis(&m, &c, &k, &s, &paths, &ordering, &bad, None, None).unwrap_err();
    assert!(e.to_string().contains("reduced_tol"), "{e}");
    let small = BasisOptions {
        memory_limit: Some(15_000_000),
        ..Default::default()
    };
    let e = build_basis(&m, &c, &k, &s, &paths, &ordering, &small, None, None).unwrap_err();
    assert!(
        e.to_string().contains("reduced road's build") && e.to_string().contains("are available"),
        "{e}"
    );
    let off = [WheelPath {
        y: 2.95,
        footprint: FOOTPRINT,
    }];
    let e = build_basis(
        &m,
        &c,
        &k,
        &s,
        &off,
        &ordering,
        &BasisOptions::default(),
        None,
        None,
    )
    .unwrap_err();
    assert!(e.to_string().contains("outside the road's width"), "{e}");
}

/// The dense symmetric eigen-decomposition the build uses (block orthonormalisation, the diagonal
/// form, the probe) is accurate relative to the matrix, whatever its scale: a Krylov block's M-Gram
/// matrix is ~1e-11 on the `default` mesh. Oracle: a matrix QΛQᵀ with known Λ (two clusters, 1e-9 and
/// 1e-3 relative, as near-dependent and independent load responses give) at scales 1e-14..1e6.
#[test]
fn eigen_is_accurate_at_any_scale() {
    use faer::Mat;
    let n = 204;
    let mut seed = 12345u64;
    let mut rnd = || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((seed >> 11) as f64) / ((1u64 << 53) as f64) - 0.5
    };
    let q = Mat::from_fn(n, n, |_, _| rnd()).qr().compute_Q();
    let truth: Vec<f64> = (0..n)
        .map(|i| match i < n / 2 {
            true => 1e-9 * (1 + i) as f64,
            false => 1e-3 * (1 + i - n / 2) as f64,
        })
        .collect();
    let top = truth[n - 1];
    for scale in [1e6, 1.0, 1e-6, 1e-11, 1e-14] {
        let a = Mat::from_fn(n, n, |i, j| {
            scale
                * (0..n)
                    .map(|k| q[(i, k)] * truth[k] * q[(j, k)])
                    .sum::<f64>()
        });
        let (d, u) = crate::reduced::dense::eigen(a.as_ref(), "test").unwrap();
        // Eigenvalues (ascending) and the diagonalisation UᵀAU, relative to the largest eigenvalue.
        let value_error = d
            .iter()
            .zip(&truth)
            .map(|(x, t)| (x - scale * t).abs())
            .fold(0.0f64, f64::max)
            / (scale * top);
        let r = u.transpose() * &a * &u;
        let off_diagonal = (0..n)
            .flat_map(|i| (0..n).map(move |j| (i, j)))
            .filter(|&(i, j)| i != j)
            .map(|(i, j)| r[(i, j)].abs())
            .fold(0.0f64, f64::max)
            / (scale * top);
        assert!(
            value_error < 1e-13 && off_diagonal < 1e-13,
            "scale {scale:e}: eigenvalue error {value_error:.2e}, off-diagonal {off_diagonal:.2e}"
        );
    }
}

/// Multiplying K by s leaves the Krylov space (K⁻¹E, K⁻¹M·V, ...) unchanged and multiplies every Ritz
/// value by s exactly: the basis must stay M-orthonormal and give s·ω² when its Gram matrices are 1e-12
/// times smaller (a stiff road; the `default` mesh's blocks are that small). Before the eigen-solver
/// was given scaled matrices, the stiff build lost M-orthogonality (spurious ω² near zero).
#[test]
fn ritz_values_scale_with_the_stiffness() {
    let fe = model(false);
    let ordering = Ordering::nested_dissection(fe.node_xyz(), &fe.free_dof_node()).unwrap();
    let (m, c, k) = (
        fe.mass().unwrap(),
        fe.damping().unwrap(),
        fe.stiffness().unwrap(),
    );
    let s = 1e6;
    let k_stiff = crate::sparse::linear_combination(&[(&k, s)], "s K").unwrap();
    // Three paths: 75 vectors per block, so the blocks' Gram matrices take the eigen-solver's
    // divide-and-conquer branch (n >= 64), where the scale mattered.
    let paths = [0.75, 1.5, 2.25].map(|y| WheelPath {
        y,
        footprint: FOOTPRINT,
    });
    // A fixed number of blocks (the estimate, a dynamic quantity, differs between the two roads).
    let opts = BasisOptions {
        tol: 1e-6,
        max_blocks: 4,
        ..Default::default()
    };
    let build = |k| {
        build_basis(
            &m,
            &c,
            k,
            &fe.surface(),
            &paths,
            &ordering,
            &opts,
            None,
            None,
        )
        .unwrap()
    };
    let (soft, stiff) = (build(&k), build(&k_stiff));
    for b in [&soft, &stiff] {
        assert!(
            b.report.orthogonality_error < 1e-11,
            "|VtMV - I| = {:.2e}",
            b.report.orthogonality_error
        );
        assert!(b.report.static_error < 1e-9, "{}", b.report.static_error);
    }
    assert_eq!(soft.n_basis(), stiff.n_basis());
    let worst = soft
        .omega2
        .iter()
        .zip(&stiff.omega2)
        .map(|(a, b)| (b / (s * a) - 1.0).abs())
        .fold(0.0f64, f64::max);
    assert!(
        worst < 1e-8,
        "Ritz values: stiff / (s soft) - 1 up to {worst:.2e}"
    );
}

/// `count` quarter cars of `quarter_car` in one vehicle (block-diagonal matrices), 1.5 m apart,
/// alternately on the wheel paths y = 1 m and y = 2 m: a vehicle with more contacts than one group of
/// four.
fn train(count: usize) -> crate::dynamics::VehicleModel {
    let one = quarter_car(0.0, 0.0, 1.0).model;
    let n = 2 * count;
    let mut m = crate::dynamics::VehicleModel {
        n,
        m: vec![0.0; n * n],
        c: vec![0.0; n * n],
        k: vec![0.0; n * n],
        contacts: Vec::new(),
    };
    for car in 0..count {
        for i in 0..2 {
            for j in 0..2 {
                let (big, small) = ((2 * car + i) * n + 2 * car + j, i * 2 + j);
                m.m[big] = one.m[small];
                m.c[big] = one.c[small];
                m.k[big] = one.k[small];
            }
        }
        let mut ct = one.contacts[0].clone();
        ct.dof = 2 * car + 1;
        ct.x = -1.5 * car as f64;
        ct.y = if car % 2 == 0 { 1.0 } else { 2.0 };
        m.contacts.push(ct);
    }
    m
}

/// A profile like `profile_scaled(amp)` with its waves shifted by `phase` (rad), `len` samples long.
fn profile_phased(amp: f64, phase: f64, len: usize) -> RoughnessProfile {
    let dx = 0.02;
    let z = (0..len)
        .map(|i| {
            let x = -8.0 + i as f64 * dx;
            let ramp = (x + 8.0).min(1.0);
            amp * ramp * (0.004 * (x * 2.1 + phase).sin() + 0.002 * (x * 7.3 + 0.5 - phase).sin())
        })
        .collect();
    RoughnessProfile::new(-8.0, dx, vec![z]).unwrap()
}

/// One run a profile of `model` from rest at x0 = 0.5 m, 20 m/s, on the wheel path y = 0.
fn runs_from_rest<'a>(
    model: &crate::dynamics::VehicleModel,
    profs: &'a [RoughnessProfile],
    n_steps: usize,
) -> Vec<crate::dynamics::BatchRun<'a>> {
    profs
        .iter()
        .map(|p| crate::dynamics::BatchRun {
            x0: 0.5,
            y0: 0.0,
            speed: 20.0,
            q0: vec![0.0; model.n],
            v0: vec![0.0; model.n],
            profile: p,
            n_steps,
        })
        .collect()
}

/// Runs in lockstep on copies of the reduced road (`ReducedLanes`, eight lanes a block) against each
/// run's own single pass on `ReducedRoad`: ten runs (a full block and one with six idle lanes), a
/// vehicle of one contact and one of five (two groups of four), monolithic, with loss of contact and
/// iterative: every history equal to round-off (the lanes sum the road's dot products in another
/// order); threads change no bit; a run that leaves its profile fails alone, as its single pass does.
#[test]
fn lockstep_lanes_equal_single_passes() {
    use crate::dynamics::{simulate_lockstep, BatchRun, LockstepOptions};
    use crate::reduced::ReducedLanes;
    let fe = model(false);
    let nm = Newmark::average_acceleration(1e-3).unwrap();
    let b = Arc::new(basis(&fe, &[1.0, 2.0], 0.005));
    let steps = 600;
    for (cars, coupling, loss) in [
        (1, Coupling::Monolithic, false),
        (5, Coupling::Monolithic, false),
        (5, Coupling::Monolithic, true),
        (
            5,
            // The scenario default's loose tolerance: the iteration stops early, so any difference
            // in where it starts (or how it goes) shows in the forces.
            Coupling::Iterative {
                eps: 0.01,
                max_iter: 50,
            },
            false,
        ),
    ] {
        let model = train(cars);
        let amp = if loss { 15.0 } else { 1.0 };
        // Run 2's profile ends before the pass does.
        let profs: Vec<RoughnessProfile> = (0..10)
            .map(|i| {
                profile_phased(
                    amp * (0.6 + 0.15 * i as f64),
                    0.7 * i as f64,
                    if i == 2 { 900 } else { 2000 },
                )
            })
            .collect();
        let runs = runs_from_rest(&model, &profs, steps);
        let opts = |threads| LockstepOptions {
            coupling,
            contact_loss: loss,
            threads,
            ..Default::default()
        };
        let lanes = || ReducedLanes::of_validated(Arc::clone(&b));
        let lock = simulate_lockstep(&model, &runs, lanes, &nm, &opts(1)).unwrap();
        let lock2 = simulate_lockstep(&model, &runs, lanes, &nm, &opts(2)).unwrap();
        let mut lifted = 0;
        for (i, (run, got)) in runs.iter().zip(&lock).enumerate() {
            let popts = PassOptions {
                n_steps: steps,
                coupling,
                contact_loss: loss,
                ..Default::default()
            };
            let single = simulate_pass(
                &[run.vehicle(&model)],
                &mut ReducedRoad::new(Arc::clone(&b), vec![]).unwrap(),
                run.profile,
                &nm,
                &popts,
            );
            let what = format!("{cars} cars, {coupling:?}, loss {loss}, run {i}");
            match (single, got, &lock2[i]) {
                (Ok(mut s), Ok(g), Ok(g2)) => {
                    let s = s.vehicles.remove(0);
                    for (name, x, y) in [
                        ("force", g.contact_force(), s.contact_force()),
                        ("deflection", g.road_deflection(), s.road_deflection()),
                        ("acceleration", g.a(), s.a()),
                    ] {
                        let e = rel_rms(x, y);
                        assert!(e < 1e-10, "{what}: {name} differs by {e}");
                    }
                    assert_eq!(g.contact_force(), g2.contact_force(), "{what}: threads");
                    assert_eq!(g.a(), g2.a(), "{what}: threads");
                    lifted += g.contact_force().iter().filter(|&&p| p == 0.0).count();
                    assert_ne!(i, 2, "{what}: run 2 should leave its profile");
                }
                (Err(es), Err(eg), Err(_)) => {
                    assert_eq!(es.to_string(), eg.to_string(), "{what}");
                    assert!(
                        es.to_string().contains("outside the roughness profile"),
                        "{es}"
                    );
                }
                (s, g, _) => panic!(
                    "{what}: single {:?} vs lockstep {:?}",
                    s.err(),
                    g.as_ref().err()
                ),
            }
        }
        assert_eq!(
            loss,
            lifted > 0,
            "{cars} cars, loss {loss}: {lifted} lifted samples"
        );
    }
    // Runs that do not share their places are refused, naming the run.
    let model = train(1);
    let p = profile();
    let mk = |x0| BatchRun {
        x0,
        y0: 0.0,
        speed: 20.0,
        q0: vec![0.0; 2],
        v0: vec![0.0; 2],
        profile: &p,
        n_steps: 10,
    };
    let err = simulate_lockstep(
        &model,
        &[mk(0.5), mk(0.6)],
        || ReducedLanes::of_validated(Arc::clone(&b)),
        &nm,
        &LockstepOptions {
            threads: 1,
            ..Default::default()
        },
    )
    .unwrap_err()
    .to_string();
    assert!(
        err.contains("runs[1]") && err.contains("same start"),
        "{err}"
    );
}

/// The lanes' sweeps compiled for each instruction set this CPU has (AVX-512, AVX2, the baseline's
/// SSE2) give the same bits: a vehicle of one contact (the fused commit and prediction) and one of five
/// (commit, then prediction), with loss of contact; and a path the CPU lacks is refused.
#[test]
fn lane_sweeps_give_the_same_bits_on_every_instruction_set() {
    use crate::dynamics::{simulate_lockstep, LockstepOptions};
    use crate::reduced::{ReducedLanes, Simd};
    let fe = model(false);
    let nm = Newmark::average_acceleration(1e-3).unwrap();
    let b = Arc::new(basis(&fe, &[1.0, 2.0], 0.005));
    let available = Simd::available();
    assert_eq!(available.last(), Some(&Simd::Baseline));
    for cars in [1, 5] {
        let model = train(cars);
        let profs: Vec<RoughnessProfile> = (0..8)
            .map(|i| profile_phased(15.0 * (0.6 + 0.15 * i as f64), 0.7 * i as f64, 2000))
            .collect();
        let runs = runs_from_rest(&model, &profs, 400);
        let opts = LockstepOptions {
            contact_loss: true,
            threads: 1,
            ..Default::default()
        };
        let with = |simd| {
            let lanes = || ReducedLanes::of_validated(Arc::clone(&b))?.with_simd(simd);
            simulate_lockstep(&model, &runs, lanes, &nm, &opts).unwrap()
        };
        let base = with(Simd::Baseline);
        for &simd in &available {
            for (i, (g, s)) in with(simd).iter().zip(&base).enumerate() {
                let (g, s) = (g.as_ref().unwrap(), s.as_ref().unwrap());
                let what = format!("{cars} cars, {simd:?}, run {i}");
                assert_eq!(g.contact_force(), s.contact_force(), "{what}: forces");
                assert_eq!(g.road_deflection(), s.road_deflection(), "{what}");
                assert_eq!(g.a(), s.a(), "{what}: accelerations");
                assert!(g.contact_force().contains(&0.0), "{what}: no lift-off");
            }
        }
    }
    let all = [Simd::Avx512, Simd::Avx2, Simd::Baseline];
    for simd in all.into_iter().filter(|s| !available.contains(s)) {
        let err = ReducedLanes::of_validated(Arc::clone(&b))
            .and_then(|l| l.with_simd(simd))
            .err()
            .expect("a path the CPU lacks is refused");
        assert!(err.to_string().contains("this CPU has only"), "{err}");
    }
}

/// The single road's step compiled for each instruction set this CPU has (AVX-512, AVX2, the
/// baseline's SSE2) gives the same bits: five tyres (a group of four and one) with loss of contact and
/// two recorded surface rows, on the diagonal step and on the dense one; a path the CPU lacks is
/// refused.
#[test]
fn road_steps_give_the_same_bits_on_every_instruction_set() {
    use crate::reduced::Simd;
    let fe = model(false);
    let b = basis(&fe, &[1.0, 2.0], 0.005);
    let b_dense = Arc::new(with_dense_damping(&b));
    let b = Arc::new(b);
    let runs = five_tyres();
    let prof = profile_scaled(15.0);
    let available = Simd::available();
    assert_eq!(available.last(), Some(&Simd::Baseline));
    for (name, basis) in [("diagonal", &b), ("dense", &b_dense)] {
        let on = |simd| {
            let mut road = ReducedRoad::new(Arc::clone(basis), vec![3, 40])
                .unwrap()
                .with_simd(simd)
                .unwrap();
            let out = run_on(&mut road, &runs, Coupling::Monolithic, true, 900, &prof);
            (out, road.history().to_vec())
        };
        let (base, base_history) = on(Simd::Baseline);
        let lifted = base.vehicles[0]
            .contact_force()
            .iter()
            .filter(|&&p| p == 0.0)
            .count();
        assert!(lifted > 0, "{name}: no lift-off");
        for &simd in &available {
            let (got, history) = on(simd);
            let what = format!("{name}, {simd:?}");
            for (g, s) in got.vehicles.iter().zip(&base.vehicles) {
                assert_eq!(g.contact_force(), s.contact_force(), "{what}: forces");
                assert_eq!(g.road_deflection(), s.road_deflection(), "{what}");
                assert_eq!(g.a(), s.a(), "{what}: accelerations");
            }
            assert_eq!(history, base_history, "{what}: recorded rows");
        }
    }
    let all = [Simd::Avx512, Simd::Avx2, Simd::Baseline];
    for simd in all.into_iter().filter(|s| !available.contains(s)) {
        let err = ReducedRoad::new(Arc::clone(&b), vec![])
            .and_then(|r| r.with_simd(simd))
            .err()
            .expect("a path the CPU lacks is refused");
        assert!(err.to_string().contains("this CPU has only"), "{err}");
    }
}

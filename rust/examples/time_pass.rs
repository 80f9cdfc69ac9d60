//! Times the rigid pass of a 13-DOF vehicle (developer aid: `cargo run --release --example time_pass`).
use hbr::dynamics::*;
use std::time::Instant;

fn main() {
    let n = 13;
    let mut m = vec![0.0; n * n];
    let mut k = vec![0.0; n * n];
    let mut c = vec![0.0; n * n];
    for i in 0..n {
        m[i * n + i] = 100.0 + i as f64;
        k[i * n + i] = 2.0e5;
        c[i * n + i] = 1.0e3;
        if i > 0 {
            k[i * n + i - 1] = -5.0e4;
            k[(i - 1) * n + i] = -5.0e4;
        }
    }
    let contacts = (0..4)
        .map(|j| Contact {
            dof: 3 + j,
            k: 1e6,
            c: 150.0,
            x: if j < 2 { 3.6 } else { -2.4 },
            y: 0.0,
            track: j % 2,
            static_force: 3e4,
            footprint: Footprint::POINT,
        })
        .collect();
    let model = VehicleModel {
        n,
        m,
        c,
        k,
        contacts,
    };
    let z: Vec<f64> = (0..3000).map(|i| (i as f64 * 0.37).sin() * 1e-3).collect();
    let prof = RoughnessProfile::new(0.0, 0.05, vec![z.clone(), z]).unwrap();
    let nm = Newmark::average_acceleration(1e-3).unwrap();
    let runs = [VehicleRun {
        model,
        x0: 2.4,
        y0: 0.0,
        speed: 10.0,
        q0: vec![0.0; n],
        v0: vec![0.0; n],
    }];
    let opts = PassOptions {
        n_steps: 10_000,
        ..Default::default()
    };
    let mut best = f64::MAX;
    for _ in 0..30 {
        let t0 = Instant::now();
        let out = simulate_pass(&runs, &mut RigidRoad, &prof, &nm, &opts).unwrap();
        best = best.min(t0.elapsed().as_secs_f64());
        std::hint::black_box(out);
    }
    println!("10 000 steps: best {:.3} ms", best * 1e3);
}

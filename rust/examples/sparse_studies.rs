//! Studies of the sparse Cholesky on synthetic grid matrices (developer aid, timings and fill printed,
//! nothing asserted): `cargo run --release --example sparse_studies -- leaf|relax|solve|numeric`
//! (`HBR_GRID=100x30x12` sets the grid of `relax` and `numeric`).

use faer::Par;
use hbr::sparse::cholesky::SparseCholesky;
use hbr::sparse::grid::{grid_problem, random_vec};
use hbr::sparse::ordering::{nested_dissection_with_leaf, Ordering};

/// `HBR_GRID=NXxNYxNZ` (default 60x20x10).
fn grid_from_env() -> (usize, usize, usize) {
    std::env::var("HBR_GRID")
        .ok()
        .map(|s| {
            let v: Vec<usize> = s.split('x').map(|t| t.parse().unwrap()).collect();
            (v[0], v[1], v[2])
        })
        .unwrap_or((60, 20, 10))
}

fn main() {
    let which = std::env::args().nth(1).unwrap_or_default();
    match which.as_str() {
        "leaf" => leaf_size_study(),
        "relax" => relax_and_par_study(),
        "solve" => solve_path_study(),
        "numeric" => numeric_path_study(),
        _ => {
            eprintln!("usage: sparse_studies leaf|relax|solve|numeric");
            std::process::exit(2);
        }
    }
}

/// Leaf-size study of the geometric ND.
fn leaf_size_study() {
    let p = grid_problem(60, 20, 10, 1, 0.0);
    let chol = SparseCholesky::sequential();
    for leaf in [1, 4, 8, 16, 32, 64, 128] {
        let perm = nested_dissection_with_leaf(&p.node_xyz, &p.dof_node, leaf).unwrap();
        let s = chol
            .analyse(p.a.symbolic(), &Ordering::Custom(perm))
            .unwrap();
        println!(
            "leaf {leaf:4}: nnz(L) {} len_val {} flops {:.3e}",
            s.nnz_l(),
            s.len_val(),
            s.flops()
        );
    }
    let s = chol.analyse(p.a.symbolic(), &Ordering::Amd).unwrap();
    println!(
        "AMD      : nnz(L) {} len_val {} flops {:.3e}",
        s.nnz_l(),
        s.len_val(),
        s.flops()
    );
}

/// Amalgamation / parallelism study (timings).
fn relax_and_par_study() {
    let (nx, ny, nz) = grid_from_env();
    let p = grid_problem(nx, ny, nz, 1, 0.0);
    let ord = p.nested_dissection();
    let n = p.a.nrows();
    let configs: [(&str, &'static [(usize, f64)]); 4] = [
        ("faer default", hbr::sparse::cholesky::FAER_RELAX),
        (
            "tight",
            &[(4, 1.0), (16, 0.4), (48, 0.05), (usize::MAX, 0.02)],
        ),
        ("none", &[(0, 0.0)]),
        (
            "loose",
            &[(4, 1.0), (16, 0.8), (64, 0.2), (usize::MAX, 0.1)],
        ),
    ];
    for (name, relax) in configs {
        for par in [Par::Seq, Par::rayon(2)] {
            let mut chol = SparseCholesky::new(par);
            chol.relax = relax;
            let s = chol.analyse(p.a.symbolic(), &ord).unwrap();
            let f = chol.factorize(&s, p.a.as_ref()).unwrap();
            let mut b = random_vec(n, 1);
            let t0 = std::time::Instant::now();
            for _ in 0..5 {
                f.solve_in_place(&mut b).unwrap();
            }
            let ts = t0.elapsed().as_secs_f64() / 5.0;
            println!(
                "{name:12} {par:?}: len_val {} supernodes {} factor {:.3} s solve {:.4} s",
                s.len_val(),
                s.n_supernodes(),
                f.factor_seconds(),
                ts
            );
        }
    }
}

/// The single right-hand-side solve, sequential and tree-parallel, same factor.
fn solve_path_study() {
    let p = grid_problem(60, 20, 10, 1, 0.0);
    let n = p.a.nrows();
    for par in [Par::Seq, Par::rayon(2)] {
        let f = SparseCholesky::new(par)
            .factor(p.a.as_ref(), &p.nested_dissection())
            .unwrap();
        let b = random_vec(n, 1);
        let mut x = b.clone();
        let mut t = f64::INFINITY; // minimum over repeats: robust to other load on the machine
        for _ in 0..20 {
            x.copy_from_slice(&b);
            let t0 = std::time::Instant::now();
            f.solve_in_place(&mut x).unwrap();
            t = t.min(t0.elapsed().as_secs_f64());
        }
        println!(
            "{par:?}: {t:.4} s residual {:.2e}",
            p.relative_residual(&x, &b)
        );
    }
}

/// Numeric paths: faer sequential vs tree-parallel on 1 and 2 threads.
fn numeric_path_study() {
    let (nx, ny, nz) = grid_from_env();
    let p = grid_problem(nx, ny, nz, 1, 0.0);
    let ord = p.nested_dissection();
    for threads in [1usize, 2] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            for par in [Par::Seq, Par::rayon(threads), Par::Seq, Par::rayon(threads)] {
                let chol = SparseCholesky::new(par);
                let s = chol.analyse(p.a.symbolic(), &ord).unwrap();
                let mut f = chol.factorize(&s, p.a.as_ref()).unwrap();
                let mut best = f.factor_seconds();
                for _ in 0..2 {
                    f.refactor(p.a.as_ref()).unwrap();
                    best = best.min(f.factor_seconds());
                }
                let cpu0 = cpu_seconds();
                let t0 = std::time::Instant::now();
                f.refactor(p.a.as_ref()).unwrap();
                let (wall, cpu) = (t0.elapsed().as_secs_f64(), cpu_seconds() - cpu0);
                println!(
                    "threads {threads} {:16}: best factor {best:.3} s (last: wall {wall:.3} s, process cpu {cpu:.3} s) residual {:.1e}",
                    f.numeric_path(),
                    f.residual()
                );
            }
        });
    }
}

fn cpu_seconds() -> f64 {
    let stat = std::fs::read_to_string("/proc/self/stat").unwrap();
    let fields: Vec<&str> = stat
        .rsplit(')')
        .next()
        .unwrap()
        .split_whitespace()
        .collect();
    let ticks: f64 = fields[11].parse::<f64>().unwrap() + fields[12].parse::<f64>().unwrap();
    ticks / 100.0
}
